"""Test-session setup: nothing the suite runs writes into the user's LeRobot cache.

The dsgrasp robots write a telemetry sidecar per session under $HF_LEROBOT_HOME by default;
point HF_LEROBOT_HOME at a fresh temporary folder before anything reads it (lerobot reads it
once, at import; the sidecar's default root reads it at each connect).
"""

from __future__ import annotations

import os
import tempfile


def pytest_configure(config):
    home = tempfile.mkdtemp(prefix="dsgrasp_tests_hf_lerobot_")
    os.environ["HF_LEROBOT_HOME"] = home
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
