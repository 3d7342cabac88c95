"""Run every benchmarks/bench_*.py in turn (make bench)."""

import runpy
import sys
from pathlib import Path

here = Path(__file__).parent
sys.path.insert(0, str(here))
for path in sorted(here.glob("bench_*.py")):
    print(f"\n== {path.name}")
    runpy.run_path(str(path), run_name="__main__")
