"""The control core is pure: importing it pulls in no torch, lerobot or mujoco."""

import subprocess
import sys


def test_control_import_is_light_in_a_fresh_interpreter():
    code = (
        "import sys, lerobot_dsgrasp.control, lerobot_dsgrasp.sim.plant;"
        "heavy = [m for m in ('torch', 'lerobot', 'mujoco') if m in sys.modules];"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
