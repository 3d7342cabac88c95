"""The friction study behind docs/results.md's "Friction model" section (`dsgrasp-friction`).

1. Coulomb check: where a grip of force F slips under a growing load, against 2 mu F
   (sim/friction_probe.py), for each pad friction and grip force, on each contact setting.
2. Sensitivity rows: the same trials under every named contact setting (sim/contact.py):
   the review's cells on the paper preset's scene and law (pad friction 5, a 50 g cube, the
   gentle lift, the paper's law and close: k = 2000 and 4000 N/m x epsilon = 0.3 and 1.4 %),
   cells on that scene at realistic pad friction (0.5 and 1.2, k = 4000, the paper's law at
   1.4 % and fixed_high) where the object must also be still at the top (cube speed under
   1 mm/s), and the realistic preset's own trials (configs/sweep/realistic.yaml: push, drawn
   objects, fast lift, shake, the default close and hold law) at k = 4000.

Every trial is deterministic, so the tables are reproducible to the digit; `quick` runs one
seed and one grip per cell (the tests' form).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.sim.contact import CONTACT_SETTINGS
from lerobot_dsgrasp.sim.friction_probe import SlipThreshold, slip_threshold
from lerobot_dsgrasp.sim.trial import get_scene, run_trial
from lerobot_dsgrasp.sim.trial_config import TrialConfig

from .config import repo_preset_trial

SENSITIVITY_SETTINGS = (
    "mujoco_default",
    "impratio20",
    "impratio200_solref",
    "paper",
    "noslip",
    "realistic",
)
COULOMB_FRICTIONS = (0.5, 0.8, 1.2)
COULOMB_GRIPS_N = (0.6, 1.5, 4.0)
STILL_MM_S = 1.0


@dataclass
class FrictionStudyConfig:
    output_dir: str = "outputs/friction"
    quick: bool = False  # one seed a cell, one grip force: the tests' form
    n_seeds: int = 8
    contacts: list[str] = dataclasses.field(default_factory=lambda: list(SENSITIVITY_SETTINGS))

    def __post_init__(self) -> None:
        bad = [c for c in self.contacts if c not in CONTACT_SETTINGS]
        if bad or not self.contacts:
            raise ValueError(
                f"FrictionStudyConfig.contacts={self.contacts!r} is invalid; accepted: a "
                "non-empty list drawn from " + " | ".join(CONTACT_SETTINGS)
            )
        if not (isinstance(self.n_seeds, int) and self.n_seeds >= 1):
            raise ValueError(
                f"FrictionStudyConfig.n_seeds={self.n_seeds!r} is invalid; accepted: an int >= 1"
            )


def coulomb_rows(contact: str, quick: bool) -> list[SlipThreshold]:
    scene = get_scene(None, contact)
    grips = COULOMB_GRIPS_N[1:2] if quick else COULOMB_GRIPS_N
    return [
        slip_threshold(scene, friction=mu, grip_force_n=f)
        for mu in COULOMB_FRICTIONS
        for f in grips
    ]


def _paper_law() -> dict:
    """The paper preset's law and close (configs/sweep/paper.yaml), as the review ran its cells."""
    keep = ("hold_law", "baseline", "v_close_mm_s", "v_persist_mm_s", "allow_below_floor")
    return {k: v for k, v in dataclasses.asdict(repo_preset_trial("paper")).items() if k in keep}


def _paper_cells() -> list[tuple[str, dict]]:
    return [
        (f"paper scene, k = {k:g}, ε = {e:g} %", dict(k_n_per_m=k, epsilon_pct=e, **_paper_law()))
        for k in (2000.0, 4000.0)
        for e in (0.3, 1.4)
    ]


def _realistic_cells() -> list[tuple[str, dict]]:
    cells, law = [], _paper_law()
    for mu in (0.5, 1.2):
        for method in ("strain", "fixed_high"):
            label = f"μ = {mu:g}, k = 4000, {method}" + (" 1.4 %" if method == "strain" else "")
            cells.append(
                (label, dict(method=method, friction=mu, k_n_per_m=4000.0, epsilon_pct=1.4, **law))
            )
    return cells


def _preset_cells() -> list[tuple[str, dict]]:
    base = dataclasses.asdict(repo_preset_trial("realistic"))
    return [
        (f"realistic preset, k = 4000, {m}", {**base, "method": m, "k_n_per_m": 4000.0})
        for m in ("strain", "fixed_high")
    ]


def sensitivity_rows(cfg: FrictionStudyConfig) -> list[dict]:
    """One row per (contact setting, cell): grasp %, slip and top speed (median, max)."""
    n = 1 if cfg.quick else cfg.n_seeds
    rows = []
    for contact in cfg.contacts:
        for label, kw in _paper_cells() + _realistic_cells() + _preset_cells():
            results = [
                run_trial(TrialConfig(**{**kw, "seed": s, "contact": contact})) for s in range(n)
            ]
            speed = np.array([r.cube_speed_top_mm_s for r in results])
            held = np.array([r.success for r in results])
            slip = np.array([r.gap_change_mm for r in results])
            rows.append(
                dict(
                    contact=contact,
                    cell=label,
                    n=n,
                    grasp_pct=100.0 * float(np.mean([r.success for r in results])),
                    # of the held objects (a dropped one lies still on the table)
                    still_pct=100.0 * float(np.mean(speed[held] < STILL_MM_S))
                    if held.any()
                    else float("nan"),
                    slip_median_mm=float(np.median(slip)),
                    speed_median_mm_s=float(np.median(speed)),
                    speed_max_mm_s=float(speed.max()),
                )
            )
    return rows


def _pct(x: float) -> str:
    return "–" if x != x else f"{x:.0f} %"


def markdown(coulomb: dict[str, list[SlipThreshold]], sensitivity: list[dict]) -> str:
    lines = [
        "# Friction model: Coulomb check and sensitivity",
        "",
        "## Slip threshold against 2 mu F",
        "",
        "| contact | μ | grip F (N) | 2 μ F (N) | load at slip (N) | ratio |",
        "|---|---|---|---|---|---|",
    ]
    for contact, rows in coulomb.items():
        for t in rows:
            lines.append(
                f"| {contact} | {t.friction:g} | {t.grip_force_n:.2f} | {t.predicted_n:.2f} | "
                f"{t.load_at_slip_n:.2f} | {t.ratio:.2f} |"
            )
    lines += [
        "",
        "## Sensitivity: the same cells under each contact setting",
        "",
        "grasp % / still % (top speed < 1 mm/s) / median slip (mm) / top speed median, max (mm/s)",
        "",
        "| contact | cell | n | grasp | still | slip | speed median | speed max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in sensitivity:
        lines.append(
            f"| {r['contact']} | {r['cell']} | {r['n']} | {r['grasp_pct']:.0f} % | "
            f"{_pct(r['still_pct'])} | {r['slip_median_mm']:.2f} | "
            f"{r['speed_median_mm_s']:.2f} | {r['speed_max_mm_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def run(cfg: FrictionStudyConfig) -> Path:
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    coulomb = {c: coulomb_rows(c, cfg.quick) for c in ("realistic", "paper")}
    text = markdown(coulomb, sensitivity_rows(cfg))
    path = out / "friction.md"
    path.write_text(text)
    return path
