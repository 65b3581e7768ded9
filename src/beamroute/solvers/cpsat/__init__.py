"""The exact CP-SAT engine (``solver="cpsat"``); design and measurements in ``docs/design/cpsat.md``.

``engine`` (the cut loop, ``solve_cpsat``), ``params`` (``CPSATParams``), ``scaling`` (integer
scaling, bounds), ``model`` (the CP-SAT model and its cuts), ``rounds`` (one CP-SAT solve),
``horizon`` (horizon cuts), ``collisions`` (collision cuts, no-goods), ``repair`` (local moves),
``warm`` (heuristic warm start), ``relaxation`` (``lower_bound``). Nothing is imported here, so
that loading ``params`` (the registry does) does not load OR-Tools.
"""
