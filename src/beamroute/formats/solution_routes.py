"""The routes list of a solution file (``docs/formats.md``, "Solution file"): a plan's routes
written — per robot its nodes, service starts and return, its charging stops and, with
batteries, its energies on arrival — and read back, every field checked and named by its path
(``routes[2].nodes[0]``, ``routes[0].charges[1].charger``).

Split from :mod:`.solution_json` (which re-exports the public names): the re-plan history
(:mod:`.history`) and the re-plan file (:mod:`beamroute.operations.document`) read and write
routes lists with the same functions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..battery import Charge, Charger
from ..charging import route_timeline
from ..instance import Instance, InstanceError, short_repr
from ..plan import Plan, PlanError

__all__ = [
    "routes_to_json",
    "plan_from_routes_json",
    "routes_from_json",
    "CHARGE_KEYS",
    "RouteEnergy",
]


#: A route's stated energies: ``energy_wh`` (one per node) and ``return_energy_wh``, each
#: ``None`` when the route does not state it.
RouteEnergy = tuple[tuple[float, ...] | None, float | None]

#: The keys of a charge object of a route's ``charges``.
CHARGE_KEYS = ("charger", "after_position", "start_s", "end_s", "wh")


def routes_to_json(plan: Plan, instance: Instance | None = None) -> list[dict]:
    """The ``routes`` list of the solution file: per robot its nodes, service starts, return.

    A plan with charges gives every route its ``charges`` (the charger by name with
    ``instance``, else by its 0-based index). With an ``instance`` with batteries, every route of
    a robot with a battery also gets ``energy_wh`` (on arrival at each of its nodes,
    :func:`~beamroute.charging.route_timeline`) and ``return_energy_wh``."""
    out = []
    for k, (r, s, ret) in enumerate(zip(plan.routes, plan.start, plan.returns)):
        route: dict[str, Any] = {
            "robot": k + 1,
            "nodes": list(r),
            "arrival_s": [round(t, 9) for t in s],
            "return_s": round(ret, 9),
        }
        if plan.charges:
            route["charges"] = [_charge_to_dict(c, instance) for c in plan.route_charges(k)]
        if instance is not None:
            route.update(_energy(instance, plan, k))
        out.append(route)
    return out


def _charge_to_dict(c: Charge, instance: Instance | None) -> dict[str, Any]:
    """One entry of a route's ``charges``."""
    known = instance is not None and 0 <= c.charger < len(instance.chargers)
    return {
        "charger": instance.chargers[c.charger].name if known and instance is not None else c.charger,
        "after_position": c.after,
        "start_s": round(c.start, 9),
        "end_s": round(c.end, 9),
        "wh": round(c.wh, 9),
    }


def _energy(instance: Instance, plan: Plan, k: int) -> dict[str, Any]:
    """``energy_wh`` and ``return_energy_wh`` of robot ``k``'s route; ``{}`` when the robot has no
    battery or the route cannot be timed (a node or charge that does not fit the instance)."""
    batteries = instance.batteries
    route = plan.routes[k]
    if batteries is None or k >= len(batteries) or batteries[k] is None:
        return {}
    if not all(1 <= v <= instance.n for v in route):
        return {}
    try:
        tl = route_timeline(instance, k, route, plan.start[k], plan.route_charges(k))
    except ValueError:
        return {}
    if not all(math.isfinite(e) for e in (*tl.energy, tl.back_energy)):
        return {}
    return {"energy_wh": [round(e, 9) for e in tl.energy], "return_energy_wh": round(tl.back_energy, 9)}


def plan_from_routes_json(
    routes: Any, n: int | None = None, robots: int | None = None, *, chargers: Sequence[Charger] | None = None
) -> Plan:
    """The plan of a solution file's ``routes`` list.

    Every node number must be a JSON integer (not ``1.9``, ``"6"`` or ``true``), from 1 to ``n``
    when ``n`` is given; every time a finite number; ``arrival_s`` as long as ``nodes``. A route's
    ``robot`` (optional) is an integer from 1 to ``robots``, each robot once; routes are put in
    robot order.

    A route's ``charges`` (optional) become the plan's :attr:`~beamroute.plan.Plan.charges`:
    each names its charger by name or by 0-based index — a name needs the instance's
    ``chargers`` (``None``: not known, indices only) — and a position ``after_position`` from 0
    to the route's length; its ``start_s``, ``end_s`` and ``wh`` are finite numbers. Its
    ``energy_wh`` (one finite number per node) and ``return_energy_wh`` are claims, checked for
    their form only.

    Raises:
        PlanError: the first field that is wrong, by its path (``routes[2].nodes[0]``,
            ``routes[0].charges[1].charger``).
    """
    try:
        return _routes(routes, n, robots, "routes", chargers)[0]
    except _Bad as exc:
        raise PlanError(f"solution field '{exc.field}': {exc.reason}") from None


