"""Random valid problems, every engine on them, and field-by-field corruptions of their
solution files: what ``tests/test_fuzz.py`` (hypothesis) and ``benchmarks/fuzz_long.py`` (a
long seeded run) share.

A :class:`Case` is a valid instance (layout ``three_cell``, ``hex_grid`` or ``none``; a conflict
model or random pairs; waiting on or off; random windows or not), a scheme, an objective and a
route cap. :func:`run_engine` solves it and :func:`plan_problems` checks what comes back with
the validator, the solution file's claims included. :func:`corruptions` edits a valid solution
document one field at a time, each edit labelled with what it must give:

* ``"input"`` — bad input: reading refuses it (``InstanceError``, exit 2 on the CLI);
* ``"violation"`` — a forged plan or claim: :func:`solution_violations` lists it (exit 1);
* ``"ok"`` — semantically harmless (a time moved by less than the tolerance, a claim dropped,
  routes listed in another order): accepted.
"""

from __future__ import annotations

import copy
import json
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamroute import Instance, InstanceError, InstanceWarning, generate, hex_grid, three_cell
from beamroute.evaluate import evaluate
from beamroute.formats.instance_json import parse_json
from beamroute.formats.solution_json import ROUNDING_S, solution_from_dict, solution_to_dict
from beamroute.plan import TIME_TOL
from beamroute.solvers import Result, SolveError, Status, solve, with_max_route_duration
from beamroute.solvers.result import OPTIMAL_GAP, relative_gap
from beamroute.timing import next_start
from beamroute.verify.claims import GAP_TOL, claim_tol, solution_violations
from beamroute.verify.plan_checks import validate

LAYOUTS = ("three_cell", "hex_grid", "none")
MODELS = ("beam_pairs", "main_lobe", "sinr", "none")
OBJECTIVE_KINDS = ("travel_time", "makespan", "weighted")
CAPS = (None, 80.0, 150.0)
#: Knobs that keep each engine quick on a handful of nodes.
ENGINE_PARAMS: dict[str, dict[str, Any]] = {"heuristic": {"iterations": 60}}
KINDS = ("input", "violation", "ok")


@dataclass(frozen=True)
class Case:
    """One random problem: solve ``instance`` as ``scheme`` for ``objective`` (``weights``
    for ``weighted``) with ``max_route_duration`` ``cap`` (seconds or ``None``)."""

    instance: Instance
    scheme: str
    objective: str
    weights: tuple[float, float]
    cap: float | None

    @property
    def problem(self) -> Instance:
        """The instance the plans must be valid for (the cap applied)."""
        return self.instance if self.cap is None else with_max_route_duration(self.instance, self.cap)

    def label(self) -> str:
        net = "none" if self.instance.network is None else self.instance.network.layout
        model = self.instance.conflict_spec.get("model", "pairs")
        return (
            f"{self.instance.name} {net}/{model} wait={self.instance.allow_wait} {self.scheme} "
            f"{self.objective} cap={self.cap}"
        )


def build_case(
    layout: str,
    n: int,
    k: int,
    model: str,
    wait: bool,
    windows: bool,
    scheme: str,
    objective: str,
    cap: float | None,
    seed: int,
) -> Case:
    """The :class:`Case` of these choices; ``seed`` fixes the positions, windows and pairs."""
    rng = np.random.default_rng(seed)
    if layout == "none":
        xy = rng.uniform(-40.0, 40.0, (n, 2))
        cand = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
        pairs = [cand[q] for q in np.flatnonzero(rng.random(len(cand)) < 0.3)]
        inst = Instance(
            xy=xy,
            service=np.full(n, 5.0),
            windows=np.tile([0.0, 300.0], (n, 1)),
            depot_xy=np.zeros(2),
            depot_window=np.array([0.0, 300.0]),
            robots=k,
            speed=5.0,
            network=None,
            conflict_spec={},
            conflicts=np.asarray(pairs, dtype=int).reshape(-1, 2),
            allow_wait=wait,
            name=f"none-n{n}-k{k}-s{seed}",
        )
    else:
        net = three_cell() if layout == "three_cell" else hex_grid(1)
        inst = generate(str(rng.choice(["A", "B"])), n, k, seed=seed, network=net, conflicts=model, allow_wait=wait)
    if windows:
        lo = rng.uniform(0.0, 15.0, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(15.0, 80.0, n)], 1))
    weights = (1.0, float(np.round(rng.uniform(0.1, 2.0), 3))) if objective == "weighted" else (1.0, 0.0)
    return Case(inst, scheme, objective, weights, cap)


