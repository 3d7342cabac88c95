"""The paper's simulation study, on top of `sim/`: sweeps of `run_trial`, their results folder,
their reports, and the paper's own numbers to compare against.

- `config`: `SweepConfig` (presets in `configs/sweep/`), its checks and its grid expansion;
- `store`: the results folder (resumable `trials.jsonl`, traces, trial keys, code fingerprint);
- `runner`: `run_sweep` (process pool, progress, resume) and the terminal summary;
- `report`: tables, figures, floor and bound analysis, the comparison with the paper;
- `paper_reference`: the paper's numbers (Tables 1 and 2, the floor fit).
"""
