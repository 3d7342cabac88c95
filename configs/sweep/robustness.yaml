# The certificate checked over continuous ranges (issue 13): trials drawn, not gridded, by a
# seeded Halton design in three strata (lerobot_dsgrasp/studies/design.py): the binding corner
# (k within 5 % of k_min, the smallest D, epsilon at the certified floor), the broad ranges
# (k over [k_min, k_max], D, closing speed, noise, friction, contact phase, epsilon from the
# floor to 3 %, alpha told too large by up to k / k_min, a cube or a bar), and miscalibration
# (the controller told a noise sigma and an alpha off the truth), reported on its own.
#
#   dsgrasp-sweep --preset=robustness --design.n_trials=200      # the quick form (make test)
#   dsgrasp-sweep --preset=robustness --executor=ray --ray_address=auto   # the full form
#
# Full form: 100 000 trials = 30 000 corner (0 exceedances bound the risk below 1e-4 at 95 %)
# + 50 000 broad + 20 000 miscalibration; docs/scaling.md gives its time on N cores. A smaller
# design with the same seed is a prefix of a larger one, so the quick form's trials resume.
# A user's own ranges: --trial.k_min_n_per_m=1500 --trial.k_max_n_per_m=3000
# --design.diameter_mm="[30, 50]" --trial.effort_preset=feetech (or dsgrasp-plan).
name: robustness
methods: [strain]
reports: [robustness]
design:
  sampler: halton          # seeded: the same seed draws the same trials on any machine
  seed: 0
  n_trials: 100000
  corner_share: 0.3
  miscalibration_share: 0.2
  corner_k_span: 0.05
  diameter_mm: [35.0, 45.0]
  v_close_mm_s: [2.0, 6.0]
  epsilon_max_pct: 3.0
  noise_scale: [0.75, 1.5]       # the sensor's noise over the preset's sigma (told truthfully)
  friction: [1.0, 5.0]           # pad-object friction
  told_sigma_factor: [0.5, 1.0]  # miscalibration stratum: told sigma / true sigma
  told_alpha_factor: [0.8, 2.0]  # miscalibration stratum: told alpha / true alpha
  object_shape: mixed            # the object family: a cube or a D x 1.6 D x D bar, per seed
trial:
  effort_preset: paper
  hold_law: budget                # the certified law
  k_min_n_per_m: 2000
  k_max_n_per_m: 10000
  v_persist_mm_s: 0.2             # the certified close's slow window (the default)
  # the design sets every trial's epsilon at or above its certified floor (and refuses below)
  damage_strain_pct: 3.5          # damage above the largest epsilon drawn: exceedance is the test