def draw_case(rng: np.random.Generator, n_max: int = 6) -> Case:
    """A random :class:`Case` (the long run's drawer; the hypothesis strategy draws the same choices)."""
    n = int(rng.integers(3, n_max + 1))
    layout = str(rng.choice(LAYOUTS))
    return build_case(
        layout,
        n,
        int(rng.integers(1, min(3, n) + 1)),
        "none" if layout == "none" else str(rng.choice(MODELS)),
        bool(rng.integers(2)),
        bool(rng.integers(2)),
        str(rng.choice(["ca", "cua"])),
        str(rng.choice(OBJECTIVE_KINDS)),
        CAPS[int(rng.integers(len(CAPS)))],
        int(rng.integers(0, 2**31)),
    )


def run_engine(case: Case, engine: str, time_limit: float = 20.0) -> Result | None:
    """``engine``'s result on ``case`` (seed 0), or ``None`` when the engine does not take this
    request (a :class:`SolveError`: e.g. ``brute`` with waiting under MP-CA)."""
    fields: dict[str, Any] = {"objective": case.objective, "time_limit": time_limit, "seed": 0}
    if case.objective == "weighted":
        fields["weights"] = case.weights
    if case.cap is not None:
        fields["max_route_duration"] = case.cap
    try:
        return solve(case.instance, case.scheme, engine, params=ENGINE_PARAMS.get(engine), **fields)
    except SolveError:
        return None


def solution_doc(case: Case, result: Result) -> dict:
    """The solution document ``beamroute solve --json`` writes for ``result``, as read back."""
    inst = case.problem
    ev = evaluate(inst, result.plan, seed=0) if result.plan is not None else None
    return json.loads(json.dumps(solution_to_dict(inst, result, ev)))


def judge(doc: Any) -> tuple[str, str]:
    """What reading and validating the document ``doc`` gives: ``(kind, first words)``."""
    try:
        with warnings.catch_warnings():  # unknown fields are accepted with a warning: that is "ok" here
            warnings.simplefilter("ignore", InstanceWarning)
            sol = solution_from_dict(parse_json(json.dumps(doc)))
    except InstanceError as exc:
        return "input", str(exc)
    problems = solution_violations(sol)
    return ("violation", str(problems[0])) if problems else ("ok", "")


def plan_problems(case: Case, result: Result) -> list[str]:
    """What is wrong with an engine's result: an unknown status, an optimal claim with a gap, a
    plan the validator rejects, or a solution file of it that does not validate."""
    out = []
    if result.status not in set(Status):
        out.append(f"unknown status {result.status!r}")
    if result.status is Status.OPTIMAL and (result.gap is None or result.gap > OPTIMAL_GAP):
        out.append(f"optimal with gap {result.gap}")
    if result.plan is None:
        return out
    out += [str(v) for v in validate(case.problem, result.plan, case.scheme)]
    kind, words = judge(solution_doc(case, result))
    if kind != "ok":
        out.append(f"its solution file: {kind}: {words}")
    return out


# ------------------------------------------------------------------ corruptions
def _edit(doc: dict, fn) -> dict:
    out = copy.deepcopy(doc)
    fn(out)
    return out


def _set(path: tuple, value: Any):
    def fn(d):
        for key in path[:-1]:
            d = d[key]
        d[path[-1]] = value

    return fn


def _drop(k: int, i: int):
    def fn(d):
        d["routes"][k]["nodes"].pop(i)
        d["routes"][k]["arrival_s"].pop(i)

    return fn


def _pop(key: str):
    return lambda d: d.pop(key, None)


