# Paper sections 4.1 and 5.1 (Tables 1 and 2): 1500 strain-law trials
# (6 eps x 5 k x 50 seeds) + 250 per fixed-force baseline (5 k x 50 seeds) = 2000 trials.
# eps = 0.3 % lies below the detection floor on purpose (the paper's row), hence
# allow_below_floor. Run: dsgrasp-sweep --preset=paper
name: paper
methods: [strain, fixed_low, fixed_high]
hold_law: [paper]          # the paper's law, as the reproduction needs (docs/results.md)
epsilon_pct: [0.3, 0.7, 1.3, 1.4, 1.5, 2.0]
k_n_per_m: [2000, 4000, 6000, 8000, 10000]
v_close_mm_s: [5.0]
v_persist_mm_s: [null]
n_seeds: 50
seed_start: 0
n_traces: 6
headline_k_n_per_m: 4000
reports: [table1, table2, heatmap, comparison, traces]
trial:
  effort_preset: paper
  hold_law: paper          # also what the baselines' rows record
  baseline: mean           # the paper's I0: the mean of the warm-up samples
  v_close_mm_s: 5.0
  v_persist_mm_s: null
  diameter_mm: null        # drawn per seed from {35, 40, 45} mm
  allow_below_floor: true
