"""The package's shape (docs/architecture.md): layers import only downward, no module is over
400 lines, the one-release aliases hold no logic, and the code fingerprint covers exactly
the code that decides a trial's numbers."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "lerobot_dsgrasp"
NAME = "lerobot_dsgrasp"

# Bottom to top. A module may import its own folder and the folders of lower layers only.
LAYERS = (
    ("control",),
    ("gripper", "sim"),
    ("robots", "teleop", "processor"),
    # envs: the gymnasium env drives the so101_dsgrasp_sim robot (and so its gate and the
    # sim); policies: the reference policy plays teleop/script.py. Both are what LeRobot
    # registers for lerobot-eval, on top of the robots and the teleop.
    ("studies", "audit", "hardware", "envs", "policies"),
    ("cli",),
)
# Imports between folders of one layer, each with its reason.
PEER_IMPORTS = {
    ("hardware", "audit"): "hardware/recorder.py checks a dataset folder with audit.dataset",
}
# The old module paths, kept for one release as re-export modules (docstring, imports,
# __all__): they may import anything, and nothing in the package may import them.
ALIASES = {
    "lerobot_dsgrasp.audit_dataset": "lerobot_dsgrasp.audit.dataset",
    "lerobot_dsgrasp.audit_replay": "lerobot_dsgrasp.audit.replay",
    "lerobot_dsgrasp.audit_report": "lerobot_dsgrasp.audit.report",
    "lerobot_dsgrasp.audit_whatif": "lerobot_dsgrasp.audit.whatif",
    "lerobot_dsgrasp.hardware_trial": "lerobot_dsgrasp.hardware",
    "lerobot_dsgrasp.hookean_plant": "lerobot_dsgrasp.sim.plant",
    "lerobot_dsgrasp.noise_calibration": "lerobot_dsgrasp.hardware.noise_calibration",
    "lerobot_dsgrasp.trajectory": "lerobot_dsgrasp.sim.trajectory",
    "lerobot_dsgrasp.trial_recorder": "lerobot_dsgrasp.hardware.recorder",
    "lerobot_dsgrasp.sim.paper_reference": "lerobot_dsgrasp.studies",
    "lerobot_dsgrasp.sim.report": "lerobot_dsgrasp.studies.report",
    "lerobot_dsgrasp.sim.sweep": "lerobot_dsgrasp.studies",
    "lerobot_dsgrasp.robots.gripper_config": "lerobot_dsgrasp.gripper.config",
    "lerobot_dsgrasp.robots.gripper_gate": "lerobot_dsgrasp.gripper.gate",
    "lerobot_dsgrasp.robots.jaw": "lerobot_dsgrasp.gripper.jaw",
    "lerobot_dsgrasp.robots.telemetry": "lerobot_dsgrasp.gripper.telemetry",
}
MAX_LINES = 400

RANK = {folder: i for i, layer in enumerate(LAYERS) for folder in layer}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def folder_of(module: str) -> str | None:
    """The top folder of a package module ('sim' for lerobot_dsgrasp.sim.scene); None for the
    package root itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def imported_modules(module: str) -> set[str]:
    """Every lerobot_dsgrasp module `module` imports, anywhere in it (lazy imports inside
    functions and TYPE_CHECKING blocks included), relative imports resolved."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.add(target)
            # `from pkg import sub` imports the submodule `pkg.sub`
            found |= {f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in MODULES}
    return {m for m in found if m == NAME or m.startswith(NAME + ".")}


def test_every_folder_is_placed_in_a_layer():
    folders = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert folders == set(RANK), "add new folders to LAYERS (tests/test_layout.py)"


def test_aliases_are_exactly_the_modules_that_say_so():
    said = {
        m
        for m, p in MODULES.items()
        if "this alias stays for one release" in (ast.get_docstring(ast.parse(p.read_text())) or "")
    }
    assert said == set(ALIASES)


def upward_imports(module: str) -> list[str]:
    """What `module` imports against the layering, each with the reason."""
    own = folder_of(module)
    bad = []
    for target in sorted(imported_modules(module)):
        other = folder_of(target)
        if target in ALIASES:
            bad.append(f"{target} (a one-release alias: import {ALIASES[target]})")
        elif other is None or other == own:
            continue
        elif own is None:
            bad.append(f"{target} (the package root imports nothing)")
        elif RANK[other] >= RANK[own] and (own, other) not in PEER_IMPORTS:
            bad.append(f"{target} ({other} is not below {own})")
    return bad


def test_imports_point_down_the_layers():
    bad = {m: upward_imports(m) for m in MODULES if m not in ALIASES}
    assert not {m: b for m, b in bad.items() if b}


def test_the_peer_exceptions_are_still_needed():
    used = {
        (folder_of(m), folder_of(t))
        for m in MODULES
        if m not in ALIASES
        for t in imported_modules(m)
    }
    assert set(PEER_IMPORTS) <= used


def test_no_module_is_over_400_lines():
    lines = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    assert not {m: n for m, n in lines.items() if n > MAX_LINES}, "split them along their concepts"


@pytest.mark.parametrize("alias", sorted(ALIASES))
def test_an_alias_only_re_exports_its_new_home(alias: str):
    tree = ast.parse(MODULES[alias].read_text())
    body = tree.body[1:]  # after the docstring
    assert body and all(
        isinstance(n, ast.ImportFrom)
        or (isinstance(n, ast.Assign) and [t.id for t in n.targets] == ["__all__"])
        for n in body
    ), f"{alias} holds more than re-exports"
    imports = [n for n in body if isinstance(n, ast.ImportFrom)]
    assert all(n.module.startswith(ALIASES[alias]) for n in imports)
    exported = {a.asname or a.name for n in imports for a in n.names}
    assert set(importlib.import_module(alias).__all__) == exported


def test_the_fingerprint_hashes_the_physics_and_nothing_of_the_studies():
    from lerobot_dsgrasp.studies import store

    hashed = {module_name(p) for p in store.physics_files()}
    # Everything run_trial runs, followed through its imports, is hashed ...
    seen, todo = set(), ["lerobot_dsgrasp.sim.trial"]
    while todo:
        m = todo.pop()
        if m in seen or m not in MODULES:
            continue
        seen.add(m)
        todo += imported_modules(m)
    assert seen - {NAME} <= hashed
    # ... with every module of control/ and sim/ but the analytic plant and the aliases ...
    physics = {m for m in MODULES if folder_of(m) in ("control", "sim")}
    assert hashed == physics - set(ALIASES) - {"lerobot_dsgrasp.sim.plant"}
    # ... and no file of the study code (grids, results folder, reports, the paper's numbers).
    assert not {m for m in hashed if folder_of(m) == "studies"}