def _arrivals(inst: Instance, route: dict) -> list[float]:
    """The earliest start at each node of a route given the stated starts before it (no wait):
    below it, a start is too early under either rule."""
    T, w = inst.travel, inst.all_service
    prev, ready, out = 0, float(inst.depot_window[0]), []
    for v, tv in zip(route["nodes"], route["arrival_s"]):
        a = next_start(ready, w[prev], T[prev, v], 0.0, False)
        out.append(a)
        prev, ready = v, max(tv, a)
    return out


BAD_NUMBERS = (math.nan, math.inf, -math.inf, "12.5", True, None, 10**400)
BAD_NODES = (1.5, "1", True, None, 0, -1, 10**400)


def route_corruptions(doc: dict, inst: Instance) -> Iterator[tuple[str, dict, str]]:
    """Each field of each route of a valid document, corrupted (see the module docstring)."""
    n, wait, routes = inst.n, inst.allow_wait, doc["routes"]
    for k, r in enumerate(routes):
        at = f"routes[{k}]"
        arrive = _arrivals(inst, r)
        last = len(r["nodes"]) - 1
        for i, (v, tv) in enumerate(zip(r["nodes"], r["arrival_s"])):
            for bad in BAD_NUMBERS:
                yield f"{at}.arrival_s[{i}]={bad!r:.12}", _edit(doc, _set(("routes", k, "arrival_s", i), bad)), "input"
            for bad in (*BAD_NODES, float(v), n + 1):
                yield f"{at}.nodes[{i}]={bad!r:.12}", _edit(doc, _set(("routes", k, "nodes", i), bad)), "input"
            other = v % n + 1  # another visit node: it is then served twice and v never
            yield f"{at}.nodes[{i}]={other}", _edit(doc, _set(("routes", k, "nodes", i), other)), "violation"
            yield f"{at} drops node {v}", _edit(doc, _drop(k, i)), "violation"
            early = arrive[i] - 100 * TIME_TOL
            yield (
                f"{at}.arrival_s[{i}] before arrival",
                _edit(doc, _set(("routes", k, "arrival_s", i), early)),
                "violation",
            )
            if not wait or i == last:  # a later start: no-wait forbids it; at the last node the return moves
                late = tv + 100 * TIME_TOL
                yield f"{at}.arrival_s[{i}] late", _edit(doc, _set(("routes", k, "arrival_s", i), late)), "violation"
            if not wait:
                for d in (0.4, -0.4):
                    yield (
                        f"{at}.arrival_s[{i}]{d:+}tol",
                        _edit(doc, _set(("routes", k, "arrival_s", i), tv + d * TIME_TOL)),
                        "ok",
                    )
            elif tv - arrive[i] <= ROUNDING_S:  # no wait here: a little earlier is still "on arrival"
                yield (
                    f"{at}.arrival_s[{i}]-0.4tol",
                    _edit(doc, _set(("routes", k, "arrival_s", i), tv - 0.4 * TIME_TOL)),
                    "ok",
                )
            if not wait and i < last:
                u = r["nodes"][i + 1]
                yield (
                    f"{at} swaps nodes {v},{u}",
                    _edit(doc, _set(("routes", k, "nodes", slice(i, i + 2)), [u, v])),
                    "violation",
                )
        ret = r["return_s"]
        for bad in BAD_NUMBERS:
            yield f"{at}.return_s={bad!r:.12}", _edit(doc, _set(("routes", k, "return_s"), bad)), "input"
        for d, kind in ((100, "violation"), (-100, "violation"), (0.4, "ok"), (-0.4, "ok")):
            yield f"{at}.return_s{d:+}tol", _edit(doc, _set(("routes", k, "return_s"), ret + d * TIME_TOL)), kind
        yield (
            f"{at}.arrival_s one too many",
            _edit(doc, lambda d, k=k: d["routes"][k]["arrival_s"].append(1.0)),
            "input",
        )
        yield f"{at}.nodes not a list", _edit(doc, _set(("routes", k, "nodes"), 3)), "input"
        yield f"{at} not an object", _edit(doc, _set(("routes", k), [1, 2])), "input"
        for bad in (0, inst.robots + 1, "1", 1.0, True):
            yield f"{at}.robot={bad!r}", _edit(doc, _set(("routes", k, "robot"), bad)), "input"
        if k > 0:
            yield f"{at}.robot duplicates", _edit(doc, _set(("routes", k, "robot"), routes[0]["robot"])), "input"
            yield f"{at} listed first", _edit(doc, lambda d, k=k: d["routes"].insert(0, d["routes"].pop(k))), "ok"


