"""The solution file (SPEC §8, ``docs/formats.md``): a result, its evaluation and its instance
in one JSON document.

A solution file stands alone: it embeds its instance under ``"instance"`` (the instance
format of :mod:`beamroute.formats.instance_json`), so that ``beamroute animate plan.json``,
re-evaluation and validation need nothing else.

Batteries (``docs/formats.md``, "Solution file"): a route of a plan with charging stops has
``charges`` (each ``{"charger", "after_position", "start_s", "end_s", "wh"}``, the charger by
name), a route of a robot with a battery ``energy_wh`` (on arrival at each of its nodes) and
``return_energy_wh``; the energies are claims (:mod:`beamroute.verify.claims` checks them).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__
from ..instance import Instance, InstanceError, short_repr
from ..objective import OBJECTIVES, Objective, ObjectiveError, drop_cost, lateness
from ..plan import Collision, Plan
from ..radio_maps import RadioMapError
from ..solvers.result import Status
from .atomic import atomic_write_text
from .instance_json import instance_from_dict, instance_to_dict, parse_json, read_text_file
from .json_numbers import json_path
from .nested import SOLUTION_FORMAT, SOLUTION_FORMATS, check_solution_numbers, flat_document
from .radio_map import read_radio_map
from .solution_routes import (
    CHARGE_KEYS,
    RouteEnergy,
    _finite,
    _routes_and_energy,
    _whole,
    plan_from_routes_json,
    routes_from_json,
    routes_to_json,
)

if TYPE_CHECKING:  # annotations only: a file format imports no evaluation and no engine
    from ..evaluate import Evaluation
    from ..solvers.result import Result

__all__ = [
    "SOLUTION_FORMAT",
    "Solution",
    "solution_to_dict",
    "write_solution",
    "read_solution",
    "routes_to_json",
    "plan_from_routes_json",
    "routes_from_json",
    "collision_to_dict",
    "evaluation_to_dict",
    "solution_from_dict",
    "ROUNDING_S",
    "solution_to_json",
    "objective_from_dict",
    "route_names",
    "CHARGE_KEYS",
    "RouteEnergy",
]


#: Times and objectives are written rounded to this many seconds (9 decimals).
ROUNDING_S = 1e-9


@dataclass(frozen=True)
class Solution:
    """What a solution file holds: its instance, plan (``None`` without routes), the reported
    numbers (``None``: not stated), and the whole document as ``data``.

    ``travel_time``, ``makespan`` and ``collision_pairs`` are the file's ``travel_time_s``,
    ``makespan_s`` and the node pairs of its ``collisions`` list; ``objective_spec`` is its
    ``objective_name`` (with ``objective_weights``). ``energy_wh``: per route of the plan (robot
    order) its stated ``(energy_wh, return_energy_wh)`` (each ``None`` when not stated), or
    ``None`` when no route states one.
    """

    instance: Instance
    plan: Plan | None
    scheme: str
    solver: str
    status: Status
    objective: float | None
    bound: float | None
    gap: float | None
    runtime: float
    data: dict[str, Any]
    objective_spec: Objective = field(default_factory=Objective)
    travel_time: float | None = None
    makespan: float | None = None
    collision_pairs: tuple[tuple[int, int], ...] | None = None
    rate_mbps: tuple[float, tuple[float, ...]] | None = None
    energy_wh: tuple[RouteEnergy, ...] | None = None


def _round(value: float | None) -> float | None:
    """A number as written: rounded to 9 decimals; ``None`` (``null``) when missing or not finite
    (a solution file holds finite numbers only)."""
    return None if value is None or not math.isfinite(value) else round(float(value), 9)


def collision_to_dict(collision: Collision) -> dict:
    """One entry of the solution file's ``collisions`` list."""
    return {"nodes": list(collision.nodes), "robots": list(collision.robots), "overlap_s": round(collision.overlap, 9)}


