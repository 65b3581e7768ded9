"""Operations: a plan in a running shift (``docs/operations.md``).

* :mod:`.events` — the events file ``beamroute.events/1`` and what an event does to an instance;
* :mod:`.state` — each robot's track, and its state at time t;
* :mod:`.residual` — the residual problem of a re-plan (robots start where they are free);
* :mod:`.replan` — :func:`replan`: freeze what started, re-optimise the rest, stitch;
* :mod:`.document` — a schedule as a solution document (the flat re-plan history) and back.

Layer 12 (``docs/design/architecture.md``): above the solvers, the file formats and the
evaluation; below the verification (:mod:`beamroute.verify`), which judges re-plans.
"""

from .events import EVENT_TYPES, EVENTS_FORMAT, Event, EventError, events_from_dict, events_to_dict
from .replan import Change, ReplanStep, Schedule, changes, from_plan, replan, replan_once
from .residual import LEAD, ReplanError, Residual, build_residual
from .state import RobotState, Stop, Track, state_at, tracks_from_plan

__all__ = [
    "EVENT_TYPES",
    "EVENTS_FORMAT",
    "Event",
    "EventError",
    "events_from_dict",
    "events_to_dict",
    "Change",
    "ReplanStep",
    "Schedule",
    "changes",
    "from_plan",
    "replan",
    "replan_once",
    "LEAD",
    "Residual",
    "ReplanError",
    "build_residual",
    "RobotState",
    "Stop",
    "Track",
    "state_at",
    "tracks_from_plan",
]
