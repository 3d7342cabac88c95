"""Tables and figures of a sweep's results folder (paper Tables 1, 2 and figures of 5.1, 6.3).

- `cells`: rows grouped by (setting, k), the unit of every table and figure;
- `tables`: Table 1, Table 2, per-cell details, the results CSV, the terminal digest;
- `floor`: the detection floor against closing speed, and the certified bound;
- `figures`: heatmap, floor vs speed, bound profile, per-trial traces (PNG);
- `comparison`: ours beside the paper's numbers (`studies.paper_reference`);
- `writer`: `write_reports`, everything a sweep's `reports` list asks for.

Everything works on plain result rows (dicts of `TrialResult.as_row()` plus the sweep's key),
so it is tested on hand-made rows and reused on any finished folder.
"""

from .cells import (
    METHOD_ORDER,
    Cell,
    Setting,
    aggregate,
    fmt_eps,
    nanmean,
    report_label,
    setting_of,
    to_float,
)
from .comparison import comparison_markdown
from .figures import SEGMENT_NAMES, bound_png, floor_png, heatmap_png, trace_png
from .floor import (
    FloorFit,
    analytic_floor_fit,
    analytic_floor_pct,
    bound_exceedance,
    bound_markdown,
    bound_table,
    floor_fit_markdown,
    floor_fits,
)
from .tables import (
    details_markdown,
    digest_lines,
    table1_markdown,
    table2_markdown,
    write_csv,
)
from .writer import write_reports

__all__ = [
    "METHOD_ORDER",
    "SEGMENT_NAMES",
    "Cell",
    "FloorFit",
    "Setting",
    "aggregate",
    "analytic_floor_fit",
    "analytic_floor_pct",
    "bound_exceedance",
    "bound_markdown",
    "bound_png",
    "bound_table",
    "comparison_markdown",
    "details_markdown",
    "digest_lines",
    "floor_fit_markdown",
    "floor_fits",
    "floor_png",
    "fmt_eps",
    "heatmap_png",
    "nanmean",
    "report_label",
    "setting_of",
    "table1_markdown",
    "table2_markdown",
    "to_float",
    "trace_png",
    "write_csv",
    "write_reports",
]
