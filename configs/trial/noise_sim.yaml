# dsgrasp-calibrate-noise on the simulated SO-101 in Feetech load units (the model's noise:
# sigma = 4 units, integer readings), to rehearse the hardware procedure:
#   dsgrasp-calibrate-noise --config_path=configs/trial/noise_sim.yaml
# The simulated arm always holds a cube: the closings stop at 45 mm, above it.
robot:
  type: so101_dsgrasp_sim
  effort_preset: feetech
  object_diameter_mm: 40.0
  control:
    epsilon_pct: 2.0
    diameter_mm: 40.0
    alpha: 33.333333
    detector:
      threshold: 20.0
      noise_sigma: 4.0          # the preset's +-3..5 units of free-closing noise
      effort_quantum: 1.0       # whole load units
    f_th_effort: 25.0
    close_during_warmup: false
procedure:
  n_closings: 5
  speeds_mm_s: [2.0, 5.0, 10.0]
  open_request: 60.0
  stop_gap_mm: 45.0
  pace: false
output: dsgrasp_noise_sim.yaml