def claim_corruptions(doc: dict, inst: Instance) -> Iterator[tuple[str, dict, str]]:
    """Each stated claim of a valid document, corrupted (see the module docstring)."""
    obj, bound, status = doc["objective_s"], doc["bound_s"], doc["status"]
    big = lambda x: 10 * claim_tol(x) + 1e-3  # noqa: E731  (well beyond the tolerance)
    for key in ("objective_s", "travel_time_s", "makespan_s"):
        x = doc[key]
        for d, kind in (
            (big(x), "violation"),
            (-big(x), "violation"),
            (0.4 * claim_tol(x), "ok"),
            (-0.4 * claim_tol(x), "ok"),
        ):
            yield f"{key}{d:+.3g}", _edit(doc, _set((key,), x + d)), kind
        for bad in BAD_NUMBERS[:5]:
            yield f"{key}={bad!r}", _edit(doc, _set((key,), bad)), "input"
        yield f"{key} dropped", _edit(doc, _pop(key)), "ok"
    if abs(obj - 1.0) > claim_tol(1.0):
        yield "objective_s=1.0", _edit(doc, _set(("objective_s",), 1.0)), "violation"
    over = obj + big(obj)
    yield "bound_s above objective", _edit(doc, lambda d: d.update(bound_s=over, gap=None)), "violation"
    yield (
        "bound_s and gap dropped",
        _edit(doc, lambda d: d.update(bound_s=None, gap=None)),
        "violation" if status == "optimal" else "ok",
    )
    yield "gap without bound", _edit(doc, lambda d: d.update(bound_s=None, gap=0.0)), "violation"
    if bound is not None:
        gap = doc["gap"]
        yield "gap +0.01", _edit(doc, _set(("gap",), gap + 0.01)), "violation"
        yield "gap -0.5", _edit(doc, _set(("gap",), -0.5)), "violation"
        for d in (0.4, -0.4):
            yield f"gap{d:+}GAP_TOL", _edit(doc, _set(("gap",), gap + d * GAP_TOL)), "ok"
        lower = bound - 0.1 * abs(obj) - 1.0
        yield (
            "optimal with a gap",
            _edit(doc, lambda d: d.update(status="optimal", bound_s=lower, gap=relative_gap(obj, lower))),
            "violation",
        )
    real_gap = None if bound is None else relative_gap(obj, min(obj, bound + ROUNDING_S))
    yield (
        "status optimal",
        _edit(doc, _set(("status",), "optimal")),
        "ok" if real_gap is not None and real_gap <= OPTIMAL_GAP else "violation",
    )
    yield "status feasible", _edit(doc, _set(("status",), "feasible")), "ok"
    for s in ("infeasible", "time_limit_no_solution", "error"):
        yield f"status {s}", _edit(doc, _set(("status",), s)), "violation"
    for bad in ("great", 3, None, ["optimal"]):
        yield f"status={bad!r}", _edit(doc, _set(("status",), bad)), "input"
    yield "routes dropped", _edit(doc, _set(("routes",), [])), "violation"
    yield "routes not a list", _edit(doc, _set(("routes",), {"nodes": [1]})), "input"
    yield "objective_name unknown", _edit(doc, _set(("objective_name",), "profit")), "input"
    if doc["objective_name"] == "weighted":
        yield "objective_weights dropped", _edit(doc, _pop("objective_weights")), "input"
        yield "objective_weights=[1]", _edit(doc, _set(("objective_weights",), [1])), "input"
    else:
        other = "makespan" if doc["objective_name"] == "travel_time" else "travel_time"
        x = doc["makespan_s" if other == "makespan" else "travel_time_s"]
        yield (
            f"objective_name {other}",
            _edit(doc, _set(("objective_name",), other)),
            "ok" if abs(x - obj) <= claim_tol(x) else "violation",
        )
    yield from _collision_corruptions(doc, inst)
    yield "unknown field", _edit(doc, _set(("note",), "hand-edited")), "ok"
    yield "deep nesting", _edit(doc, _set(("note",), json.loads("[" * 80 + "]" * 80))), "input"
    yield "runtime_s NaN", _edit(doc, _set(("runtime_s",), math.nan)), "input"
    yield "rate NaN", _edit(doc, _set(("rate",), {"overall_mbps": math.nan})), "input"
    if "rate" in doc:
        rate = doc["rate"]
        yield "rate overall +1", _edit(doc, _set(("rate", "overall_mbps"), rate["overall_mbps"] + 1.0)), "violation"
        yield "rate one node short", _edit(doc, _set(("rate", "per_node_mbps"), rate["per_node_mbps"][1:])), "violation"
        negative = {**rate, "per_node_mbps": [-r for r in rate["per_node_mbps"]], "overall_mbps": -rate["overall_mbps"]}
        yield "rate negative", _edit(doc, _set(("rate",), negative)), "violation"
        yield "rate overall +1e-7", _edit(doc, _set(("rate", "overall_mbps"), rate["overall_mbps"] + 1e-7)), "ok"
        yield "rate interference unknown", _edit(doc, _set(("rate", "interference"), "some")), "input"
        yield "rate dropped", _edit(doc, _pop("rate")), "ok"
    speed = 2 * doc["instance"]["speed_mps"]
    yield "instance speed doubled", _edit(doc, _set(("instance", "speed_mps"), speed)), "violation"
    yield "instance service NaN", _edit(doc, lambda d: d["instance"]["nodes"][0].update(service_s=math.nan)), "input"
    yield "instance robots huge", _edit(doc, lambda d: d["instance"].update(robots=10**400)), "input"


