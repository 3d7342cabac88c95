"""Moved to lerobot_dsgrasp.audit.report; this alias stays for one release."""

from lerobot_dsgrasp.audit.report import (
    audit_table,
    plot_episode,
    summary,
    whatif_table,
    write_json,
)

__all__ = ["audit_table", "plot_episode", "summary", "whatif_table", "write_json"]
