# The corner's hold target (issue 19: the hold's mean true strain within 0.30 % of epsilon,
# none above): the default controller on the paper's sensor with the second look (50
# readings at the still jaw) and a 40-sample mean baseline, at the corner's certified floor.
# Run: dsgrasp-certify --config_path=configs/certify/corner_hold.yaml --study.corner_runs=3000 \
#        --study.broad_runs=0 --study.fault_seeds=0 --study.push_runs=0 --study.paper_runs=0 \
#        --study.hold_s=3
control:
  diameter_mm: auto
  epsilon_pct: 3.0
  second_look_ticks: 50
  detector:
    n_warm: 40
    baseline: mean
