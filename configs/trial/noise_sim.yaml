# dsgrasp-calibrate-noise on the simulated SO-101 in Feetech load units (the model's noise:
# sigma = 4 units, integer readings, rest level 30, +14 units while the drive closes), to
# rehearse the hardware procedure:
#   dsgrasp-calibrate-noise --config_path=configs/trial/noise_sim.yaml
# The simulated arm always holds a cube: the closings stop at 45 mm, above it. The sensor
# fields (alpha, threshold, noise_sigma, effort_quantum) are the feetech preset's.
robot:
  type: so101_dsgrasp_sim
  effort_preset: feetech
  object_diameter_mm: 40.0
  control:
    epsilon_pct: 2.0
    diameter_mm: 40.0
    close_during_warmup: false  # the baseline at rest, as on hardware
procedure:
  n_closings: 5
  speeds_mm_s: [2.0, 5.0, 10.0]
  open_request: 60.0
  stop_gap_mm: 45.0
  pace: false
output: outputs/calibration/so101_dsgrasp_sim_feetech.yaml
