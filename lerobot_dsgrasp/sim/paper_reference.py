"""Moved to the lerobot_dsgrasp.studies package; this alias stays for one release."""

from lerobot_dsgrasp.studies.paper_reference import (
    FLOOR_INTERCEPT_PCT,
    FLOOR_RANGE_PCT,
    FLOOR_SLOPE_PCT_PER_MM_S,
    OVER_BOUND_PCT,
    PAPER_V_CLOSE_MM_S,
    TABLE1,
    TABLE2,
    TABLE2_K,
)
from lerobot_dsgrasp.studies.report.comparison import comparison_markdown

__all__ = [
    "FLOOR_INTERCEPT_PCT",
    "FLOOR_RANGE_PCT",
    "FLOOR_SLOPE_PCT_PER_MM_S",
    "OVER_BOUND_PCT",
    "PAPER_V_CLOSE_MM_S",
    "TABLE1",
    "TABLE2",
    "TABLE2_K",
    "comparison_markdown",
]
