"""Monte-Carlo experiments: the paper's study as data, run in parallel, resumable.

* :mod:`.config` — :class:`SweepConfig` (the study as data) and :class:`Task`, seeds derived;
* :mod:`.worker` — :func:`run_task`: one instance, both schemes, the CUA tie-break, rates;
* :mod:`.runner` — executors (process pool, Dask, serial), checkpoints;
* :mod:`.results_csv` — ``results.csv``, written and read;
* :mod:`.paper` — the paper's figures and tables as functions of the results table;
* :mod:`.report` — ``report.md``: the paper's numbers beside ours.
"""

from .config import SweepConfig, Task, channel_seed, instance_seed, tie_break_seed
from .results_csv import read_csv
from .runner import DaskExecutor, LocalExecutor, SerialExecutor, run_sweep
from .worker import run_task

__all__ = [
    "SweepConfig",
    "Task",
    "instance_seed",
    "channel_seed",
    "tie_break_seed",
    "run_sweep",
    "read_csv",
    "LocalExecutor",
    "DaskExecutor",
    "SerialExecutor",
    "run_task",
]
