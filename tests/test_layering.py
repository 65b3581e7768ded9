"""The layering contract of ``docs/design/architecture.md``, checked on the source.

Every module under ``src/beamroute`` is parsed with :mod:`ast` (nothing is imported). From
its import statements the module-level import graph is built (relative imports resolved,
``from pkg import name`` an edge to ``pkg.name`` when that is a module, imports under
``if TYPE_CHECKING:`` left out, imports inside functions kept apart). Then:

(a) the module-level graph has no cycle;
(b) every module-level import points to the same or a lower layer (the table below; the
    package's ``__init__`` — the public API — and ``__main__`` sit above every layer, so no
    module inside may import them);
(c) every import inside a function carries a ``# lazy: <why>`` comment on its line and loads a
    third-party library, never a beamroute module.

Inside ``solvers/`` the modules also follow their own order (:data:`SOLVER_ORDER`).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "beamroute"

#: The table of docs/design/architecture.md: a module may import its own layer and the layers
#: with a smaller number, never a larger one.
LAYERS: dict[str, int] = {
    "_version": 1,
    "errors": 1,
    "checks": 1,
    "units": 1,
    "network": 1,
    "lanes": 1,
    "resources": 1,
    "channel": 2,
    "channel_models": 2,
    "radio_maps": 2,
    "conflicts": 3,
    "instance": 4,
    "instance_fields": 4,
    "instance_conflicts": 4,
    "shift_rules": 4,
    "battery": 4,
    "travel": 4,
    "fleet": 4,
    "timing": 5,
    "objective": 5,
    "charging": 5,
    "plan": 6,
    "feasibility": 7,
    "verify.plan_checks": 7,  # the plan's feasibility: every engine's plan passes it
    "verify.charge_checks": 7,
    "verify.violation": 7,
    "solvers": 8,
    "formats": 9,  # every file format: parse <-> dataclasses, below everything that judges or runs a plan
    "explain": 10,
    "evaluate": 11,
    "operations": 12,  # events, state at t, re-plan: above solvers, formats and evaluate
    "verify": 13,  # the one validator's upper part: claims, re-plans, files
    "plotting": 14,
    "experiments": 15,
    "service": 16,  # the HTTP service: above everything it serves, below the command line
    "fleet_link": 17,  # VDA 5050 over MQTT for the service and the virtual fleet: above service, below cli
    "cli": 18,
}
#: ``beamroute/__init__.py`` (the public API) and ``__main__``: above every layer, imported by none.
FACADE = 19

#: Inside ``solvers/``, lowest first (architecture.md): ``result``, ``options``, ``runner``, ``stop``, ``jit`` →
#: ``params``, ``lns/params``, ``cpsat/params``, ``footprint``, ``shift`` → ``registry`` → ``assignment``,
#: ``load`` → ``bounds`` → ``colgen/*``, ``cpsat/*`` →
#: ``lns/*`` → ``milp_model`` → ``brute``, ``milp``, ``idle``, ``charge_relief`` → ``charge_stops`` →
#: ``charge_tasks`` → ``charge_rounds`` → ``api`` → the package itself.
SOLVER_ORDER: tuple[tuple[str, ...], ...] = (
    ("result", "options", "runner", "stop", "jit"),
    ("params", "lns.params", "cpsat.params", "footprint", "shift"),
    ("registry",),
    ("assignment", "load"),
    ("bounds",),
    ("colgen", "cpsat"),
    ("lns",),
    ("milp_model",),
    ("brute", "milp", "idle", "charge_relief"),
    ("charge_stops",),
    ("charge_tasks",),
    ("charge_rounds",),
    ("api",),
    ("",),
)


@dataclass(frozen=True)
class Import:
    source: str  # importing module
    target: str  # imported module (absolute)
    line: int
    text: str  # the statement's source lines
    in_function: bool


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    is_package: bool


def discover(src: Path = SRC) -> dict[str, Module]:
    """Every module file of the package, by dotted name. A ``x.py`` beside a package ``x/`` can
    never be imported (the package wins); it is kept under ``x(x.py)`` so that it is checked too."""
    out: dict[str, Module] = {}
    for path in sorted((src / ROOT).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        name = ".".join(parts)
        if not is_package and (path.with_suffix("") / "__init__.py").exists():
            name = f"{name}({path.name})"
        out[name] = Module(name, path, is_package)
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _base(module: Module, level: int, name: str | None) -> str:
    """The absolute module of ``from <level dots><name> import …`` in ``module``."""
    if level == 0:
        return name or ""
    package = module.name.split("(")[0] if module.is_package else module.name.split("(")[0].rpartition(".")[0]
    parts = package.split(".")
    if level > 1:
        parts = parts[: len(parts) - (level - 1)]
    return ".".join(parts + ([name] if name else []))


def imports_of(module: Module, source: str, known: set[str]) -> list[Import]:
    """The import statements of one module (see the module docstring)."""
    lines = source.splitlines()
    found: list[Import] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.orelse:  # the else branch runs
                    visit_stmt(sub, in_function)
                continue
            visit_stmt(child, in_function)

    def visit_stmt(child: ast.AST, in_function: bool) -> None:
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            text = "\n".join(lines[child.lineno - 1 : child.end_lineno])
            for target in _targets(module, child, known):
                found.append(Import(module.name, target, child.lineno, text, in_function))
            return
        inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        visit(child, inner)

    visit(ast.parse(source, filename=str(module.path)), False)
    return found


def _targets(module: Module, node: ast.Import | ast.ImportFrom, known: set[str]) -> list[str]:
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = _base(module, node.level, node.module)
    out = []
    for alias in node.names:
        sub = f"{base}.{alias.name}" if base else alias.name
        out.append(sub if sub in known else base)
    return out


def layer(name: str) -> int:
    """The layer of a beamroute module (``KeyError`` if the table has none)."""
    parts = name.split("(")[0].split(".")
    if parts == [ROOT] or parts == [ROOT, "__main__"]:
        return FACADE
    if ".".join(parts[1:3]) in LAYERS:  # a module with a layer of its own (verify.plan_checks)
        return LAYERS[".".join(parts[1:3])]
    return LAYERS[parts[1]]


def solver_rank(name: str) -> int | None:
    """The position of a ``beamroute.solvers`` module in :data:`SOLVER_ORDER` (``None``: not listed)."""
    rel = name.split("(")[0].removeprefix(f"{ROOT}.solvers").removeprefix(".")
    for rank, group in enumerate(SOLVER_ORDER):
        if rel in group:
            return rank
    for rank, group in enumerate(SOLVER_ORDER):
        if rel.split(".")[0] in group and rel.split(".")[0]:
            return rank
    return None


def _in_solvers(name: str) -> bool:
    return name == f"{ROOT}.solvers" or name.startswith(f"{ROOT}.solvers.") or name.startswith(f"{ROOT}.solvers(")


def _graph() -> tuple[dict[str, Module], list[Import]]:
    modules = discover()
    known = {m.split("(")[0] for m in modules}
    edges: list[Import] = []
    for mod in modules.values():
        edges += imports_of(mod, mod.path.read_text(encoding="utf-8"), known)
    return modules, edges


MODULES, EDGES = _graph()
INTERNAL = [e for e in EDGES if e.target == ROOT or e.target.startswith(f"{ROOT}.")]


def _where(e: Import) -> str:
    return f"{MODULES[e.source].path.relative_to(SRC.parent)}:{e.line}: {e.text.strip()}"


def find_cycle(edges: list[tuple[str, str]]) -> list[str] | None:
    """A cycle of the directed graph as ``[a, b, …, a]``, or ``None``."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(v: str) -> list[str] | None:
        state[v] = 1
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                return stack[stack.index(w) :] + [w]
            if w not in state:
                found = dfs(w)
                if found:
                    return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state:
            found = dfs(v)
            if found:
                return found
    return None