def _collision_corruptions(doc: dict, inst: Instance) -> Iterator[tuple[str, dict, str]]:
    listed = doc.get("collisions", [])
    have = {tuple(c["nodes"]) for c in listed}
    spare = [(int(i), int(j)) for i, j in inst.conflicts if (int(i), int(j)) not in have]
    if spare:
        fake = {"nodes": list(spare[0]), "robots": [1, 1], "overlap_s": 1.0}
        yield "collisions invented", _edit(doc, lambda d: d.update(collisions=[*listed, fake])), "violation"
    if listed:
        yield "collisions hidden", _edit(doc, _set(("collisions",), listed[1:])), "violation"
    yield "collisions dropped", _edit(doc, _pop("collisions")), "ok"
    yield "collisions not a list", _edit(doc, _set(("collisions",), "none")), "input"
    yield "collisions bad pair", _edit(doc, _set(("collisions",), [{"nodes": [1]}])), "input"


def corruptions(doc: dict, inst: Instance) -> Iterator[tuple[str, dict, str]]:
    """Every corruption of a valid solution document ``doc`` of instance ``inst`` (the problem
    solved, cap applied), as ``(name, corrupted document, expected kind)``."""
    yield from route_corruptions(doc, inst)
    yield from claim_corruptions(doc, inst)


def corruption_mismatches(doc: dict, inst: Instance) -> tuple[int, int, list[str]]:
    """Judge every corruption: ``(checked, rejected, mismatches)`` — each mismatch names the
    corruption, what it should give and what it gave."""
    checked = rejected = 0
    bad = []
    for name, edited, want in corruptions(doc, inst):
        got, words = judge(edited)
        checked += 1
        rejected += got != "ok"
        if got != want:
            bad.append(f"{name}: expected {want}, got {got} {words[:160]}")
    return checked, rejected, bad


