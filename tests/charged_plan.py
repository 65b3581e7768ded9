"""A small instance with batteries and two chargers, and a valid plan that charges on both
routes (built by hand with :func:`beamroute.charging.route_timeline`, not by a solver or the
instance file): shared by the solution-file, order and page tests of charging stops.

Scenario A, 6 nodes, 2 robots, seed 0; every robot a 100 Wh battery (reserve 10 Wh, 0.8 Wh per
metre, 0.1 Wh per second of service): without charging robot 1 returns with 3.2 Wh, robot 2
with −9.9 Wh. Chargers ``c1`` at (10, −30) and ``c2`` at (−42, 0), 3600 W each. The plan:
robot 1 serves 1, 2, 3 and charges 40 s at ``c1`` after node 1; robot 2 serves 4, 5, 6 and
charges 40 s at ``c2`` after node 4.
"""

from __future__ import annotations

from beamroute.battery import Battery, Charge, Charger
from beamroute.charging import route_timeline
from beamroute.instance import Instance, generate
from beamroute.plan import Plan

ROUTES = ((1, 2, 3), (4, 5, 6))
#: per robot: (charger, after position, duration s)
STOPS = ((0, 1, 40.0), (1, 1, 40.0))


def charged_instance() -> Instance:
    inst = generate("A", nodes=6, robots=2, seed=0)
    return inst.replace(
        batteries=(Battery(100.0, 100.0, 10.0, 0.8, 0.1),) * 2,
        chargers=(Charger("c1", (10.0, -30.0), rate_w=3600.0), Charger("c2", (-42.0, 0.0), rate_w=3600.0)),
    )


def charged_plan(inst: Instance) -> Plan:
    """The plan of the module docstring with its recomputed times and energies."""
    base = Plan.from_routes(inst, ROUTES)
    starts, backs, charges = [], [], []
    for k, (c, after, dur) in enumerate(STOPS):
        tl = route_timeline(inst, k, ROUTES[k], base.start[k], [Charge(c, after, 0.0, dur, 0.0)])
        starts.append(tl.starts)
        backs.append(tl.back)
        charges.append(tl.charges)
    return Plan(ROUTES, tuple(starts), tuple(backs), tuple(charges))