# ---------------------------------------------------------------- the checker checks itself
def test_the_checker_resolves_imports_and_finds_cycles(tmp_path):
    pkg = tmp_path / ROOT
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import b\n")
    (pkg / "a.py").write_text(
        "from typing import TYPE_CHECKING\nfrom .sub import b, VALUE\nif TYPE_CHECKING:\n"
        "    from . import c\n\ndef f():\n    import numpy  # lazy: heavy\n"
        "    from .c import g\n"
    )
    (pkg / "sub" / "b.py").write_text("from ..a import thing\nimport beamroute.c\n")
    (pkg / "c.py").write_text("")
    mods = discover(tmp_path)
    known = set(mods)
    got = {
        name: [(i.target, i.in_function) for i in imports_of(m, m.path.read_text(), known)] for name, m in mods.items()
    }
    assert got[f"{ROOT}.a"] == [
        ("typing", False),
        (f"{ROOT}.sub.b", False),
        (f"{ROOT}.sub", False),
        ("numpy", True),
        (f"{ROOT}.c", True),
    ]
    assert got[f"{ROOT}.sub"] == [(f"{ROOT}.sub.b", False)]
    assert got[f"{ROOT}.sub.b"] == [(f"{ROOT}.a", False), (f"{ROOT}.c", False)]
    assert find_cycle([("x", "y"), ("y", "z"), ("z", "x")]) == ["x", "y", "z", "x"]
    assert find_cycle([("x", "y"), ("y", "z")]) is None
    assert layer(f"{ROOT}.formats.vrplib") == 9 and layer(ROOT) == FACADE
    assert layer(f"{ROOT}.verify.plan_checks") == 7 and layer(f"{ROOT}.verify.replan") == 13
    assert solver_rank(f"{ROOT}.solvers.lns.params") == 1 and solver_rank(f"{ROOT}.solvers.lns.search") == 6
    assert solver_rank(f"{ROOT}.solvers") == len(SOLVER_ORDER) - 1