# ------------------------------------------------------------------ hostile input files (the "trust" audit)
def _laughs(levels: int = 9, width: int = 9) -> str:
    """A "billion laughs" YAML: ``levels`` levels of ``width`` aliases each (9 × 9: 491 bytes that
    expand to 10⁹ strings)."""
    lines = ["a: &a [" + ",".join(['"lol"'] * width) + "]"]
    for i in range(1, levels):
        prev, cur = chr(96 + i), chr(97 + i)
        lines.append(f"{cur}: &{cur} [{','.join(['*' + prev] * width)}]")
    return "\n".join(lines) + f"\nlevels: {{L1: {{vertices: *{chr(96 + levels)}, lanes: []}}}}\n"


def _npy_header(shape: tuple[int, ...], descr: str = "<f8") -> bytes:
    import io as _io

    buf = _io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _zip(members: dict[str, bytes]) -> bytes:
    import io as _io
    import zipfile

    buf = _io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def hostile_files(seed: int) -> list[tuple[str, bytes]]:
    """One file of each class of hostile input the "trust" audit found, drawn with ``seed``
    (sizes, depths, positions vary), as ``(class, bytes)``: bombs (nested aliases, npz headers
    declaring GiB), nesting, duplicate keys, encodings (BOM, invalid UTF-8, NUL), numbers at
    the edge, tags, recursive aliases, over-long cells, non-ASCII digits. Every reader must
    refuse each with a ``ValueError`` (exit 2) or read it, in bounded time and memory."""
    rng = np.random.default_rng(seed)
    deep = int(rng.integers(100, 60_000))
    big = 10 ** int(rng.integers(300, 400))
    cell = int(rng.integers(131_073, 300_000))
    sol = '{"format": "beamroute.solution/1", "routes": [], "routes": [{"robot": 1, "nodes": [1]}]}'
    inst = '{"format": "beamroute.instance/1", "nodes": [{"xy_m": [1, 2], "xy_m": [3, 4]}]}'
    bad_utf8 = bytearray(b'{"format": "beamroute.events/1", "events": []}')
    bad_utf8.insert(int(rng.integers(0, len(bad_utf8))), int(rng.integers(0x80, 0x100)))
    ny, nx = (int(v) for v in rng.integers(2, 60_000, size=2))
    cc = np.zeros((3, 3, 2)).tobytes()
    return [
        ("billion laughs", _laughs(int(rng.integers(7, 11)), int(rng.integers(8, 12))).encode()),
        ("recursive alias", b"levels: &a {L1: *a}\n"),
        ("yaml tag", b"levels: !!python/object/apply:os.system [echo hi]\n"),
        (
            "yaml duplicate level",
            b"levels:\n  L1: {vertices: [[0, 0]], lanes: []}\n  L1: {vertices: [[1, 1]], lanes: []}\n",
        ),
        ("json duplicate key", (sol if rng.integers(0, 2) else inst).encode()),
        ("deep json", ("[" * deep + "]" * deep).encode()),
        ("deep geojson", ('{"type": "FeatureCollection", "features": ' + "[" * deep + "]" * deep + "}").encode()),
        ("deep yaml", ("levels: " + "[" * deep + "]" * deep).encode()),
        ("bom", b"\xef\xbb\xbf" + rng.choice([b'{"format": "beamroute.instance/1"}', b"0,5\n5,0\n"]).item()),
        ("invalid utf-8", bytes(bad_utf8)),
        ("nul bytes", b"0,5\x00\n5,0\n"),
        ("long csv cell", ("0,5\n5," + "9" * cell + "\n").encode()),
        ("unicode digits", "0,\u00b2\n\u0665,0\n".encode()),
        ("huge numbers", ('{"nodes": [{"xy_m": [1e308, -1e308]}], "x": 1e400, "y": ' + str(big) + "}").encode()),
        ("far floor", f"levels: {{L1: {{vertices: [[{big}, 0], [-1e308, 0]], lanes: [[0, 1], [1, 0]]}}}}\n".encode()),
        ("yaml 1.2 floats", b"levels: {L1: {vertices: [[1e3, 2E-1, {name: a}]], lanes: []}}\n"),
        (
            "npz declaring GiB",
            _zip(
                {
                    "cell_centers.npy": _npy_header((ny, nx, 2)) + cc,
                    "path_gain.npy": _npy_header((int(rng.integers(1, 9)), ny, nx)) + b"\0" * 64,
                }
            ),
        ),
        (
            "npz gain above 1",
            _zip(
                {
                    "cell_centers.npy": _npy_header((3, 3, 2)) + cc,
                    "path_gain.npy": _npy_header((1, 3, 3)) + np.full(9, 10.0).tobytes(),
                }
            ),
        ),
        (
            "npz objects",
            _zip({"cell_centers.npy": _npy_header((3, 3, 2), "|O"), "path_gain.npy": _npy_header((1, 3, 3))}),
        ),
        ("empty", b""),
        ("random bytes", rng.bytes(int(rng.integers(1, 2000)))),
    ]


