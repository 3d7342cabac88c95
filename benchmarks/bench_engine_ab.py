"""The paper preset's sweep on two installs, A and B, run in turn on one machine (issue 22).

    .venv/bin/python benchmarks/bench_engine_ab.py \\
        --a=/old/.venv/bin/python:/old/checkout --b=.venv/bin/python --repeats=3

Each side is `PYTHON[:CHECKOUT]`: the interpreter of a venv and, optionally, a source checkout
put first on its PYTHONPATH (the "before" code on the "before" venv; no checkout: that venv's
own install). The two sides run `benchmarks/bench_sweep.py` (this folder's) alternately,
A B A B ..., so a load that comes and goes on a shared machine falls on both; each run is the
full paper preset (`--n_seeds=50`, 2000 trials) on the local pool unless told otherwise. It
prints every run's wall time, mj_step time and wall / physics alone, then the medians and
B's wall over A's. Nothing is asserted: the figures depend on the machine and its load, which
is printed with them.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
WALL = re.compile(r"wall (\d+\.\d+) s")
STEP = re.compile(r"(\d+\.\d+) us each")
RATIO = re.compile(r"physics alone = (\d+\.\d+)x")
ENGINE = re.compile(r"mujoco (\S+),")


def side(spec: str) -> tuple[str, dict[str, str]]:
    python, _, checkout = spec.partition(":")
    if not Path(python).is_file():
        raise SystemExit(f"--a/--b={spec!r}: {python!r} is not a file: expected PYTHON[:CHECKOUT]")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if checkout:
        if not (Path(checkout) / "lerobot_dsgrasp").is_dir():
            raise SystemExit(f"--a/--b={spec!r}: {checkout!r} holds no lerobot_dsgrasp package")
        env["PYTHONPATH"] = str(Path(checkout).resolve())
    return python, env


def once(python: str, env: dict[str, str], extra: list[str]) -> dict[str, float | str]:
    cmd = [python, str(HERE / "bench_sweep.py"), *extra]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    text = out.stdout
    return {
        "wall": float(WALL.search(text).group(1)),
        "step_us": float(STEP.search(text).group(1)),
        "ratio": float(RATIO.search(text).group(1)),
        "mujoco": ENGINE.search(text).group(1),
        "load": text.strip().splitlines()[-1].removeprefix("   load average after: "),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True, help="PYTHON[:CHECKOUT], the before")
    ap.add_argument("--b", required=True, help="PYTHON[:CHECKOUT], the after")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--n_seeds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    if args.repeats < 1:
        raise SystemExit(f"--repeats={args.repeats} is invalid: expected 1 or more")
    sides = {"A": side(args.a), "B": side(args.b)}
    extra = [f"--n_seeds={args.n_seeds}", f"--workers={args.workers}", "--executor=local"]
    sys.path.insert(0, str(HERE))
    from machine import describe

    print(f"machine: {describe()}")
    runs: dict[str, list[dict]] = {"A": [], "B": []}
    for i in range(args.repeats):
        for name in ("A", "B"):
            r = once(*sides[name], extra)
            runs[name].append(r)
            print(
                f"run {i + 1} {name} (mujoco {r['mujoco']}): wall {r['wall']:.2f} s, "
                f"mj_step {r['step_us']:.1f} us, wall / physics alone {r['ratio']:.3f}x, "
                f"load after {r['load']}",
                flush=True,
            )
    med = {
        n: {k: statistics.median(r[k] for r in rs) for k in ("wall", "step_us", "ratio")}
        for n, rs in runs.items()
    }
    for n in ("A", "B"):
        m = med[n]
        print(
            f"median {n}: wall {m['wall']:.2f} s, mj_step {m['step_us']:.1f} us, "
            f"wall / physics alone {m['ratio']:.3f}x"
        )
    pairs = [b["wall"] / a["wall"] for a, b in zip(runs["A"], runs["B"], strict=True)]
    print(
        f"B / A wall: medians {med['B']['wall'] / med['A']['wall']:.3f}x; per adjacent pair "
        + ", ".join(f"{p:.3f}x" for p in pairs)
    )


if __name__ == "__main__":
    main()