def evaluation_to_dict(evaluation: Evaluation) -> dict:
    """The ``collisions`` and ``rate`` parts of the solution file (``rate`` only with a network)."""
    out: dict[str, Any] = {"collisions": [collision_to_dict(c) for c in evaluation.collisions]}
    rates, overall = evaluation.rate_bps, evaluation.overall_mbps  # both None without a network
    if rates is not None and overall is not None:
        out["rate"] = {
            "overall_mbps": round(overall, 6),
            "per_node_mbps": [None if np.isnan(r) else round(float(r) / 1e6, 6) for r in rates],
            "interference": evaluation.interference,
        }
    if evaluation.objective_parts:
        out["objective_parts"] = {k: _round(v) for k, v in evaluation.objective_parts.items()}
    return out


def objective_from_dict(spec: Any) -> Objective:
    """The :class:`Objective` of a solution file's ``objective_spec`` (``docs/formats.md``).

    Raises:
        InstanceError: naming ``objective_spec`` when it is not a valid spec.
    """
    if not isinstance(spec, dict):
        raise InstanceError(
            "objective_spec", f'expected an object like {{"kind": "rate_aware", ...}}, got {short_repr(spec)}'
        )
    unknown = sorted(
        set(spec) - {"kind", "weights", "rate_weight_s_per_mbit", "interference", "radio_map", "weights_fading"}
    )
    if unknown:
        raise InstanceError(
            "objective_spec",
            f"unknown field(s) {unknown}; allowed: kind, weights, "
            "rate_weight_s_per_mbit, interference, radio_map, weights_fading",
        )
    rmap = None
    if "radio_map" in spec:
        where = spec["radio_map"]
        if not isinstance(where, str) or not where:
            raise InstanceError(
                "objective_spec.radio_map",
                f"expected the path of the .npz the objective's weights came from, got {short_repr(where)}",
            )
        try:
            rmap = read_radio_map(where)
        except RadioMapError as exc:
            raise InstanceError("objective_spec.radio_map", str(exc)) from None
    try:
        return Objective(
            str(spec.get("kind", "travel_time")),
            tuple(spec.get("weights", (1.0, 0.0))),
            spec.get("rate_weight_s_per_mbit", 0.0),
            spec.get("interference", "all"),
            rmap,
            # a file without the field was solved with the weights before 0.8.0
            spec.get("weights_fading", "mean"),
        )
    except (ObjectiveError, TypeError) as exc:
        raise InstanceError("objective_spec", str(exc)) from None


def route_names(instance: Instance, plan: Plan) -> dict[str, list[list[str]]]:
    """``{"route_names": [...]}``, the routes as task labels (:meth:`Instance.task_label`:
    the task name, else the lane-graph vertex, else ``""``), when some task has one; ``{}``
    otherwise (an extension of SPEC §8 for people: ``routes`` stays the data)."""
    if not any(instance.task_label(v) for v in range(1, instance.n + 1)):
        return {}
    return {"route_names": [[instance.task_label(v) for v in route] for route in plan.routes]}


def solution_to_dict(instance: Instance, result: Result, evaluation: Evaluation | None = None) -> dict:
    """The SPEC §8 solution document of a result (and its evaluation, if given)."""
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT,
        "scheme": result.scheme,
        "solver": result.solver,
        "solver_version": result.solver_version,
        "beamroute_version": __version__,
        "status": result.status.value,
        "objective_name": result.objective_name,
        **({"objective_weights": list(result.objective_spec.weights)} if result.objective_name == "weighted" else {}),
        "objective_s": _round(result.objective),
        "bound_s": _round(result.bound),
        "gap": _round(result.gap),
        "runtime_s": round(result.runtime, 6),
        "build_time_s": round(result.build_time, 6),
        "message": result.message,
        "routes": [] if result.plan is None else routes_to_json(result.plan, instance),
    }
    if result.plan is not None:
        out.update(route_names(instance, result.plan))
        out["travel_time_s"] = _round(result.plan.travel_time(instance))
        out["makespan_s"] = _round(result.plan.makespan())
        if instance.late_weight is not None:  # soft windows: seconds late per late node
            late = lateness(instance, result.plan)
            out["lateness"] = [{"node": int(v) + 1, "late_s": _round(late[v])} for v in np.flatnonzero(late > 1e-9)]
        if instance.penalty is not None:  # optional tasks: the ones left out, and what that costs
            out["dropped"] = list(result.plan.dropped(instance))
            out["drop_cost_s"] = _round(drop_cost(instance, result.plan))
    if result.objective_spec.kind == "rate_aware":  # extension: λ and the objective's two parts
        out["objective_spec"] = result.objective_spec.to_dict()
        if result.plan is not None:
            parts = result.objective_spec.parts(instance, result.plan)
            out["objective_parts"] = {k: _round(v) for k, v in parts.items()}
    if evaluation is not None:
        out.update(evaluation_to_dict(evaluation))
    out["instance"] = instance_to_dict(instance)
    return out


