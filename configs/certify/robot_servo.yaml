# The real robot's default controller (gripper/config.py hardware_control_defaults) for
# dsgrasp-certify: the admitted real servo (AdmittedModel.servo(), quantum 1 load unit), the
# median of 40 samples at rest, the second look. The declared 40 +- 1 mm becomes its binding
# corner, an exact 39 mm (the floor is the same: D - tolerance), so the corner and condition
# studies run the analytic plant at the D the robot's floor is certified for.
# Run: dsgrasp-certify --config_path=configs/certify/robot_servo.yaml --study.condition_runs=5000 \
#        --study.corner_runs=0 --study.broad_runs=0 --study.fault_seeds=0 --study.push_runs=0 \
#        --study.paper_runs=0 --study.hold_s=3
control:
  epsilon_pct: 3.0
  diameter_mm: 39.0
  diameter_tolerance_mm: 0.0
  min_diameter_mm: 39.0
  alpha: 33.333333333333336
  detector:
    threshold: 20.0
    n_warm: 40
    n_persist: 3
    noise_sigma: 4.0
    effort_quantum: 1.0
  f_th_effort: 25.0
  close_during_warmup: false
  jaw_slope_error: 0.1
  goal_resolution_mm: 0.11
  tracking:
    gain_per_tick: 4.0
  second_look_ticks: 50
  admitted:
    drift_sigmas: 2.0
    delay_ticks: 1
    servo_lag_ms: 20.0
    ar1_rho: 0.5
    sigma_samples: 160
    quantum: 1.0
