# Paper section 6.3, Fig. floor-speed: settled strain at stop vs closing speed at
# k = 1e4 N/m, eps = 0.7 %, 10 seeds a point, with the slow-persistence refinement off (null)
# and on (v_persist = 1 mm/s, at most the slowest v_close). 6 x 2 x 10 = 120 trials.
# Run: dsgrasp-sweep --preset=floor
name: floor
methods: [strain]
hold_law: [paper]          # the paper's law, as the reproduction needs (docs/results.md)
epsilon_pct: [0.7]
k_n_per_m: [10000]
v_close_mm_s: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
v_persist_mm_s: [null, 1.0]
n_seeds: 10
n_traces: 2
reports: [floor, comparison, traces]
trial:
  effort_preset: paper
  hold_law: paper          # also what the baselines' rows record
  baseline: mean           # the paper's I0: the mean of the warm-up samples
  v_close_mm_s: 5.0
  v_persist_mm_s: null
  diameter_mm: null
  allow_below_floor: true