#: :func:`hostile_files` of seed 0, the texts alone (the parametrized cases of the reader tests)
HOSTILE_TEXTS: tuple[bytes, ...] = tuple(data for _, data in hostile_files(0))


def garbage_value(rng: np.random.Generator, depth: int = 0) -> Any:
    """A random JSON value: numbers at the edge, strings of control and non-ASCII characters,
    deep or wide lists and objects."""
    kind = rng.integers(0, 10 if depth < 4 else 6)
    if kind == 0:
        return None
    if kind == 1:
        return bool(rng.integers(0, 2))
    if kind == 2:
        return int(rng.choice([0, -1, 1, 2**31, 2**53 + 1, -(2**63), 10**30]))
    if kind == 3:
        return float(rng.choice([0.0, -0.0, 1e-320, 1e308, -1e308, 0.5, 3.0, 1e16]))
    if kind == 4:
        return "".join(rng.choice(list("a1 ,.;:[]{}\"'\\\t\u00b2\u0665é\u202e\ufeff"), size=rng.integers(0, 12)))
    if kind == 5:
        return rng.choice(
            [
                "depot",
                "node1",
                "L1",
                "FeatureCollection",
                "Point",
                "LineString",
                "delay",
                "new_task",
                "ca",
                "cua",
                "optimal",
                "beamroute.solution/1",
                "beamroute.instance/1",
                "beamroute.events/1",
            ]
        ).item()
    if kind <= 7:
        return [garbage_value(rng, depth + 1) for _ in range(rng.integers(0, 5))]
    keys = [
        "format",
        "routes",
        "nodes",
        "robot",
        "xy_m",
        "type",
        "features",
        "levels",
        "vertices",
        "lanes",
        "at_s",
        "events",
        "instance",
        "window_s",
        "geometry",
        "properties",
        "coordinates",
        "id",
    ]
    return {str(rng.choice(keys)): garbage_value(rng, depth + 1) for _ in range(rng.integers(0, 5))}


def _paths(doc: Any, prefix: tuple = ()) -> Iterator[tuple]:
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:6]):
            yield from _paths(v, (*prefix, i))


def mutated_documents(doc: Any, seed: int, count: int = 3) -> Iterator[Any]:
    """``count`` copies of the valid document ``doc``, each with one value somewhere inside
    replaced by :func:`garbage_value`, dropped, or duplicated into a list of itself."""
    rng = np.random.default_rng(seed)
    paths = [p for p in _paths(doc) if p]
    for _ in range(count):
        out = copy.deepcopy(doc)
        path = paths[int(rng.integers(0, len(paths)))]
        parent = out
        for key in path[:-1]:
            parent = parent[key]
        how = rng.integers(0, 4)
        if how == 0 and isinstance(parent, dict):
            del parent[path[-1]]
        elif how == 1:
            parent[path[-1]] = [parent[path[-1]]] * int(rng.integers(0, 4))
        else:
            parent[path[-1]] = garbage_value(rng)
        yield out


def yaml_text(value: Any) -> str:
    """``value`` as YAML (flow style for a scalar or a list at the top)."""
    import yaml  # type: ignore[import-untyped]  # lazy: only the YAML cases need it

    return yaml.dump(
        value, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), allow_unicode=True, default_flow_style=None
    )
