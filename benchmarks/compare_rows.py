"""Two results folders of the same sweep, trial by trial: what an engine or code change moved.

    .venv/bin/python benchmarks/compare_rows.py outputs/ab/paper_mj3 outputs/ab/paper_mj4

Matches the `trials.jsonl` rows of both folders by trial key (the same grid on both sides is
required), ignores `trial_wall_s` and `code`, and prints the non-float fields that differ
(success, damage, outcome, ticks: each row listed) and, per float field, how many rows differ
and the largest and median relative difference. NaN on both sides counts as equal.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
from pathlib import Path

IGNORED = {"trial_wall_s", "code"}


def rows(folder: str) -> dict[str, dict]:
    path = Path(folder) / "trials.jsonl"
    if not path.is_file():
        raise SystemExit(
            f"{folder!r} holds no trials.jsonl: expected a dsgrasp-sweep results folder"
        )
    out = {}
    for line in path.read_text().splitlines():
        row = json.loads(line)
        out[row["key"]] = row
    return out


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def main() -> None:
    if len(sys.argv) != 3:
        raise SystemExit("usage: compare_rows.py FOLDER_A FOLDER_B")
    a, b = rows(sys.argv[1]), rows(sys.argv[2])
    if a.keys() != b.keys():
        raise SystemExit(
            f"the folders hold different trials ({len(a)} and {len(b)} keys, "
            f"{len(a.keys() ^ b.keys())} in one only): expected the same sweep on both sides"
        )
    discrete: dict[str, list] = {}
    relative: dict[str, list[float]] = {}
    for key, ra in a.items():
        rb = b[key]
        for field in sorted((ra.keys() | rb.keys()) - IGNORED):
            va, vb = ra.get(field), rb.get(field)
            if same(va, vb):
                continue
            if isinstance(va, float) and isinstance(vb, float):
                scale = max(abs(va), abs(vb), 1e-12)
                relative.setdefault(field, []).append(abs(va - vb) / scale)
            else:
                discrete.setdefault(field, []).append((key, va, vb))
    print(f"{len(a)} trials in both folders")
    if not discrete:
        print("non-float fields: all equal")
    for field, diffs in discrete.items():
        print(f"{field}: {len(diffs)} rows differ, e.g. {diffs[:3]}")
    if not relative:
        print("float fields: all equal")
    for field, rel in sorted(relative.items(), key=lambda kv: -max(kv[1])):
        print(
            f"{field}: {len(rel)} rows differ, relative difference max {max(rel):.2e}, "
            f"median {statistics.median(rel):.2e}"
        )


if __name__ == "__main__":
    main()
