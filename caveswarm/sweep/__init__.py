"""Parameter sweeps: sweep files (grid.py), local or Ray runners (runner.py), the SQLite results
store (store.py) and reports (report.py). Sits on top of everything; nothing imports it."""

from caveswarm.sweep.grid import DEFAULT_RUN, Run, Sweep, load_sweep, run_key, sweep_from_dict
from caveswarm.sweep.runner import SweepSummary, execute, run_sweep
from caveswarm.sweep.store import Store

__all__ = [
    "DEFAULT_RUN",
    "Run",
    "Store",
    "Sweep",
    "SweepSummary",
    "execute",
    "load_sweep",
    "run_key",
    "run_sweep",
    "sweep_from_dict",
]
