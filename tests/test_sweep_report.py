"""Tables, fits and figures of a results folder, on hand-made result rows."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_dsgrasp.studies import report


def row(
    method="strain",
    eps=0.7,
    k=4000.0,
    seed=0,
    success=True,
    damage=False,
    strain=0.5,
    force=1.0,
    v=5.0,
    vp=None,
    timeout=False,
    carried=0.5,
):
    return {
        "key": f"{method}-{eps}-{k}-{seed}-{v}-{vp}",
        "method": method,
        "epsilon_pct": eps,
        "k_n_per_m": k,
        "seed": seed,
        "v_close_mm_s": v,
        "v_persist_mm_s": vp,
        "k_min_n_per_m": 2000.0,
        "success": success,
        "damage": damage,
        "timeout": timeout,
        "strain_at_stop_pct": strain,
        "carried_strain_pct": carried,
        "grip_force_n": force,
        "damage_strain_pct": 1.5,
    }


def headline_rows():
    rows = []
    # eps 0.7: 4 trials, all grasp, none damage, force 1.0 N -> clean corner, bold.
    rows += [row(eps=0.7, seed=s, force=1.0) for s in range(4)]
    # eps 2.0: 3 of 4 grasp, force mean 3.0.
    rows += [row(eps=2.0, seed=s, success=s != 0, force=f) for s, f in enumerate([2, 3, 3, 4])]
    rows += [
        row("fixed_high", eps=1.5, seed=s, damage=True, force=11.0, strain=3.0) for s in range(4)
    ]
    rows += [row("fixed_low", eps=1.5, seed=s, success=s < 1, force=2.5) for s in range(4)]
    # another stiffness that Table 1 must ignore
    rows += [row(eps=0.7, k=2000.0, seed=s, success=False, force=9.0) for s in range(4)]
    return rows


def test_table1_layout_and_numbers():
    text = report.table1_markdown(headline_rows(), 4000.0)
    lines = [line for line in text.splitlines() if line.startswith("|")]
    assert lines[0] == "| Method | F at term. | Grasp | Damage |"
    assert lines[2] == "| **Proposed (ε = 0.7 %)** | 1.0 N | **100 %** | **0 %** |"
    assert lines[3] == "| Proposed (ε = 2.0 %) | 3.0 N | 75 % | 0 % |"
    assert lines[4] == "| Aggressive (fixed_high) | 11.0 N | 100 % | 100 % |"
    assert lines[5] == "| Gentle (stop on contact) | 2.5 N | 25 % | 0 % |"
    assert len(lines) == 6
    assert "4 trials per row" in text


def test_table1_without_the_headline_stiffness_says_so():
    assert "k = 4000" in report.table1_markdown([row(k=6000.0)], 4000.0)


def test_table2_grid_cells_bold_and_count():
    text = report.table2_markdown(headline_rows())
    lines = [line for line in text.splitlines() if line.startswith("|")]
    assert lines[0] == "| Method | k = 2000 | k = 4000 |"
    assert lines[2] == "| Proposed (ε = 0.7 %) | 0 / 0 | **100 / 0** |"
    assert lines[3] == "| Proposed (ε = 2.0 %) |  | 75 / 0 |"
    assert lines[4] == "| Aggressive (fixed_high) |  | 100 / 100 |"
    assert "**1 of 3 proposed cells**" in text
    assert "20 trials" in text


def test_tables_split_by_speed_when_a_sweep_has_several():
    rows = [row(v=2.0), row(v=5.0, success=False)]
    text = report.table2_markdown(rows)
    assert text.count("Table 2:") == 2 and "v_close = 2 mm/s" in text


def test_rates_round_half_trials_consistently():
    rows = [row(seed=s, success=s < 49) for s in range(50)]  # 98 %
    cell = report.aggregate(rows)[(report.setting_of(rows[0]), 4000.0)]
    assert cell.grasp_pct == pytest.approx(98.0) and not cell.clean
    assert "98 / 0" in report.table2_markdown(rows)


def test_nan_metrics_do_not_poison_means():
    rows = [row(force=float("nan"), strain=float("nan")), row(force=2.0, strain=0.4)]
    cell = report.aggregate(rows)[(report.setting_of(rows[0]), 4000.0)]
    assert cell.grip_force_n == 2.0 and cell.strain_at_stop_pct == pytest.approx(0.4)


def test_floor_fit_recovers_a_known_line():
    rows = []
    for vp, (a, b) in ((None, (0.10, 0.093)), (1.0, (0.12, 0.02))):
        for v in (1.0, 2.0, 3.0, 4.0, 5.0):
            for s in range(3):
                rows.append(
                    row(eps=0.7, k=10000.0, v=v, vp=vp, seed=s, strain=a + b * v + 0.001 * (s - 1))
                )
    fits = report.floor_fits(rows)
    assert [f.v_persist_mm_s for f in fits] == [None, 1.0]
    assert fits[0].intercept_pct == pytest.approx(0.10, abs=1e-9)
    assert fits[0].slope_pct_per_mm_s == pytest.approx(0.093, abs=1e-9)
    assert fits[1].slope_pct_per_mm_s == pytest.approx(0.02, abs=1e-9)
    assert "0.100 % + 0.0930 % per mm/s" in fits[0].text()


def test_floor_fit_needs_two_speeds():
    assert report.floor_fits([row(v=5.0), row(v=5.0, seed=1)]) == []


def test_bound_table_predicts_eps_kmin_over_k():
    rows = [
        row(eps=1.4, k=k, strain=1.4 * 2000 / k + 0.1, seed=s)
        for k in (2000.0, 8000.0)
        for s in range(2)
    ]
    table = report.bound_table(rows)
    assert [b["predicted_pct"] for b in table] == pytest.approx([1.4, 0.35])
    assert [b["measured_mean_pct"] for b in table] == pytest.approx([1.5, 0.45])
    assert "| 1.4 | 8000 | 2 | 0.450 | 0.450 | 0.350 |" in report.bound_markdown(rows)


def test_bound_exceedance_counts_only_eps_at_least_0_7():
    rows = [
        row(eps=0.3, strain=0.5),
        row(eps=0.7, strain=0.8, k=2000.0),
        row(eps=0.7, strain=0.5),
        row("fixed_low", strain=5.0),
        {**row(eps=0.7, strain=0.9, k=8000.0), "below_floor": True},
        {**row(eps=1.4, strain=1.5, k=2000.0), "below_floor": False},
    ]
    ex = report.bound_exceedance(rows)
    assert (ex["n"], ex["n_over"], ex["k_of_over"]) == (4, 3, [2000.0, 8000.0])
    assert (ex["n_certified"], ex["n_over_certified"]) == (3, 2)
    assert ex["k_of_over_certified"] == [2000.0]
    assert ex["max_excess_certified_pct"] == pytest.approx(0.1)


def test_comparison_puts_paper_numbers_beside_ours():
    text = report.comparison_markdown(headline_rows())
    assert "| Proposed (ε = 0.7 %) | 1.0 N | 1.0 N | 100 % | 100 % | 0 % | 0 % |" in text
    assert "| Gentle (stop on contact) | 2.5 N | 2.5 N | 25 % | 68 % | 0 % | 2 % |" in text
    assert "0 / 0 (0 / 0) | 100 / 0 (100 / 0)" in text
    assert "Cells compared" in text


def test_csv_has_header_union_and_blank_for_none(tmp_path):
    rows = [row(), {**row(seed=1), "extra": 3}]
    path = report.write_csv(rows, tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    assert lines[0].split(",")[-1] == "extra" and len(lines) == 3
    assert ",," in lines[1]  # v_persist_mm_s None -> empty


def test_figures_are_pngs(tmp_path):
    rows = headline_rows() + [
        row(eps=0.7, k=10000.0, v=v, seed=s, strain=0.1 + 0.09 * v)
        for v in (1.0, 3.0)
        for s in range(2)
    ]
    for fn, name in (
        (report.heatmap_png, "h.png"),
        (report.floor_png, "f.png"),
        (report.bound_png, "b.png"),
    ):
        p = fn(rows, tmp_path / name)
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    trace = {
        "tick": np.arange(10),
        "true_strain": np.linspace(0, 0.01, 10),
        "strain_hat": np.linspace(0, 0.012, 10),
        "gap_mm": np.linspace(40, 39, 10),
    }
    p = report.trace_png(trace, row(), tmp_path / "t.png")
    assert p.read_bytes()[:4] == b"\x89PNG"
