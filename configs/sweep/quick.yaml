# A handful of trials (every method once at the headline stiffness) for tests and a first
# look: dsgrasp-sweep --preset=quick
name: quick
methods: [strain, fixed_low, fixed_high]
hold_law: [budget]         # the certified law (the paper's: --hold_law='[paper]')
epsilon_pct: [1.4]
k_n_per_m: [4000]
v_close_mm_s: [4.0]
v_persist_mm_s: [0.2]
n_seeds: 1
n_traces: 2
headline_k_n_per_m: 4000
reports: [table1, table2, heatmap, traces]
trial:
  effort_preset: paper
  diameter_mm: null
