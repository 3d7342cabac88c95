"""Tools for a real SO-101 (they run on the simulated one too): effort-noise calibration and
the paper's hardware trial protocol (section 4.2).

- `noise_calibration`: measure the free-closing effort noise, derive the contact threshold;
- `protocol`: the protocol's config and methods, the operator, the damage score;
- `runner`: one trial on a connected robot; `session`: a resumable session of trials;
- `records`: the trial CSV and Table 3; `recorder`: each trial as a LeRobot episode.
"""
