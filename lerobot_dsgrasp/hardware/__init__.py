"""Tools for a real SO-101 (they run on the simulated one too): the effort calibration and the
paper's hardware trial protocol (section 4.2).

- `probe`: a probe close through the robot's own gripper gate (what both calibrations drive);
- `noise_calibration` (`noise_record`): free closings: noise sigma, rest level and allowance,
  the free-closing offset, the effort sign, the threshold;
- `alpha_calibration` (`alpha_fit`, `alpha_record`): a squeeze on a reference of known
  stiffness: alpha's lower confidence bound and the squeeze's sign;
- `calibration_file`: the effort calibration file both update in place;
  `floor_report`: the certified floor of the calibrated configuration per closing speed;
- `protocol`: the protocol's config and methods, the operator, the damage score;
- `runner`: one trial on a connected robot; `session`: a resumable session of trials;
- `records`: the trial CSV and Table 3; `recorder`: each trial as a LeRobot episode.
"""
