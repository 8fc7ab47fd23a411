"""Gait atlas: one gait problem solved over a grid of robot parameters, limits or settings.

``run_sweep(problem, ["system.params.L=0.3:0.9:7"], "atlas/")`` solves the problem at every
grid point, warm-starting each point from a solved neighbour (continuation), on a Dask
cluster (a LocalCluster by default) or serially, and writes a verified solution file per point
and a table; rerunning into the same folder resumes. See docs/sweeps.md.
"""

from .grid import Axis, SweepGrid, parse_vary
from .run import SweepProgress, SweepResult, run_sweep
from .store import load_sweep
from .table import RESULT_COLUMNS, read_table

__all__ = ["Axis", "SweepGrid", "parse_vary", "run_sweep", "SweepResult", "SweepProgress", "load_sweep",
           "read_table", "RESULT_COLUMNS"]