def solution_to_json(instance: Instance, result: Result, evaluation: Evaluation | None = None) -> str:
    """The solution file's text (indented JSON and a final newline), as :func:`write_solution` writes it."""
    return json.dumps(solution_to_dict(instance, result, evaluation), indent=1) + "\n"


def write_solution(path: str | Path, instance: Instance, result: Result, evaluation: Evaluation | None = None) -> Path:
    """Write the solution file of a result (atomically; the folder is created); returns the path."""
    return atomic_write_text(path, solution_to_json(instance, result, evaluation))


def read_solution(path: str | Path) -> Solution:
    """Read a solution file: its instance, plan and reported numbers.

    Every number must be finite, every node and robot number a JSON integer in range, every
    stated claim a number or ``null`` (see ``docs/formats.md``). The claims are read, not
    judged: :func:`solution_violations` checks them against the plan.

    Raises:
        InstanceError: not a solution file, no embedded instance, malformed routes or claims, an
            unknown scheme, status or objective, or an invalid embedded instance (the field is
            named).
    """
    return solution_from_dict(parse_json(read_text_file(path, "solution file (beamroute solve --json)")))


def solution_from_dict(data: Any) -> Solution:
    """:func:`read_solution` of a parsed document (the same checks)."""
    check_solution_numbers(data)
    if not isinstance(data, dict) or data.get("format") not in SOLUTION_FORMATS:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InstanceError(
            "format",
            f"expected a solution file ({SOLUTION_FORMAT!r}, or a re-planned one "
            f"{SOLUTION_FORMATS[1]!r}), got {short_repr(got)}",
        )
    data = flat_document(data)
    if "instance" not in data:
        raise InstanceError("instance", "a solution file must embed its instance under 'instance'")
    instance = instance_from_dict(data["instance"])
    routes = data.get("routes")
    plan, energy = None, None
    if routes is not None and routes != []:
        plan, energy = _routes_and_energy(routes, instance.n, instance.robots, "routes", instance.chargers)
    scheme = data.get("scheme", "ca")
    if scheme not in ("ca", "cua"):
        raise InstanceError("scheme", f"unknown scheme {short_repr(scheme)}; use 'ca' or 'cua'")
    try:
        status = Status(data.get("status", "feasible"))
    except (TypeError, ValueError):
        raise InstanceError(
            "status",
            f"unknown status {short_repr(data.get('status'))}; use one of {', '.join(s.value for s in Status)}",
        ) from None
    objective = _claim(data, "objective_s")
    runtime = _claim(data, "runtime_s")
    return Solution(
        instance,
        plan,
        scheme,
        str(data.get("solver", "")),
        status,
        objective,
        _claim(data, "bound_s"),
        _claim(data, "gap"),
        0.0 if runtime is None else runtime,
        data,
        objective_spec=_objective_spec(data, objective is not None),
        travel_time=_claim(data, "travel_time_s"),
        makespan=_claim(data, "makespan_s"),
        collision_pairs=_collision_pairs(data.get("collisions"), instance.n),
        rate_mbps=_rate(data.get("rate")),
        energy_wh=energy,
    )


