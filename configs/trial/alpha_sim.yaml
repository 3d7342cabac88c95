# dsgrasp-calibrate-alpha on the simulated SO-101 in Feetech load units, to rehearse the
# hardware procedure on a reference of known stiffness: the simulated cube (k = 2000 N/m,
# 40 mm) plays the reference, and the feetech preset's true alpha is 25 / 0.75 = 33.33
# load units per N (lerobot_dsgrasp/sim/effort.py), so the written bound can be checked.
#   dsgrasp-calibrate-noise --config_path=configs/trial/noise_sim.yaml   # first (same file)
#   dsgrasp-calibrate-alpha --config_path=configs/trial/alpha_sim.yaml
robot:
  type: so101_dsgrasp_sim
  effort_preset: feetech
  object_k_n_per_m: 2000.0
  object_diameter_mm: 40.0
  control:
    epsilon_pct: 2.0
    diameter_mm: 40.0
    close_during_warmup: false  # the baseline at rest, as on hardware
reference:
  kind: block
  k_n_per_m: 2000.0             # as declared for the simulated cube
  rel_uncertainty: 0.05         # a block measured to +-5 %
  size_mm: 40.0
procedure:
  n_closings: 8
  speed_mm_s: 0.5
  open_request: 35.5            # about 43 mm: 3 mm of free closing before the cube
  pace: false
output: outputs/calibration/so101_dsgrasp_sim_feetech.yaml
