"""Every console script answers --help (draccus builds help from field comments, and a bare
'%' in one breaks argparse's formatting)."""

import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


@pytest.mark.parametrize(
    "script",
    [
        "dsgrasp-sweep",
        "dsgrasp-audit",
        "dsgrasp-calibrate-noise",
        "dsgrasp-calibrate-alpha",
        "dsgrasp-trial",
        "dsgrasp-certify",
        "dsgrasp-plan",
        "dsgrasp-attach",
        "dsgrasp-friction",
    ],
)
def test_console_script_help(script):
    out = subprocess.run([BIN / script, "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage" in out.stdout.lower()


def test_lerobot_record_help_with_our_robot():
    out = subprocess.run(
        [BIN / "lerobot-record", "--robot.type=so101_dsgrasp", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "epsilon_pct" in out.stdout
