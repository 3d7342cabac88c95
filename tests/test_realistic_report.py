"""The realistic preset's report on hand-made rows, and the friction study's quick form."""

from __future__ import annotations

from lerobot_dsgrasp.studies.friction import FrictionStudyConfig, run
from lerobot_dsgrasp.studies.report import realistic as rr
from lerobot_dsgrasp.studies.report.realistic_figures import grasp_damage_png, pareto_png


def row(law="budget", eps=1.4, k=2000.0, seed=0, success=True, damage=False, margin=2.0, **kw):
    method = law if law in ("fixed_low", "fixed_high") else "strain"
    out = {
        "key": f"{law}-{eps}-{k}-{seed}",
        "method": method,
        "hold_law": law if method == "strain" else None,
        "epsilon_pct": eps,
        "k_n_per_m": k,
        "seed": seed,
        "success": success,
        "damage": damage,
        "outcome": "held" if success else "slipped_lift",
        "bound_margin": margin,
        "grip_margin": 4.0,
        "cube_speed_top_mm_s": 0.03,
        "push_mm": 1.0,
        "latched_during_push": False,
    }
    out.update(kw)
    return out


def test_pareto_front_keeps_only_undominated_epsilons():
    pts = [(50.0, 0.0, 1.0), (90.0, 0.0, 1.4), (95.0, 10.0, 2.0), (80.0, 20.0, 3.0)]
    assert rr.pareto_front(pts) == [1.4, 2.0]


def test_holdable_population_is_set_by_the_bound_margin_alone():
    rows = [
        row(seed=0, margin=2.0),
        row(seed=1, margin=1.0, success=False),  # too slippery: not in the holdable cells
        row(seed=2, margin=1.5),
    ]
    text = rr.grid_markdown(rows)
    assert "| Certified (budget law) | 1.4 % | 67 / 0 | 1/3 |" not in text
    all_line, holdable_line = [line for line in text.splitlines() if line.startswith("| Cert")]
    assert "67 / 0" in all_line and "100 / 0" in holdable_line


def test_targets_say_where_the_k_min_target_is_reached_and_where_not():
    rows = [row(eps=1.4, seed=s) for s in range(10)]
    rows += [row(law="paper", eps=1.4, seed=s, damage=s < 5) for s in range(10)]
    rows += [row(law="fixed_low", eps=1.4, seed=s, success=s < 5) for s in range(10)]
    lines = rr.target_lines(rows)
    budget = next(line for line in lines if "[Certified" in line)
    paper = next(line for line in lines if "[Paper" in line)
    gentle = next(line for line in lines if "[Gentle" in line)
    assert "reached at 1.4 %" in budget
    assert "NOT reached" in paper and "no damage-free cell" in paper
    assert "NOT reached" in gentle and "50 % grasp" in gentle
    assert any("25/25 under 1 mm/s" in line for line in lines)


def test_outcomes_and_push_tables_count_per_law():
    rows = [
        row(seed=0, push_tick=40),
        row(seed=1, success=False, latched_during_push=True, outcome="aborted", fault_code=6),
        row(seed=2, success=False, push_tick=30, outcome="aborted", fault_code=9),
    ]
    assert "| Certified (budget law) | all | 2 | 1 |" in rr.outcome_markdown(rows)
    push = rr.push_markdown(rows)
    # latched during the push (one, LATCH_GAP); pushed through (two: one held, one PUSH_FORCE)
    assert (
        "| Certified (budget law) | 3 | 3 | 1 | 0 | 1 aborted (LATCH_GAP) | 2 | 1 | "
        "1 held, 1 aborted (PUSH_FORCE) |" in push
    )


def test_closing_times_and_why_holdable_closes_failed_per_epsilon():
    rows = [row(seed=s, closing_time_s=float(s + 1)) for s in range(10)]  # held in 1-10 s
    rows += [
        row(seed=10, success=False, outcome="aborted", fault_code=9, closing_time_s=3.0),
        row(seed=11, success=False, timeout=True, outcome="timed_out", closing_time_s=30.0),
        row(seed=12, success=False, margin=1.0, outcome="aborted", fault_code=9),  # not holdable
        row(eps=2.0, seed=0, closing_time_s=2.0),
        row(law="fixed_high", seed=0, eps=1.4, closing_time_s=4.0),
        row(law="fixed_high", seed=0, eps=1.4, k=4000.0, closing_time_s=9.0),  # not k_min
    ]
    text = rr.closing_markdown(rows)
    assert (
        "| Certified (budget law) | 1.4 % | 10 | 5.5 | 9.1 | 10.0 | 1 | "
        "1 aborted (PUSH_FORCE), 1 timed_out |" in text
    )
    assert "| Certified (budget law) | 2 % | 1 | 2.0 | 2.0 | 2.0 | 0 | – |" in text
    assert "| Aggressive (fixed_high) | – | 1 | 4.0 | 4.0 | 4.0 | 0 | – |" in text


def test_rows_without_a_hold_law_ran_the_papers_law():
    assert rr.law_of({"method": "strain"}) == "paper"
    assert rr.law_of({"method": "fixed_high", "hold_law": None}) == "fixed_high"


def test_figures_are_written(tmp_path):
    rows = [row(law=law, eps=e, k=k, seed=s) for law in ("budget", "paper") for e in (1.4, 2.0)
            for k in (2000.0, 4000.0) for s in range(2)]  # fmt: skip
    rows += [row(law="fixed_high", k=k, damage=True) for k in (2000.0, 4000.0)]
    for fn, name in ((grasp_damage_png, "gd.png"), (pareto_png, "p.png")):
        path = fn(rows, tmp_path / name)
        assert path.stat().st_size > 10_000


def test_friction_study_quick_form_writes_both_tables(tmp_path):
    path = run(FrictionStudyConfig(output_dir=str(tmp_path), quick=True, contacts=["realistic"]))
    text = path.read_text()
    assert "Slip threshold against 2 mu F" in text and "| realistic |" in text
    assert text.count("| realistic | paper scene") == 4
    assert text.count("| realistic | realistic preset") == 2
