"""Every console script imports its command inside the Ctrl-C guard."""

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from lerobot_dsgrasp.cli import entry

ROOT = Path(__file__).resolve().parent.parent

# A Ctrl-C that lands while the command's own imports run (numpy, mujoco, lerobot): an import
# hook raises KeyboardInterrupt where the signal would, so the test does not race the clock.
CHILD = """
import sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            raise KeyboardInterrupt
        return None
sys.meta_path.insert(0, Interrupt())
sys.argv = [{prog!r}]
from lerobot_dsgrasp.cli import entry
getattr(entry, {func!r})()
"""


def scripts() -> dict[str, str]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def test_every_console_script_goes_through_the_guard_to_a_real_main():
    for prog, target in scripts().items():
        module, func = target.split(":")
        assert module == "lerobot_dsgrasp.cli.entry", (prog, target)
        assert entry.COMMANDS[func][0] == prog
        assert callable(getattr(entry, func))
        assert (ROOT / "lerobot_dsgrasp" / "cli" / f"{func}.py").exists()


@pytest.mark.parametrize(
    "func, module",
    [
        ("certify", "lerobot_dsgrasp.control"),  # certify's first heavy import
        ("sweep", "lerobot_dsgrasp.cli.sweep"),  # the command module itself
        ("audit", "numpy"),
    ],
)
def test_ctrl_c_during_the_imports_is_one_line_and_exit_130(func, module):
    prog, hint = entry.COMMANDS[func]
    child = CHILD.format(module=module, prog=prog, func=func)
    proc = subprocess.run(
        [sys.executable, "-c", child], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == f"{prog}: interrupted{hint}"
