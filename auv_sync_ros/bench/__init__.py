"""``auv-sync bench``: one benchmark suite over the controller, the offline simulator, the ROS 2
graph (lockstep and realtime), the recorder and the analysis; JSON report plus a Markdown table."""

from auv_sync_ros.bench.budget import FULL, QUICK, Budget
from auv_sync_ros.bench.markdown import render
from auv_sync_ros.bench.results import NOT_AVAILABLE, SCHEMA, validate_report
from auv_sync_ros.bench.suite import run_suite

__all__ = ["FULL", "NOT_AVAILABLE", "QUICK", "SCHEMA", "Budget", "render", "run_suite", "validate_report"]
