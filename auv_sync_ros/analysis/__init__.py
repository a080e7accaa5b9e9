"""Analysis of runs (offline or recorded): the paper's figure set and report.md.

- :func:`auv_sync_ros.analysis.figures.write_figure_set` -- Figs. 4-19 of Chai et al. (2025) as PNG.
- :func:`auv_sync_ros.analysis.report.write_report` -- report.md: Table 3, all metrics, figure links.

Both take runs keyed by controller name (``osm_adp``, ``adp``); one run works as well as two.
:func:`auv_sync_ros.analysis.compare.write_comparison` writes both plus ``metrics.json``;
:func:`auv_sync_ros.analysis.read.read_trajectory` reads any rosbag2 MCAP bag into a Trajectory.
"""

from auv_sync_ros.analysis.figures import FIGURE_NAMES, iter_figures, write_figure_set
from auv_sync_ros.analysis.report import PAPER_TABLE3, write_report

__all__ = ["FIGURE_NAMES", "PAPER_TABLE3", "iter_figures", "write_figure_set", "write_report"]
