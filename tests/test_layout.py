"""The package's shape (docs/architecture.md): layers import only downward, no two modules
import each other (directly or round a longer loop), the package root holds only __init__.py,
no module is over 400 lines, no module is an alias of another, and the code fingerprint
covers exactly the code that decides a trial's numbers."""

from __future__ import annotations

import ast
from pathlib import Path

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
            # `from pkg import sub` imports the submodule `pkg.sub`; it imports names of
            # pkg/__init__.py only if it names something else (every import runs the parent
            # package first, which is no edge of its own)
            subs = {f"{target}.{a.name}" for a in node.names} & MODULES.keys()
            found |= subs
            if len(subs) < len(node.names):
                found.add(target)
    return {m for m in found if m == NAME or m.startswith(NAME + ".")}


def test_every_folder_is_placed_in_a_layer():
    folders = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert folders == set(RANK), "add new folders to LAYERS (tests/test_layout.py)"


def test_the_package_root_holds_only_its_init():
    stray = sorted(p.name for p in PACKAGE.glob("*.py") if p.name != "__init__.py")
    assert not stray, f"move {stray} into the folder of their layer (LAYERS)"


def import_graph() -> dict[str, list[str]]:
    """Each package module -> the package modules it imports (itself left out)."""
    return {m: sorted(imported_modules(m) & MODULES.keys() - {m}) for m in MODULES}


def import_cycle(graph: dict[str, list[str]]) -> list[str]:
    """One loop of imports in `graph` (a, b, ..., a), or [] if there is none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done (no loop through it)
    for root in graph:
        if root in state:
            continue
        state[root], path, todo = 1, [root], [iter(graph[root])]
        while todo:
            child = next(todo[-1], None)
            if child is None:
                todo.pop()
                state[path.pop()] = 2
            elif state.get(child) == 1:
                return path[path.index(child) :] + [child]
            elif child not in state:
                state[child] = 1
                path.append(child)
                todo.append(iter(graph[child]))
    return []


def test_no_modules_import_each_other():
    # Every import counts: module level, inside functions and under TYPE_CHECKING. Where two
    # modules need the same names, those go to one module both import.
    cycle = import_cycle(import_graph())
    assert not cycle, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_loop():
    # the check above could pass by never seeing an edge: loops put in must be found
    assert import_cycle({"a": ["b"], "b": ["c"], "c": ["a"]}) == ["a", "b", "c", "a"]
    assert import_cycle({"a": ["b", "c"], "b": ["c"], "c": []}) == []
    graph = import_graph()
    draws, trial_config = "lerobot_dsgrasp.sim.draws", "lerobot_dsgrasp.sim.trial_config"
    assert trial_config in graph[draws]  # draws reads a TrialConfig (a TYPE_CHECKING import)
    graph[trial_config].append(draws)
    cycle = import_cycle(graph)
    assert cycle[0] == cycle[-1] and {draws, trial_config} <= set(cycle)


def test_no_module_is_an_alias_of_another():
    # No release has been made, so no old import path needs keeping: a moved module moves.
    said = {
        m
        for m, p in MODULES.items()
        if (ast.get_docstring(ast.parse(p.read_text())) or "").startswith("Moved to")
    }
    assert not said


def upward_imports(module: str) -> list[str]:
    """What `module` imports against the layering, each with the reason."""
    own = folder_of(module)
    bad = []
    for target in sorted(imported_modules(module)):
        other = folder_of(target)
        if other is None or other == own:
            continue
        elif own is None:
            bad.append(f"{target} (the package root imports nothing)")
        elif RANK[other] >= RANK[own] and (own, other) not in PEER_IMPORTS:
            bad.append(f"{target} ({other} is not below {own})")
    return bad


def test_imports_point_down_the_layers():
    bad = {m: upward_imports(m) for m in MODULES}
    assert not {m: b for m, b in bad.items() if b}


def test_the_peer_exceptions_are_still_needed():
    used = {(folder_of(m), folder_of(t)) for m in MODULES for t in imported_modules(m)}
    assert set(PEER_IMPORTS) <= used


def test_no_module_is_over_400_lines():
    lines = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    assert not {m: n for m, n in lines.items() if n > MAX_LINES}, "split them along their concepts"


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
    # ... with every module of control/ and sim/ but the analytic plant ...
    physics = {m for m in MODULES if folder_of(m) in ("control", "sim")}
    assert hashed == physics - {"lerobot_dsgrasp.sim.plant"}
    # ... and no file of the study code (grids, results folder, reports, the paper's numbers).
    assert not {m for m in hashed if folder_of(m) == "studies"}
