"""Moved to lerobot_dsgrasp.audit.whatif; this alias stays for one release."""

from lerobot_dsgrasp.audit.whatif import (
    OPEN_LOOP_NOTE,
    RecordedSettings,
    WhatIf,
    WhatIfTrace,
    at_recorded_epsilon,
    classify,
    infer_recorded_settings,
    replay_controller,
    what_if,
)

__all__ = [
    "OPEN_LOOP_NOTE",
    "RecordedSettings",
    "WhatIf",
    "WhatIfTrace",
    "at_recorded_epsilon",
    "classify",
    "infer_recorded_settings",
    "replay_controller",
    "what_if",
]
