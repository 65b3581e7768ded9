"""Every file format beamroute reads or writes, parse ⇄ dataclasses (layer 9 of
``docs/design/architecture.md``: no engine, operation, evaluation or verification is imported;
:mod:`beamroute.verify` judges what is read here).

* :mod:`.instance_json` — the instance file (SPEC §8, ``docs/formats.md``):
  :func:`read_instance`, :func:`write_instance`, :func:`instance_to_dict`, :func:`instance_from_dict`;
* :mod:`.solution_json` — the solution file: :func:`read_solution`, :func:`write_solution`;
* :mod:`.history` — a re-planned solution's flat history (``beamroute.solution/2``), and
  :mod:`.nested` — the versions, and the nested re-plan files of ``/1`` converted on read;
* :mod:`.vrplib` — Solomon and VRPLIB instances (and VRPLIB solution files):
  :func:`read_solomon`, :func:`read_vrplib`, :func:`read_vrplib_solution`;
* :mod:`.inputs` — the one guarded entry of every input file (:func:`~.inputs.read_text_file`);
* :mod:`.radio_map` — radio maps (``.npz``): :func:`read_radio_map`, member by member;
* :mod:`.atomic` — the one writer of every output: :func:`atomic_write_text`,
  :func:`atomic_write_bytes`, :func:`atomic_open`, :func:`atomic_path` (a reader never sees half a
  file; a folder, device or FIFO is never replaced: :class:`NotRegularFileError`).
"""

from .atomic import NotRegularFileError, atomic_open, atomic_path, atomic_write_bytes, atomic_write_text
from .instance_json import (
    INSTANCE_FORMAT,
    instance_from_dict,
    instance_to_dict,
    instance_to_json,
    read_instance,
    write_instance,
)
from .radio_map import read_radio_map
from .solution_json import SOLUTION_FORMAT, Solution, read_solution, solution_to_dict, write_solution
from .vrplib import read_solomon, read_vrplib, read_vrplib_solution

__all__ = [
    "read_instance",
    "write_instance",
    "instance_to_dict",
    "instance_from_dict",
    "instance_to_json",
    "INSTANCE_FORMAT",
    "read_solution",
    "write_solution",
    "solution_to_dict",
    "Solution",
    "SOLUTION_FORMAT",
    "read_solomon",
    "read_vrplib",
    "read_vrplib_solution",
    "atomic_write_text",
    "atomic_write_bytes",
    "atomic_open",
    "atomic_path",
    "NotRegularFileError",
    "read_radio_map",
]