def routes_from_json(
    routes: Any,
    n: int | None = None,
    robots: int | None = None,
    root: str = "routes",
    *,
    chargers: Sequence[Charger] | None = None,
) -> Plan:
    """:func:`plan_from_routes_json`, raising :class:`InstanceError` naming the field (under
    ``root``, the path of the routes list: ``history[2].routes``)."""
    return _routes_and_energy(routes, n, robots, root, chargers)[0]


def _routes_and_energy(
    routes: Any, n: int | None, robots: int | None, root: str, chargers: Sequence[Charger] | None
) -> tuple[Plan, tuple[RouteEnergy, ...] | None]:
    """The plan of a routes list and its stated energies (:attr:`Solution.energy_wh`), raising
    :class:`InstanceError` naming the field."""
    try:
        return _routes(routes, n, robots, root, chargers)
    except _Bad as exc:
        raise InstanceError(exc.field, exc.reason) from None


class _Bad(ValueError):
    """A wrong field of a routes list or a claim: its path and what is wrong (each reader names it
    in its own error class)."""

    def __init__(self, field_name: str, reason: str) -> None:
        self.field, self.reason = field_name, reason
        super().__init__(f"{field_name}: {reason}")


def _routes(
    routes: Any, n: int | None, robots: int | None, root: str, chargers: Sequence[Charger] | None = None
) -> tuple[Plan, tuple[RouteEnergy, ...] | None]:
    """:func:`_routes_and_energy`, raising :class:`_Bad`."""
    if not isinstance(routes, list):
        raise _Bad(root, f"expected a list of route objects, got {short_repr(routes)}")
    by_robot: dict[int, tuple[tuple[int, ...], tuple[float, ...], float]] = {}
    charges: dict[int, tuple[Charge, ...]] = {}
    energy: dict[int, RouteEnergy] = {}
    for k, r in enumerate(routes):
        where = f"{root}[{k}]"
        if not isinstance(r, Mapping):
            raise _Bad(where, f"expected an object with nodes, arrival_s, return_s; got {short_repr(r)}")
        for key in ("nodes", "arrival_s", "return_s"):
            if key not in r:
                raise _Bad(f"{where}.{key}", "missing; every route needs 'nodes', 'arrival_s' and 'return_s'")
        nodes, times = r["nodes"], r["arrival_s"]
        if not isinstance(nodes, list):
            raise _Bad(f"{where}.nodes", f"expected a list of node numbers, got {short_repr(nodes)}")
        if not isinstance(times, list) or len(times) != len(nodes):
            raise _Bad(
                f"{where}.arrival_s",
                f"expected a list of {len(nodes)} start times (one per node), got {short_repr(times)}",
            )
        hi = f"1..{n}" if n is not None else "1 or more"
        vs = tuple(
            _whole_bad(v, f"{where}.nodes[{i}]", 1, n, f"a visit node number ({hi})") for i, v in enumerate(nodes)
        )
        ts = tuple(_finite_bad(t, f"{where}.arrival_s[{i}]") for i, t in enumerate(times))
        robot = _whole_bad(
            r.get("robot", k + 1),
            f"{where}.robot",
            1,
            robots,
            "a robot number" + (f" (1..{robots})" if robots is not None else ""),
        )
        if robot in by_robot:
            raise _Bad(f"{where}.robot", f"robot {robot} has two routes; give each robot one")
        by_robot[robot] = (vs, ts, _finite_bad(r["return_s"], f"{where}.return_s"))
        if r.get("charges") is not None:
            charges[robot] = _charges(r["charges"], f"{where}.charges", len(vs), chargers)
        stated = _stated_energy(r, where, len(vs))
        if stated != (None, None):
            energy[robot] = stated
    order = sorted(by_robot)
    plan = Plan(
        tuple(by_robot[k][0] for k in order),
        tuple(by_robot[k][1] for k in order),
        tuple(by_robot[k][2] for k in order),
        tuple(charges.get(k, ()) for k in order) if charges else (),
    )
    return plan, (tuple(energy.get(k, (None, None)) for k in order) if energy else None)