def _rate(value: Any) -> tuple[float, tuple[float, ...]] | None:
    """``(overall_mbps, per_node_mbps)`` of the file's ``rate`` (``None`` when it has none)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise InstanceError("rate", f"expected an object with overall_mbps and per_node_mbps, got {short_repr(value)}")
    if value.get("interference", "all") not in ("all", "paired_only"):
        raise InstanceError(
            "rate.interference", f"unknown {short_repr(value.get('interference'))}; use 'all' or 'paired_only'"
        )
    per = value.get("per_node_mbps")
    if not isinstance(per, list):
        raise InstanceError("rate.per_node_mbps", f"expected a list of rates in Mbps, got {short_repr(per)}")
    overall = value.get("overall_mbps")
    if overall is None:
        raise InstanceError("rate.overall_mbps", "missing; the rate needs its overall_mbps")
    return (
        _finite(overall, "rate.overall_mbps"),  # null: a node the plan does not serve (a re-plan's cancelled)
        tuple(math.nan if r is None else _finite(r, f"rate.per_node_mbps[{k}]") for k, r in enumerate(per)),
    )


def _claim(data: Mapping, key: str) -> float | None:
    """A stated number of the file (``None`` when absent or ``null``); anything else is bad input."""
    value = data.get(key)
    return None if value is None else _finite(value, key)


def _objective_spec(data: Mapping, needed: bool) -> Objective:
    """The file's ``objective_name`` (default ``travel_time``) and, for ``weighted``, its
    ``objective_weights`` (required when there is an objective to check)."""
    name = data.get("objective_name", "travel_time")
    if name not in OBJECTIVES:
        raise InstanceError(
            "objective_name", f"unknown objective {short_repr(name)}; use one of {', '.join(OBJECTIVES)}"
        )
    if name == "rate_aware" or "objective_spec" in data:  # extension: λ and the weights' mode
        if "objective_spec" not in data:
            if needed:
                raise InstanceError(
                    "objective_spec",
                    "missing; a 'rate_aware' objective_s is checked with its rate_weight_s_per_mbit and interference",
                )
            return Objective(name)
        spec = objective_from_dict(data["objective_spec"])
        if spec.kind != name:
            raise InstanceError("objective_spec", f"kind {spec.kind!r} does not match objective_name {name!r}")
        return spec
    weights = data.get("objective_weights")
    if name != "weighted":
        return Objective(name)
    if weights is None:
        if needed:
            raise InstanceError(
                "objective_weights",
                "missing; a 'weighted' objective_s is checked with its weights [a, b] (a·travel_time + b·makespan)",
            )
        return Objective(name, (1.0, 0.0))
    if not isinstance(weights, list) or len(weights) != 2:
        raise InstanceError("objective_weights", f"expected [a, b], got {short_repr(weights)}")
    try:
        return Objective(
            name, (_finite(weights[0], "objective_weights[0]"), _finite(weights[1], "objective_weights[1]"))
        )
    except ObjectiveError as exc:
        raise InstanceError("objective_weights", str(exc)) from None


def _collision_pairs(value: Any, n: int) -> tuple[tuple[int, int], ...] | None:
    """The node pairs of the file's ``collisions`` list (``None`` when the file has none)."""
    if value is None:
        return None
    if not isinstance(value, list):
        raise InstanceError("collisions", f"expected a list of collision objects, got {short_repr(value)}")
    out = []
    for k, c in enumerate(value):
        where = f"collisions[{k}]"
        nodes = c.get("nodes") if isinstance(c, Mapping) else None
        if not isinstance(nodes, list) or len(nodes) != 2:
            raise InstanceError(
                json_path(where, "nodes"),
                f"expected a pair [i, j] of visit nodes, got {short_repr(nodes if isinstance(c, Mapping) else c)}",
            )
        i, j = (_whole(v, f"{where}.nodes[{q}]", 1, n, f"a visit node number (1..{n})") for q, v in enumerate(nodes))
        out.append((min(i, j), max(i, j)))
    return tuple(sorted(out))
