"""The README's Python example runs and its claim holds."""

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).parents[1] / "README.md"


def test_readme_example_runs_and_stays_below_epsilon():
    block = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    out = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, check=True)
    true_strain = float(re.search(r"true strain ([\d.]+)%", out.stdout).group(1))
    assert 0 < true_strain <= 1.5
