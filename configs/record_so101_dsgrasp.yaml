# lerobot-record on a real SO-101 follower with the epsilon-bounded gripper, teleoperated
# by an SO-101 leader arm. Calibrations are LeRobot's own: robot.id / teleop.id name the
# files lerobot-calibrate wrote for so101_follower / so101_leader (under
# ~/.cache/huggingface/lerobot/calibration/robots/so_follower/ and
# .../teleoperators/so_leader/); set calibration_dir to use files elsewhere.
#
#   lerobot-record --config_path=configs/record_so101_dsgrasp.yaml \
#       --robot.port=/dev/ttyACM0 --teleop.port=/dev/ttyACM1 \
#       --dataset.root=outputs/datasets/dsgrasp_real_1
#
# Squeezing the leader's gripper asks the follower to close; the controller closes at
# v_close to contact, then to the strain bound, and holds. Opening the leader releases.
robot:
  type: so101_dsgrasp
  port: /dev/ttyACM0
  id: my_follower
  controller: strain
  gripper_action_mode: position
  telemetry_in_state: false     # state = the six joint positions; telemetry in the sidecar
  effort_sign: 1.0              # +1: Present_Load rises while the jaw squeezes
  gripper_max_torque_limit: 500 # LeRobot's values; EPROM, written at connect
  gripper_protection_current: 250
  gripper_overload_torque: 25
  max_consecutive_faults: 5
  num_read_retries: 2
  jaw:
    closed_pos: 0.0             # gripper.pos with the jaws touching
    rad_per_unit: null          # from the calibration's encoder range
    gap_mm_per_rad: 69.0
  # The sensor's numbers (alpha, threshold, noise sigma, offsets, effort sign) and the servo
  # model the certificate admits come from your calibration file, else from the robot's
  # Feetech defaults (threshold 20 load units, sigma 4, alpha 25 units / 0.75 N, a 10 %
  # jaw-slope allowance, one goal tick, a 40-sample baseline at rest, a real servo's drift,
  # delay, lag and correlation: docs/hardware.md step 5):
  # effort_calibration: outputs/calibration/so101_dsgrasp_my_follower.yaml
  control:
    epsilon_pct: 3.0            # certified floor 2.85 % with the defaults (docs/hardware.md)
    second_look_ticks: 50       # re-grant once from 50 readings at the still jaw
    diameter_mm: 40.0
    diameter_tolerance_mm: 1.0  # a size measured by hand (the floor and net cover 39-41 mm)
    goal_resolution_mm: 0.11    # one raw STS3215 tick at the jaw (the cue's gain is per tick)
    tracking:
      gain_per_tick: 4.0        # the STS3215's P loop at LeRobot's P = 16: the hidden-contact cue
    k_min_n_per_m: 2000.0
    f_th_effort: 25.0           # fixed_high: 25 load units above contact
    v_close_mm_s: 4.0           # to the first threshold crossing ...
    v_persist_mm_s: 0.2         # ... then the slow window to the latch
teleop:
  type: so101_leader
  port: /dev/ttyACM1
  id: my_leader
dataset:
  repo_id: local/dsgrasp_real
  single_task: grasp the object gently and lift it
  fps: 50
  episode_time_s: 20
  reset_time_s: 10
  num_episodes: 10
  video: true
  push_to_hub: false
  no_stamp: true
