# Paper section 6.1, Fig. bound-data: measured settled true strain vs k against the equality
# case eps * k_min / k, detection latency suppressed by the slow-persistence refinement
# (v_persist = 0.5 mm/s). 3 eps x 7 k x 10 seeds = 210 trials. Run: dsgrasp-sweep --preset=bound
name: bound
methods: [strain]
hold_law: [paper]          # the paper's law, as the reproduction needs (docs/results.md)
epsilon_pct: [0.7, 1.4, 2.0]
k_n_per_m: [2000, 3000, 4000, 5000, 6000, 8000, 10000]
v_close_mm_s: [5.0]
v_persist_mm_s: [0.5]
n_seeds: 10
n_traces: 2
reports: [bound, table2, heatmap, traces]
trial:
  effort_preset: paper
  hold_law: paper          # also what the baselines' rows record
  baseline: mean           # the paper's I0: the mean of the warm-up samples
  v_close_mm_s: 5.0
  v_persist_mm_s: null
  diameter_mm: null
  k_min_n_per_m: 2000
  allow_below_floor: true
