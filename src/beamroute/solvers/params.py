"""The knobs of the two engines small enough to need no package: the paper's MILP and the
enumeration (the LNS and CP-SAT engines keep theirs in ``lns/params.py`` and ``cpsat/params.py``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from .options import EngineParams

__all__ = ["MILPParams", "BruteParams"]


@dataclass(frozen=True, kw_only=True)
class MILPParams(EngineParams):
    """The paper's MILP on HiGHS (:mod:`beamroute.solvers.milp`).

    Attributes:
        verbose: print HiGHS's log.
        mip_feasibility_tolerance: HiGHS ``mip_feasibility_tolerance`` (integrality, rows).
        primal_feasibility_tolerance: HiGHS ``primal_feasibility_tolerance``.
    """

    engine: ClassVar[str] = "milp"
    verbose: bool = field(default=False, metadata={"help": "print HiGHS's log"})
    mip_feasibility_tolerance: float = 1e-9
    primal_feasibility_tolerance: float = 1e-9


@dataclass(frozen=True, kw_only=True)
class BruteParams(EngineParams):
    """Enumeration (:mod:`beamroute.solvers.brute`) has no knobs."""

    engine: ClassVar[str] = "brute"
