"""The paper's simulation numbers (Tables 1 and 2, the floor fit), for side-by-side reports.

Copied by hand from sections 5.1 and 6.3 of the paper; a sweep's `comparison` report
(`studies.report.comparison`) prints ours next to these, cell by cell.
"""

from __future__ import annotations

# Table 1 (k = 4000 N/m): method -> (F at closing exit N, grasp %, damage %).
TABLE1: dict[tuple[str, float | None], tuple[float, float, float]] = {
    ("strain", 0.7): (1.0, 100, 0),
    ("strain", 1.3): (1.0, 98, 0),
    ("strain", 1.4): (1.0, 100, 0),
    ("strain", 1.5): (1.2, 98, 0),
    ("strain", 2.0): (3.1, 100, 0),
    ("fixed_high", None): (11.4, 100, 100),
    ("fixed_low", None): (2.5, 68, 2),
}


TABLE2_K = (2000.0, 4000.0, 6000.0, 8000.0, 10000.0)
# Table 2: method row -> grasp / damage % per k in TABLE2_K.
TABLE2: dict[tuple[str, float | None], list[tuple[int, int]]] = {
    ("strain", 0.3): [(6, 0), (64, 0), (62, 0), (52, 0), (38, 0)],
    ("strain", 0.7): [(0, 0), (100, 0), (100, 0), (98, 0), (100, 0)],
    ("strain", 1.3): [(34, 0), (98, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 1.4): [(48, 0), (100, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 1.5): [(40, 6), (98, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 2.0): [(18, 76), (100, 0), (100, 0), (100, 0), (100, 0)],
    ("fixed_high", None): [(0, 100), (100, 100), (100, 100), (100, 100), (100, 96)],
    ("fixed_low", None): [(30, 70), (68, 2), (100, 0), (100, 0), (100, 0)],
}


# Fig. floor-speed (k = 1e4, eps = 0.7 %): settled strain = intercept + slope * v [mm/s].
FLOOR_INTERCEPT_PCT = 0.10
FLOOR_SLOPE_PCT_PER_MM_S = 0.093
# Section 5.1: settled strain at stop for eps <= 1.3 % across the grid.
FLOOR_RANGE_PCT = (0.35, 0.56)
# Section 6.1: measured true strain exceeded eps in this share of trials at eps >= 0.7 %.
OVER_BOUND_PCT = 0.8


# The operating point of the paper's tables (section 4.1): v = 5 mm/s, no refinement.
PAPER_V_CLOSE_MM_S = 5.0
