"""The events file ``beamroute.events/1`` (``docs/formats.md``, "Events"): parse ⇄ :class:`Event`.
What an event does to an instance is :mod:`beamroute.operations.events` (``docs/operations.md``).

An event happens at ``at_s`` seconds (the plan's clock) and is one of

* ``new_task`` — a visit node enters: ``xy_m`` (or, on a lane-graph instance, ``vertex``; or
  ``at_node`` j: where node j is — on a travel-matrix instance, which has no coordinates to measure
  from, the only way: the task gets node j's row and column of the matrix), optional
  ``service_s`` (default 5 s), ``window_s`` (default ``[at_s, l_0]``), ``conflicts_with`` (visit
  nodes it conflicts with, for instances whose pairs come without a model); it becomes visit
  node n + 1 (new tasks are numbered in the order they happen);
* ``cancel_task`` — visit ``node`` leaves (it must not have started);
* ``delay`` — ``robot`` stands still ``delay_s`` seconds from ``at_s`` (its current service, if any,
  lasts that much longer);
* ``robot_down`` / ``robot_up`` — ``robot`` stops where it is and serves nothing more / resumes;
* ``window`` — visit ``node``'s window becomes ``window_s`` (it must not have started).

Robots are 1-based and nodes numbered as in solution files. Reading checks the shape of every
event and names the field of the first bad one (``events field 'events[2].robot': …``);
whether a robot or node exists is checked against the plan when the events are applied.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..checks import finite, window
from ..errors import NamedFieldError
from ..instance import DEFAULTS, InstanceError
from ..instance_fields import check_task_names

__all__ = [
    "EVENTS_FORMAT",
    "EVENT_TYPES",
    "Event",
    "EventError",
    "events_from_dict",
    "events_to_dict",
    "group_by_time",
]

EVENTS_FORMAT = "beamroute.events/1"
#: every event type and the fields it requires / may have (besides ``at_s`` and ``type``)
EVENT_TYPES: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    "new_task": (
        frozenset(),
        frozenset({"xy_m", "vertex", "at_node", "service_s", "window_s", "conflicts_with", "name", "late_weight"}),
    ),
    "cancel_task": (frozenset({"node"}), frozenset()),
    "delay": (frozenset({"robot", "delay_s"}), frozenset()),
    "robot_down": (frozenset({"robot"}), frozenset()),
    "robot_up": (frozenset({"robot"}), frozenset()),
    "window": (frozenset({"node", "window_s"}), frozenset()),
}


class EventError(NamedFieldError):
    """A bad events file or an event that does not fit the plan; ``field`` names the part,
    ``reason`` what is wrong: ``events field 'events[2].at_s': …``."""

    label = "events"


@dataclass(frozen=True)
class Event:
    """One event (see the module docstring); unused fields are ``None``.

    Attributes:
        at: seconds on the plan's clock.
        type: one of :data:`EVENT_TYPES`.
        index: its position in the file (for messages: ``events[index]``).
        robot: 1-based robot.
        node: 1-based visit node.
        xy: ``(x, y)`` metres of a new task; ``vertex`` a lane-graph vertex name or index instead;
            ``at_node`` an existing node (0: the depot) whose place it takes instead.
        service: seconds of a new task's service.
        window: ``(open, close)`` seconds.
        delay: seconds.
        conflicts_with: visit nodes a new task conflicts with (explicit conflict pairs).
    """

    at: float
    type: str
    index: int = 0
    robot: int | None = None
    node: int | None = None
    xy: tuple[float, float] | None = None
    vertex: str | int | None = None
    service: float | None = None
    window: tuple[float, float] | None = None
    delay: float | None = None
    conflicts_with: tuple[int, ...] | None = None
    name: str = ""
    late_weight: float | None = None
    at_node: int | None = None

    @property
    def where(self) -> str:
        """``events[k]`` for messages."""
        return f"events[{self.index}]"


def _number(value: Any, name: str, *, positive: bool = False, minimum: float | None = None) -> float:
    return finite(
        value, name, "a finite number of seconds", minimum=minimum, above=0.0 if positive else None, error=EventError
    )


def _whole(value: Any, name: str, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise EventError(name, f"expected a {what} number (1-based, as in solution files), got {value!r:.60}")
    return int(value)


def _window(value: Any, name: str) -> tuple[float, float]:
    return window(value, name, error=EventError)


def _one(k: int, raw: Any) -> Event:
    where = f"events[{k}]"
    if not isinstance(raw, Mapping):
        raise EventError(where, f"expected an object with 'at_s' and 'type', got {raw!r:.60}")
    kind = raw.get("type")
    if not isinstance(kind, str) or kind not in EVENT_TYPES:
        raise EventError(f"{where}.type", f"unknown event type {kind!r:.40}; use one of {', '.join(EVENT_TYPES)}")
    if "at_s" not in raw:
        raise EventError(f"{where}.at_s", "missing; give the time of the event in seconds")
    at = _number(raw["at_s"], f"{where}.at_s")
    need, may = EVENT_TYPES[kind]
    for key in sorted(need):
        if key not in raw:
            raise EventError(f"{where}.{key}", f"missing; a {kind} event needs {', '.join(sorted(need))}")
    extra = sorted(set(raw) - need - may - {"at_s", "type"})
    if extra:
        raise EventError(
            f"{where}.{extra[0]}",
            f"not a field of a {kind} event; allowed: {', '.join(sorted(need | may | {'at_s', 'type'}))}",
        )
    fields: dict[str, Any] = {}
    if "robot" in raw:
        fields["robot"] = _whole(raw["robot"], f"{where}.robot", "robot")
    if "node" in raw:
        fields["node"] = _whole(raw["node"], f"{where}.node", "visit node")
    if "delay_s" in raw:
        fields["delay"] = _number(raw["delay_s"], f"{where}.delay_s", positive=True)
    if "window_s" in raw:
        fields["window"] = _window(raw["window_s"], f"{where}.window_s")
    if kind == "new_task":
        fields.update(_new_task_fields(raw, where))
    return Event(at=at, type=kind, index=k, **fields)


def _new_task_fields(raw: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    given = [key for key in ("xy_m", "vertex", "at_node") if key in raw]
    if not given:
        raise EventError(
            f"{where}.xy_m",
            "a new_task needs its place: give xy_m (metres), on a lane graph vertex, or "
            "at_node (an existing node: on a travel matrix the only way)",
        )
    if len(given) > 1:
        raise EventError(f"{where}.{given[1]}", f"a new_task has one place; give only one of {', '.join(given)}")
    if "at_node" in raw:
        j = raw["at_node"]
        if isinstance(j, bool) or not isinstance(j, int) or j < 0:
            raise EventError(
                f"{where}.at_node",
                f"expected a node number (0 = the depot, 1.. visit nodes as in solution files), got {j!r:.60}",
            )
        out["at_node"] = int(j)
    elif "xy_m" in raw:
        xy = raw["xy_m"]
        if not isinstance(xy, Sequence) or isinstance(xy, str) or len(xy) != 2:
            raise EventError(f"{where}.xy_m", f"expected [x, y] in metres, got {xy!r:.60}")
        out["xy"] = tuple(_number(v, f"{where}.xy_m") for v in xy)
    else:
        v = raw["vertex"]
        if isinstance(v, bool) or not isinstance(v, (str, int)):
            raise EventError(f"{where}.vertex", f"expected a vertex name or 0-based index, got {v!r:.60}")
        out["vertex"] = v
    out["service"] = _number(raw.get("service_s", DEFAULTS.service_s), f"{where}.service_s", positive=True)
    if "conflicts_with" in raw:
        cw = raw["conflicts_with"]
        if not isinstance(cw, Sequence) or isinstance(cw, str):
            raise EventError(f"{where}.conflicts_with", f"expected a list of visit nodes, got {cw!r:.60}")
        out["conflicts_with"] = tuple(sorted({_whole(v, f"{where}.conflicts_with", "visit node") for v in cw}))
    name = raw.get("name", "")
    try:
        check_task_names([name], 1)
    except InstanceError as exc:
        raise EventError(f"{where}.name", exc.reason) from None
    out["name"] = name
    if "late_weight" in raw:
        out["late_weight"] = _number(raw["late_weight"], f"{where}.late_weight", minimum=0.0)
    return out


def events_from_dict(data: Any) -> tuple[Event, ...]:
    """The events of an events document, in time order (events at one time in file order).

    Raises:
        EventError: not ``beamroute.events/1``, or the first malformed event (field named).
    """
    if not isinstance(data, Mapping) or data.get("format") != EVENTS_FORMAT:
        got = data.get("format") if isinstance(data, Mapping) else type(data).__name__
        raise EventError("format", f"expected an events file ({EVENTS_FORMAT!r}), got {got!r:.60}")
    raw = data.get("events")
    if not isinstance(raw, list):
        raise EventError("events", "missing or not a list; give a list of event objects")
    events = [_one(k, e) for k, e in enumerate(raw)]
    return tuple(sorted(events, key=lambda e: (e.at, e.index)))


def events_to_dict(events: Sequence[Event]) -> dict[str, Any]:
    """The events document of ``events`` (only the fields each one sets)."""
    out = []
    for e in events:
        d: dict[str, Any] = {"at_s": e.at, "type": e.type}
        for key, value in (
            ("robot", e.robot),
            ("node", e.node),
            ("delay_s", e.delay),
            ("vertex", e.vertex),
            ("at_node", e.at_node),
            ("service_s", e.service),
            ("conflicts_with", e.conflicts_with),
            ("late_weight", e.late_weight),
        ):
            if value is not None:
                d[key] = list(value) if isinstance(value, tuple) else value
        if e.xy is not None:
            d["xy_m"] = list(e.xy)
        if e.window is not None:
            d["window_s"] = list(e.window)
        if e.name:
            d["name"] = e.name
        out.append(d)
    return {"format": EVENTS_FORMAT, "events": out}


def group_by_time(events: Sequence[Event]) -> list[tuple[float, tuple[Event, ...]]]:
    """``[(t, events at t), …]`` in time order."""
    groups: dict[float, list[Event]] = {}
    for e in sorted(events, key=lambda e: (e.at, e.index)):
        groups.setdefault(e.at, []).append(e)
    return [(t, tuple(g)) for t, g in groups.items()]
