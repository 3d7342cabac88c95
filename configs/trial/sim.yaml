# The paper's hardware protocol (section 4.2) on the simulated SO-101, in Feetech load units
# so every number reads as on the real arm: alpha 25 units per 0.75 N, threshold 28 (the
# drive's free-closing offset of 14 units + 3.3 sigma, as dsgrasp-calibrate-noise measures it
# on this arm; the paper's 20 predates that offset), fixed_high 25 units above contact, slip
# floor 10 units, baseline at rest.
#   dsgrasp-trial --config_path=configs/trial/sim.yaml
# The damage score comes from the simulated ground truth (score >= 1: r_hook > 1.5 % for
# >= 5 ticks). The TPU cubes' stiffness is not in the paper: soft/medium/stiff are mapped to
# the ends and middle of its simulated range.
robot:
  type: so101_dsgrasp_sim
  effort_preset: feetech
  object_diameter_mm: 40.0
  # The sensor fields (alpha 25 / 0.75, threshold 28 and free_closing_offset 14 with the
  # baseline at rest, noise_sigma 4, effort_quantum 1, f_th_effort 25) are the feetech
  # preset's; --robot.effort_calibration=<file> replaces them
  # with a calibration's (docs/hardware.md), which an explicit value here would block.
  control:
    epsilon_pct: 2.0  # the base config must pass the floor check; methods set their own
    close_during_warmup: false
object_overrides:
  soft: {object_k_n_per_m: 2000.0}
  medium: {object_k_n_per_m: 4000.0}
  stiff: {object_k_n_per_m: 10000.0}
protocol:
  methods: [strain@0.7, strain@1.3, strain@2.0, fixed_low, fixed_high]
  objects: [soft, medium, stiff]
  seeds: [0, 1, 2, 3, 4]
  slip_floor: 10.0
  # 60 mm up from the simulation's grasp pose (scene.lift_path(0.06, 75), end point).
  lift:
    - ticks: 75
      joints: {shoulder_lift: -4.3, elbow_flex: -23.2, wrist_flex: 27.5}
  pace: false
csv_path: dsgrasp_trials/sim/trials.csv
