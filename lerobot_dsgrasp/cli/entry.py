"""The console scripts' entry points: each imports its command inside the Ctrl-C guard.

A console script imports its module before it calls `main()`, and the commands' imports
(numpy, mujoco, lerobot, torch) take from a tenth of a second to several seconds; a Ctrl-C
there would end in a traceback. Here the import runs inside the guard, so Ctrl-C at any point
ends with one line on stderr and exit 130, as the commands' own handlers do once they run.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

# command module -> (program name, what the interrupted line adds)
COMMANDS = {
    "sweep": ("dsgrasp-sweep", "; rerun the same command to resume"),
    "audit": ("dsgrasp-audit", ""),
    "calibrate_noise": ("dsgrasp-calibrate-noise", ", nothing written"),
    "calibrate_alpha": ("dsgrasp-calibrate-alpha", ", nothing written"),
    "trial": ("dsgrasp-trial", "; rerun the same command to resume"),
    "demo": ("dsgrasp-demo", ""),
    "attach": ("dsgrasp-attach", ""),
    "friction": ("dsgrasp-friction", ""),
    "certify": ("dsgrasp-certify", ""),
    "plan": ("dsgrasp-plan", "; rerun the same command to resume"),
    "holding_load": ("dsgrasp-holding-load", ""),
}


def run(name: str) -> None:
    prog, hint = COMMANDS[name]
    try:
        main = importlib.import_module(f"lerobot_dsgrasp.cli.{name}").main
        code = main()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted{hint}", file=sys.stderr)
        code = 130
    sys.exit(code)


def _entry(name: str) -> Callable[[], None]:
    def main() -> None:
        run(name)

    main.__name__ = main.__qualname__ = name
    return main


# the console scripts' targets (pyproject.toml: dsgrasp-sweep = "lerobot_dsgrasp.cli.entry:sweep")
sweep = _entry("sweep")
audit = _entry("audit")
calibrate_noise = _entry("calibrate_noise")
calibrate_alpha = _entry("calibrate_alpha")
trial = _entry("trial")
demo = _entry("demo")
attach = _entry("attach")
friction = _entry("friction")
certify = _entry("certify")
plan = _entry("plan")
holding_load = _entry("holding_load")
