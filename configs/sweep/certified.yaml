# The certified controller (issue 8) beside the paper's law, on the same close and the same
# trials: the default close (v_close 4 mm/s to the first threshold crossing, then the slow
# window at 0.2 mm/s) with the budget hold law and with the paper's law. The certified floor
# of this close is 1.39 % at k_min = 2000 N/m, D = 35 mm (1.22 % at 40, 1.08 % at 45 mm).
# 2 laws x 5 eps x 5 k x 50 seeds = 2500 trials. Run: dsgrasp-sweep --preset=certified
name: certified
methods: [strain]
hold_law: [budget, paper]
epsilon_pct: [1.3, 1.4, 1.5, 2.0, 3.0]
k_n_per_m: [2000, 4000, 6000, 8000, 10000]
v_close_mm_s: [4.0]
v_persist_mm_s: [0.2]
n_seeds: 50
seed_start: 0
n_traces: 4
headline_k_n_per_m: 4000
reports: [table1, table2, heatmap, traces]
trial:
  effort_preset: paper
  diameter_mm: null        # drawn per seed from {35, 40, 45} mm
  allow_below_floor: true  # eps = 1.3 % is below the certified floor at D = 35 mm
