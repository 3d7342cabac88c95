# Issue 10: a simulation that can fail the way the world does (docs/results.md, realistic
# section). The object anywhere between jaws opened 3-10 mm wider than it, pushed across a
# table with friction 0.3-0.8 before the squeeze; pad friction 0.5-1.2 (printed jaws on
# produce-like surfaces); a cube or a bar (D x 1.4-2.0 D x D), D in [35, 45] mm, density
# 300-1100 kg/m^3; a lift at 0.5-3 m/s^2 peak and a 3-cycle wrist shake at the top; the
# friction settings of MuJoCo's slip guidance (contact: realistic); the paper's effort model
# (the certified floor of the default close at D = 35 mm is 1.39 % with it; the Feetech-like
# signal is a sensitivity row, docs/results.md). Every seed is the same object and lift for
# every law. The strain law runs the control core's default close and hold law (budget, with
# the default v_close 4 mm/s and slow window 0.2 mm/s);
# configs/sweep/realistic_paper_law.yaml runs the paper's law on the same trials and joins
# this report (run it first). 60 seeds: 7 eps x 5 k x 60 = 2100 strain trials + 2 x 5 x 60 =
# 600 baseline trials. Run: dsgrasp-sweep --preset=realistic --workers=2
name: realistic
methods: [strain, fixed_low, fixed_high]
hold_law: [budget]
epsilon_pct: [1.2, 1.3, 1.4, 1.6, 2.0, 2.5, 3.0]
k_n_per_m: [2000, 4000, 6000, 8000, 10000]
v_close_mm_s: [4.0]
# v_persist_mm_s: the sweep's default, the control core's default slow window (0.2 mm/s)
n_seeds: 60
n_traces: 4
reports: [realistic, table2, heatmap, traces]
join_dirs: [outputs/sweep/realistic_paper_law]
trial:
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
