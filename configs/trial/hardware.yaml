# The paper's hardware protocol (section 4.2) on a real SO-101 follower.
#   dsgrasp-trial --config_path=configs/trial/hardware.yaml \
#       --robot.port=/dev/ttyACM0 --robot.id=my_follower
# Before the first session: calibrate the arm (lerobot-calibrate), measure the effort noise and
# alpha (dsgrasp-calibrate-noise, dsgrasp-calibrate-alpha), name their file with
# --robot.effort_calibration=<file>, and check the lift direction with one dry trial and no
# object (docs/hardware.md).
robot:
  type: so101_dsgrasp
  port: /dev/ttyACM0            # override on the command line
  id: my_follower               # the id you calibrated with
  # effort_calibration: outputs/calibration/so101_dsgrasp_my_follower.yaml
  # The sensor values below are the robot's Feetech defaults (alpha 25 / 0.75 load units per
  # N is one too): a calibration file fills every field still at its default, and a changed
  # value here wins over the file.
  control:                      # Feetech Present_Load units (paper 4.2)
    epsilon_pct: 3.0            # the base must pass the floor check (2.78 % under the real
                                # servo the robot admits by default); methods set their own
    diameter_mm: 40.0           # the TPU cubes
    k_min_n_per_m: 2000.0
    k_max_n_per_m: 10000.0
    detector:
      threshold: 20.0           # YOUR offset + 3.3 sigma comes from the calibration file
      noise_sigma: 4.0          # load units: YOUR free-closing noise, likewise
      effort_quantum: 1.0
      n_warm: 10
      n_persist: 3
    f_th_effort: 25.0           # fixed_high: 25 load units above contact
    v_close_mm_s: 4.0
    v_persist_mm_s: 0.2
    jaw_slope_error: 0.1
    goal_resolution_mm: 0.11
    close_during_warmup: false  # baseline from 10 samples at rest before motion
protocol:
  methods: [strain@0.7, strain@1.3, strain@2.0, fixed_low, fixed_high]
  objects: [soft, medium, stiff]   # 5 %, 10 %, 15 % infill TPU cubes
  seeds: [0, 1, 2, 3, 4]
  open_ticks: 50                # 1 s open and still before each close
  hold_ticks: 20
  # Offsets (degrees) from the pose the arm is in when the trial starts; LeRobot's degrees
  # follow your calibration, so check the sign with a dry run before the first session.
  lift_relative: true
  lift:
    - ticks: 100
      joints: {shoulder_lift: -10.0, elbow_flex: 0.0}
  top_hold_ticks: 50
  return_ticks: 100
  timeout_ticks: 500
  slip_floor: 10.0              # load units (~0.3 N)
  close_request: 0.0
  pace: true
csv_path: dsgrasp_trials/hardware/trials.csv
dataset_root: dsgrasp_trials/hardware/dataset
