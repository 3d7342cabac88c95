# lerobot-record of the simulated SO-101 with the epsilon-bounded gripper, driven by the
# scripted grasp teleoperator: one grasp of a fresh cube per episode, no hardware.
#
#   lerobot-record --config_path=configs/record_so101_dsgrasp_sim.yaml \
#       --dataset.root=outputs/datasets/dsgrasp_sim_1
#
# Any field can be overridden on the command line (--robot.control.epsilon_pct=1.0, ...).
# The dataset root must not exist yet. Read it back offline with
# LeRobotDataset("local/dsgrasp_sim", root="outputs/datasets/dsgrasp_sim_1").
robot:
  type: so101_dsgrasp_sim
  id: dsgrasp_sim
  controller: strain            # strain | fixed_low | fixed_high | off
  gripper_action_mode: position # position | epsilon
  telemetry_in_state: false     # state = the six joint positions; telemetry in the sidecar
  object_k_n_per_m: 4000.0
  object_diameter_mm: null      # drawn per grasp from 35 / 40 / 45 mm
  object_mass_kg: 0.05
  object_friction: 5.0
  seed: 0
  effort_preset: paper          # amperes; matches the control block below
  control:
    epsilon_pct: 1.5            # certified floor 1.39 % at k_min, D = 35 mm (docs/method.md)
    hold_law: budget            # budget (certified) | paper (the paper's law, uncertified)
    k_min_n_per_m: 2000.0
    k_max_n_per_m: 10000.0
    alpha: 0.025                # A per N
    detector:
      threshold: 0.0099         # A: 3.3 sigma of the 0.003 A noise
      noise_sigma: 0.003        # A: the sensor's free-closing noise the certificate assumes
      baseline: median
      n_warm: 10
      n_persist: 3
    v_close_mm_s: 4.0           # to the first threshold crossing ...
    v_persist_mm_s: 0.2         # ... then the slow window to the latch
    close_during_warmup: true   # simulation: baseline during early free closing
teleop:
  type: dsgrasp_scripted
  fps: 50
  repeat: false                 # one script per episode, then open; the pause to save an episode restarts it
dataset:
  repo_id: local/dsgrasp_sim
  single_task: grasp the cube and lift it
  fps: 50                       # the simulation advances 20 ms per action
  episode_time_s: 6.0           # the 3.4 s script (approach .. open) and an idle open tail, down to 28 Hz
  reset_time_s: 0
  num_episodes: 4
  video: false
  push_to_hub: false
  no_stamp: true
play_sounds: false
