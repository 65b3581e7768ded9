"""Batteries and chargers of a re-plan's residual problem (``docs/operations.md``, "Batteries
in a re-plan").

Each live robot starts the residual problem with the energy it has when it is ready
(:attr:`~.residual.Resume.energy_wh`). Its anchor is a service from the residual opening
``e0`` to that ready time, which the residual battery charges at ``wh_per_service_s`` although
the robot spends nothing there that the energy at its ready time does not already count: the
residual battery starts that much higher (``initial_wh`` may then exceed ``capacity_wh`` by
it; on reaching its first stop the robot has exactly its real energy, never more than the
capacity). A charge running at t is carried on the anchor: its charger takes no other robot
until the anchor's service ends (exact for capacity 1, cautious above), and the charge keeps its
conflicts with the services of the nodes and the charges at the chargers it interferes with.
Chargers keep their order (a charge's ``charger`` index is the same in both numberings); a
charger standing at a node that is no longer in the residual problem stands at its place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..battery import Battery, Charger
from ..charging import ENERGY_TOL, charger_conflicts
from ..instance import Instance
from ..travel import GraphTravel
from .replan_error import EmptyBatteryError, ReplanError
from .state import Stop, robot_speed

__all__ = ["residual_batteries", "residual_chargers", "held_charge_pairs"]


def residual_batteries(
    full: Instance, live: Sequence[int], anchors: Sequence[Stop], energy: Sequence[float], e0: float
) -> tuple[Battery | None, ...] | None:
    """One battery per live robot (``live[r]`` the full robot of residual robot r, ``anchors[r]``
    its resume stop, ``energy[r]`` its energy when ready, Wh), ``None`` without batteries.

    Raises:
        ReplanError: a travel matrix with robots of their own speed (the residual robots take the
            instance's, and the energy per second driven would change), or a robot whose battery
            is empty when ready. A robot below its reserve (only realised driving in the shift
            simulator puts it there: a plan keeps every robot above) may use its reserve in the
            residual problem (its reserve is 0 there) to reach a charger.
    """
    if full.batteries is None:
        return None
    if full.travel_kind == "matrix" and any(robot_speed(full, k) != full.speed for k in live):
        raise ReplanError(
            "a travel-matrix instance with batteries and robots of their own speed cannot be re-planned: "
            "the residual robots drive at the instance's speed; give every robot the instance's speed",
            bad_input=True,
            field="fleet[].speed_mps",
        )
    out: list[Battery | None] = []
    for r, k in enumerate(live):
        b = full.batteries[k]
        if b is None:
            out.append(None)
            continue
        E, reserve = float(energy[r]), b.reserve_wh
        if E < -ENERGY_TOL:
            raise EmptyBatteryError(
                f"robot {k + 1}'s battery is empty ({E:.6g} Wh) when it is ready at {anchors[r].leave:g} s: "
                "no plan can go on from there",
                k,
                E,
            )
        if E < reserve - ENERGY_TOL:  # only realised driving puts it there (the simulator): it may use its reserve
            reserve = 0.0
        E = max(E, reserve)
        anchor_wh = b.wh_per_service_s * (anchors[r].leave - e0)  # the anchor's service, spent in the residual
        out.append(Battery(b.capacity_wh, E + anchor_wh, reserve, b.wh_per_m, b.wh_per_service_s))
    return tuple(out)


def held_charge_pairs(
    full: Instance, held: Mapping[int, int], index: Mapping[int, int], carried: Mapping[int, int]
) -> list[tuple[int, int]]:
    """Conflict pairs (residual nodes) of the anchors that carry a running charge (``held``:
    anchor → charger) with the remaining nodes (``index``: full → residual) and the anchors of
    running services (``carried``: full node → anchor) whose services the charge interferes with."""
    if not held:
        return []
    node_c, _ = charger_conflicts(full)
    pairs = []
    for a, c in held.items():
        for v in node_c[c]:
            b = index.get(v, carried.get(v))
            if b is not None:
                pairs.append((min(a, b), max(a, b)))
    return pairs


def residual_chargers(
    full: Instance, held: Mapping[int, int], index: Mapping[int, int], carried: Mapping[int, int]
) -> tuple[Charger, ...]:
    """The residual chargers: the instance's, in order, with their conflicts in residual numbers
    (those derived from the conflict model included: the residual problem has no model), the
    anchors of running services and charges among them; a charger at a node the residual
    problem no longer has stands at that node's place.

    Raises:
        ReplanError: on a travel matrix, a charger at such a node (a matrix has no other place).
    """
    if not full.chargers:
        return ()
    node_c, char_c = charger_conflicts(full)
    model = full.travel_model
    out = []
    for c, ch in enumerate(full.chargers):
        conf = {index[v] for v in node_c[c] if v in index} | {carried[v] for v in node_c[c] if v in carried}
        conf |= {a for a, h in held.items() if h == c or h in char_c[c]}  # a running charge here or nearby
        node, vertex = None, ch.vertex
        if ch.node is not None and ch.node in index:
            node = index[ch.node]
        elif ch.node is not None:
            if full.travel_kind == "matrix":
                raise ReplanError(
                    f"charger {ch.name!r} stands at node {ch.node}, which is served or cancelled: on a "
                    "travel matrix the residual problem has no place for it; re-plan before that node "
                    "is served or solve the shift again",
                    bad_input=True,
                    field=f"chargers[{c}].at_node",
                )
            if isinstance(model, GraphTravel):
                vertex = int(model.node_vertex[ch.node - 1])
        out.append(
            Charger(
                ch.name,
                ch.xy,
                ch.rate_w,
                ch.capacity,
                node,
                vertex if node is None else None,
                tuple(sorted(conf)),
                tuple(char_c[c]),
                ch.queue,
            )
        )
    return tuple(out)
