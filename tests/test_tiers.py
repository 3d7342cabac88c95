"""The fast tier (`make test`: every test not marked slow) keeps one quick form of each user
path end to end: record, audit, eval, sweep, certify. Marking one of these slow would leave
`make test` green without ever running that path, so this fails instead (move the long part
of such a test to a slow test of its own)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
QUICK_FORMS = {
    # a trial session recorded by hardware/recorder.py (lerobot-record itself: the slow tier's
    # test_record_e2e.py, whose scripted grasp is timed in loop ticks and cut short when the
    # loop falls behind on a machine shared with the other worker)
    "record": "test_audit.py::test_audit_matches_the_trials_own_record",
    "audit": "test_audit.py::test_cli_report_plots_exit_code_and_dataset_untouched",
    "eval": "test_eval_e2e.py::test_lerobot_eval_keeps_each_episodes_metrics_in_eval_info",
    "sweep": "test_sweep_e2e.py::test_quick_preset_end_to_end_and_resume",
    "certify": "test_certify_quick.py::test_quick_certify_end_to_end",
}


def slow_marks(node_id: str) -> list[str]:
    """Why the test `file::name` is left out of the fast tier: its module's pytestmark, its
    own @pytest.mark.slow, or a parametrize whose every case is marked slow; [] if it runs in
    the fast tier. Fails if there is no such test."""
    file, name = node_id.split("::")
    tree = ast.parse((TESTS / file).read_text())
    found = [
        f"{file}: pytestmark"
        for node in tree.body
        if isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets)
        and "slow" in ast.unparse(node.value)
    ]
    (test,) = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name]
    for deco in test.decorator_list:
        if ast.unparse(deco) == "pytest.mark.slow":
            found.append(f"{node_id}: @pytest.mark.slow")
        elif isinstance(deco, ast.Call) and ast.unparse(deco.func) == "pytest.mark.parametrize":
            cases = deco.args[1] if len(deco.args) > 1 else None
            if isinstance(cases, ast.List | ast.Tuple) and all(
                "slow" in ast.unparse(c) for c in cases.elts
            ):
                found.append(f"{node_id}: every parametrize case is slow")
    return found


@pytest.mark.parametrize("path", sorted(QUICK_FORMS))
def test_each_user_path_has_a_quick_form_in_the_fast_tier(path):
    assert not slow_marks(QUICK_FORMS[path])


def test_the_check_sees_a_slow_mark():
    assert slow_marks("test_sweep_ray.py::test_ray_matches_the_local_pool_bit_for_bit")