def _charges(value: Any, where: str, length: int, chargers: Sequence[Charger] | None) -> tuple[Charge, ...]:
    """A route's ``charges`` list (``where`` its path; ``length`` the route's nodes)."""
    if not isinstance(value, list):
        raise _Bad(where, f"expected a list of charge objects ({', '.join(CHARGE_KEYS)}), got {short_repr(value)}")
    out = []
    for j, c in enumerate(value):
        at = f"{where}[{j}]"
        if not isinstance(c, Mapping):
            raise _Bad(at, f"expected a charge object ({', '.join(CHARGE_KEYS)}), got {short_repr(c)}")
        for key in CHARGE_KEYS:
            if key not in c:
                raise _Bad(f"{at}.{key}", f"missing; every charge needs {', '.join(map(repr, CHARGE_KEYS))}")
        out.append(
            Charge(
                _charger(c["charger"], f"{at}.charger", chargers),
                _whole_bad(
                    c["after_position"], f"{at}.after_position", 0, length, f"a position on the route (0..{length})"
                ),
                _finite_bad(c["start_s"], f"{at}.start_s"),
                _finite_bad(c["end_s"], f"{at}.end_s"),
                _finite_bad(c["wh"], f"{at}.wh", "watt-hours"),
            )
        )
    return tuple(out)


def _charger(value: Any, where: str, chargers: Sequence[Charger] | None) -> int:
    """The 0-based index of a charge's ``charger``: a charger's name, or its index."""
    if isinstance(value, str):
        if chargers is None:
            raise _Bad(
                where, f"the charger {short_repr(value)} is named, but the routes are read without their instance"
            )
        names = [ch.name for ch in chargers]
        if value not in names:
            known = (
                f"the instance's chargers are {', '.join(map(repr, names[:10]))}"
                if names
                else "the instance has no chargers"
            )
            raise _Bad(where, f"unknown charger {short_repr(value)}; {known}")
        return names.index(value)
    hi = None if chargers is None else len(chargers) - 1
    if chargers is not None and not chargers:
        raise _Bad(where, f"the instance has no chargers, got {short_repr(value)}")
    return _whole_bad(
        value, where, 0, hi, "a charger's name or its 0-based index" + (f" (0..{hi})" if hi is not None else "")
    )


def _stated_energy(r: Mapping, where: str, length: int) -> RouteEnergy:
    """A route's stated ``energy_wh`` and ``return_energy_wh`` (``None``: not stated)."""
    stated, back = r.get("energy_wh"), r.get("return_energy_wh")
    if stated is not None:
        if not isinstance(stated, list) or len(stated) != length:
            raise _Bad(
                f"{where}.energy_wh",
                f"expected a list of {length} energies in Wh (one per node), got {short_repr(stated)}",
            )
        stated = tuple(_finite_bad(e, f"{where}.energy_wh[{i}]", "watt-hours") for i, e in enumerate(stated))
    if back is not None:
        back = _finite_bad(back, f"{where}.return_energy_wh", "watt-hours")
    return stated, back


def _whole(value: Any, where: str, lo: int, hi: int | None, what: str) -> int:
    """A JSON integer from ``lo`` to ``hi`` (``None``: no upper limit), or an error naming ``where``."""
    try:
        return _whole_bad(value, where, lo, hi, what)
    except _Bad as exc:
        raise InstanceError(exc.field, exc.reason) from None


def _whole_bad(value: Any, where: str, lo: int, hi: int | None, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _Bad(where, f"expected {what} as a JSON integer, got {short_repr(value)}")
    if value < lo or (hi is not None and value > hi):
        raise _Bad(where, f"expected {what}, got {value}")
    return value


def _finite(value: Any, where: str) -> float:
    """A finite JSON number, or an error naming ``where``."""
    try:
        return _finite_bad(value, where)
    except _Bad as exc:
        raise InstanceError(exc.field, exc.reason) from None


def _finite_bad(value: Any, where: str, unit: str = "seconds") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _Bad(where, f"expected a number of {unit}, got {short_repr(value)}")
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not math.isfinite(out):
        raise _Bad(where, f"must be a finite number of {unit}, got {short_repr(value)}")
    return out
