# The paper's law (hold law, 5 mm/s close without the slow window, mean baseline: the paper
# preset's settings) on the realistic preset's trials: the same seeds, so the same objects,
# pushes and lifts (configs/sweep/realistic.yaml joins these rows into its report).
# 7 eps x 5 k x 60 seeds = 2100 trials. Run before the realistic preset:
#   dsgrasp-sweep --preset=realistic_paper_law --workers=2
name: realistic_paper_law
methods: [strain]
hold_law: [paper]
epsilon_pct: [1.2, 1.3, 1.4, 1.6, 2.0, 2.5, 3.0]
k_n_per_m: [2000, 4000, 6000, 8000, 10000]
v_close_mm_s: [5.0]
v_persist_mm_s: [null]
n_seeds: 60
n_traces: 4
reports: [table2, heatmap, traces]
trial:
  hold_law: paper          # the paper's law and close (ControllerConfig.paper_law())
  baseline: mean
  v_close_mm_s: 5.0
  v_persist_mm_s: null
  contact: realistic
  effort_preset: paper
  object_shape: mixed
  bar_aspect_range: [1.4, 2.0]
  diameter_mm: null
  diameter_range_mm: [35.0, 45.0]
  density_range_kg_m3: [300.0, 1100.0]
  friction_range: [0.5, 1.2]
  table_friction_range: [0.3, 0.8]
  opening_range_mm: [3.0, 10.0]
  random_start: true
  lift_accel_range_m_s2: [0.5, 3.0]
  shake_cycles: 3
  shake_amplitude_deg: 6.0
  shake_frequency_hz: 2.0
  allow_below_floor: true  # eps below a trial's certified floor runs uncertified, flagged
  # 30 s to commit (the paper's 10 s is for a close that starts 20 um from the object): a push
  # of up to 10 mm at v_push 1 mm/s, slower where its bound nears epsilon (docs/results.md)
  timeout_ticks: 1500