# ---------------------------------------------------------------- the whole package
def test_every_module_has_a_layer():
    missing = [
        m
        for m in MODULES
        if m.split(".")[1:2] and m.split("(")[0].split(".")[1] not in LAYERS and m.split("(")[0] != f"{ROOT}.__main__"
    ]
    assert not missing, f"modules missing from the layer table: {missing}"


ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "design" / "architecture.md"


def documented_layers(text: str) -> dict[str, str]:
    """The layer table of architecture.md: each module (a cell's backquoted names) → its layer
    cell as written."""
    out: dict[str, str] = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) < 4 or not cells[1] or cells[1] in ("layer", "---"):
            continue
        for name in cells[2].split(","):
            out[name.strip().strip("`")] = cells[1]
    return out


def test_the_documented_table_is_the_checked_one():
    """architecture.md's layer table names the same modules as :data:`LAYERS`, at the same
    layers, every one a whole number."""
    table = documented_layers(ARCHITECTURE.read_text(encoding="utf-8").split("## Layers", 1)[1].split("\n## ", 1)[0])
    assert all(v.isdigit() for v in table.values()), f"layers must be whole numbers: {table}"
    assert {k: int(v) for k, v in table.items()} == LAYERS


def test_formats_imports_no_engine_operation_evaluation_or_verification():
    """The file formats parse and write; they never run or judge a plan (``solvers.result``,
    the result's dataclasses, is the one module of ``solvers`` they read)."""
    bad = [
        _where(e)
        for e in INTERNAL
        if e.source.startswith(f"{ROOT}.formats")
        and (
            e.target.split(".")[1] in ("operations", "evaluate", "verify", "explain", "experiments", "plotting")
            or (e.target.split(".")[1] == "solvers" and e.target != f"{ROOT}.solvers.result")
        )
    ]
    assert not bad, "formats imports what it must not:\n" + "\n".join(bad)


def test_no_import_cycles():
    edges = [(e.source.split("(")[0], e.target) for e in INTERNAL if not e.in_function]
    cycle = find_cycle(edges)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_imports_point_to_the_same_or_a_lower_layer():
    bad = list(
        dict.fromkeys(
            f"{_where(e)}  (layer {layer(e.source)} imports layer {layer(e.target)})"
            for e in INTERNAL
            if not e.in_function and layer(e.target) > layer(e.source)
        )
    )
    assert not bad, "imports that point up:\n" + "\n".join(bad)


def _function_import_problems(in_solvers: bool) -> list[str]:
    out: list[str] = []
    for e in EDGES:
        if not e.in_function or _in_solvers(e.source) != in_solvers:
            continue
        if e.target == ROOT or e.target.startswith(f"{ROOT}."):
            out.append(f"{_where(e)}  (a beamroute module imported inside a function: move it to the top)")
        elif "# lazy:" not in e.text:
            out.append(f"{_where(e)}  (an import inside a function needs '# lazy: <why>' on its line)")
    return list(dict.fromkeys(out))  # one line per statement


def test_imports_inside_functions_are_marked_lazy():
    problems = _function_import_problems(in_solvers=False)
    assert not problems, "\n".join(problems)


# ---------------------------------------------------------------- inside solvers/ (engine refactor)
def test_solvers_imports_inside_functions_are_marked_lazy():
    problems = _function_import_problems(in_solvers=True)
    assert not problems, "\n".join(problems)


def test_solvers_internal_order():
    bad = []
    for e in INTERNAL:
        if e.in_function or not (_in_solvers(e.source) and _in_solvers(e.target)):
            continue
        a, b = solver_rank(e.source), solver_rank(e.target)
        if a is None or b is None or b > a:
            bad.append(f"{_where(e)}  (rank {a} imports rank {b})")
    bad = list(dict.fromkeys(bad))
    assert not bad, "solvers/ imports against its order:\n" + "\n".join(bad)


# ---------------------------------------------------------------- what the CLI loads at start
HEAVY = ("matplotlib", "ortools", "highspy", "numba", "distributed", "dask", "imageio", "imageio_ffmpeg", "PIL")


def test_cli_start_loads_no_heavy_library():
    """``beamroute --help`` builds the commands without matplotlib, the solver libraries, Dask
    or the video writers (they load when a command needs them)."""
    code = (
        "import sys, typer\nfrom beamroute.cli import app\ntyper.main.get_command(app)\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
