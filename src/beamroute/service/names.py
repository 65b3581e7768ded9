"""Robots by serial number and tasks by name (``docs/service.md``, "Names").

A plan request may give each robot a ``serial`` (``fleet: [{"serial": "AGV-07"}, …]``, robot
order); without one a robot is its instance ``fleet[k].name`` when that is a valid VDA 5050
serial number, else ``robot<k + 1>``. Tasks are named by the instance's ``nodes[k].name`` (and a
new task's ``name``). An event may name its robot by serial and its task (``node``,
``conflicts_with``, ``at_node``) by name; :func:`resolve_events` turns the names into the
numbers of the events format before the library reads the document, so the stored events are
``beamroute.events/1`` exactly, and the one the client posted is kept beside them.
"""

from __future__ import annotations

import copy
import csv
import io
from typing import Any

from ..formats.events import EventError
from ..formats.export.vda5050 import SERIAL_RE

__all__ = [
    "serials_for",
    "task_list",
    "task_names",
    "tasks_after",
    "resolve_events",
    "needs_names",
    "NameError_",
    "TASK_COLUMNS",
    "TaskListError",
    "parse_tasks_csv",
    "apply_tasks",
    "tasks_table",
    "tasks_to_csv",
]


class NameError_(EventError):  # noqa: N801 — an EventError naming the field, for names
    """A serial or task name that the plan does not have (the field named)."""


def robot_count(instance: dict[str, Any]) -> int:
    fleet = instance.get("fleet")
    if isinstance(fleet, list) and fleet:
        return len(fleet)
    robots = instance.get("robots")
    return robots if isinstance(robots, int) and not isinstance(robots, bool) else 0


def serials_for(instance: dict[str, Any], fleet: list[dict[str, Any]] | None) -> list[str]:
    """The robots' serial numbers, robot order (see the module docstring).

    Raises:
        ValueError: ``fleet`` of another length than the robots, a duplicate or a bad serial
            (the message names ``fleet[k].serial``).
    """
    K = robot_count(instance)
    if fleet is not None:
        if len(fleet) != K:
            raise NameError_("fleet", f"gives {len(fleet)} robot(s) but the instance has {K}; one entry per robot")
        out = []
        for k, rob in enumerate(fleet):
            s = rob.get("serial")
            if s is None:
                s = f"robot{k + 1}"
            if not isinstance(s, str) or not SERIAL_RE.fullmatch(s):
                raise NameError_(
                    f"fleet[{k}].serial",
                    f"{str(s)[:40]!r} is not a VDA 5050 serial number; use only A-Z a-z 0-9 _ . : - (no leading '.')",
                )
            if s in out:
                raise NameError_(f"fleet[{k}].serial", f"{s!r} is given twice; every robot needs its own serial")
            out.append(s)
        return out
    names = [r.get("name", "") if isinstance(r, dict) else "" for r in (instance.get("fleet") or [])]
    if len(names) == K and all(isinstance(s, str) and SERIAL_RE.fullmatch(s) for s in names) and len(set(names)) == K:
        return names
    return [f"robot{k + 1}" for k in range(K)]


def task_list(instance: dict[str, Any]) -> list[str | None]:
    """The task names of an instance document, node order (``None``: unnamed)."""
    out: list[str | None] = []
    for node in instance.get("nodes") or []:
        name = node.get("name") if isinstance(node, dict) else None
        out.append(name if isinstance(name, str) and name else None)
    return out


def task_names(tasks: list[str | None] | dict[str, Any]) -> dict[str, int]:
    """Task name → visit node (1-based) of a task list (or an instance document); the first
    node of a name wins."""
    names = task_list(tasks) if isinstance(tasks, dict) else tasks
    out: dict[str, int] = {}
    for k, name in enumerate(names):
        if name and name not in out:
            out[name] = k + 1
    return out


def tasks_after(tasks: list[str | None], events: dict[str, Any]) -> list[str | None]:
    """The task list after an events document (numbers already resolved): its new tasks
    appended in time order (as the library numbers them), with their names."""
    new = sorted(
        (e.get("at_s", 0.0), k, e.get("name"))
        for k, e in enumerate(events.get("events") or [])
        if isinstance(e, dict) and e.get("type") == "new_task"
    )
    return [*tasks, *((name if isinstance(name, str) and name else None) for _, _, name in new)]


def _needs_names(doc: Any) -> bool:
    events = doc.get("events") if isinstance(doc, dict) else None
    return isinstance(events, list) and any(
        isinstance(e, dict)
        and (
            isinstance(e.get("robot"), str)
            or isinstance(e.get("node"), str)
            or isinstance(e.get("at_node"), str)
            or any(
                isinstance(v, str) for v in (e.get("conflicts_with") or []) if isinstance(e.get("conflicts_with"), list)
            )
        )
        for e in events
    )


def needs_names(doc: Any) -> bool:
    """Whether an events document names a robot or a task (so the plan's names are needed)."""
    return _needs_names(doc)


def resolve_events(doc: Any, serials: list[str], tasks: dict[str, int], n_nodes: int) -> Any:
    """The events document with robots by number and tasks by node number (a copy; numbers
    stay); ``n_nodes`` is the plan's number of visit nodes. A new task's ``name`` names it (node
    n + 1, n + 2, … in time order, as the library numbers them) for the document's other events.

    Raises:
        NameError_: an unknown serial or task name (the field named, with the known ones).
    """
    if not _needs_names(doc):
        return doc
    out = copy.deepcopy(doc)
    tasks = dict(tasks)
    timed = [
        (e.get("at_s"), k)
        for k, e in enumerate(out["events"])
        if isinstance(e, dict) and e.get("type") == "new_task" and isinstance(e.get("at_s"), (int, float))
    ]
    for q, (_, k) in enumerate(sorted(timed)):
        name = out["events"][k].get("name")
        if isinstance(name, str) and name and name not in tasks:
            tasks[name] = n_nodes + q + 1
    robots = {s: k + 1 for k, s in enumerate(serials)}

    def task(value: Any, where: str) -> Any:
        if not isinstance(value, str):
            return value
        if value == "depot" and where.endswith("at_node"):
            return 0
        if value not in tasks:
            known = ", ".join(sorted(tasks)[:10]) or "none"
            raise NameError_(where, f"no task is named {value[:40]!r} (named tasks: {known})")
        return tasks[value]

    for k, e in enumerate(out["events"]):
        if not isinstance(e, dict):
            continue
        where = f"events[{k}]"
        if isinstance(e.get("robot"), str):
            if e["robot"] not in robots:
                raise NameError_(
                    f"{where}.robot", f"no robot has serial {e['robot'][:40]!r} (serials: {', '.join(serials[:10])})"
                )
            e["robot"] = robots[e["robot"]]
        for key in ("node", "at_node"):
            if key in e:
                e[key] = task(e[key], f"{where}.{key}")
        if isinstance(e.get("conflicts_with"), list):
            e["conflicts_with"] = [task(v, f"{where}.conflicts_with[{q}]") for q, v in enumerate(e["conflicts_with"])]
    return out


# ------------------------------------------------------------------ task lists
#: the columns of a task list in CSV (``docs/service.md``, "Task lists"): a place is one of
#: ``station`` (a floor vertex name), ``x_m`` + ``y_m``, or ``vertex`` (name or 0-based index)
TASK_COLUMNS = ("name", "station", "x_m", "y_m", "vertex", "window_open_s", "window_close_s", "service_s", "penalty_s")


class TaskListError(NameError_):
    """A bad task list (the row and column named)."""


def _num(value: str, where: str) -> float:
    try:
        out = float(value)
    except ValueError:
        raise TaskListError(where, f"expected a number, got {value[:40]!r}") from None
    if out != out or out in (float("inf"), float("-inf")):
        raise TaskListError(where, f"expected a finite number, got {value[:40]!r}")
    return out


def parse_tasks_csv(text: str) -> list[dict[str, Any]]:
    """The rows of a task list in CSV (a header row of :data:`TASK_COLUMNS`, in any order;
    ``name``, a place, ``window_open_s``, ``window_close_s`` and ``service_s`` required) as the
    JSON task rows ``{name, station | xy_m | vertex, window_s, service_s, penalty_s?}``.

    Raises:
        TaskListError: an unknown or missing column, a bad number (``tasks_csv[row].column``).
    """
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in reader.fieldnames or []]
    unknown = [h for h in header if h not in TASK_COLUMNS]
    if unknown or not header:
        raise TaskListError(
            "tasks_csv",
            f"unknown column(s) {unknown[:5]}; use {', '.join(TASK_COLUMNS)}"
            if unknown
            else "no header row; the first line names the columns",
        )
    for need in ("name", "window_open_s", "window_close_s", "service_s"):
        if need not in header:
            raise TaskListError("tasks_csv", f"missing column {need!r}")
    rows = []
    for k, raw in enumerate(reader):
        cell = {(key or "").strip(): (v or "").strip() for key, v in raw.items() if key}
        where = f"tasks_csv[{k}]"
        row: dict[str, Any] = {"name": cell.get("name", "")}
        if not row["name"]:
            raise TaskListError(f"{where}.name", "every task needs a name")
        if cell.get("station"):
            row["station"] = cell["station"]
        elif cell.get("x_m") or cell.get("y_m"):
            row["xy_m"] = [_num(cell.get("x_m", ""), f"{where}.x_m"), _num(cell.get("y_m", ""), f"{where}.y_m")]
        elif cell.get("vertex"):
            v = cell["vertex"]
            row["vertex"] = int(v) if v.isdigit() else v
        else:
            raise TaskListError(where, "give the task's place: station, x_m and y_m, or vertex")
        row["window_s"] = [
            _num(cell.get("window_open_s", ""), f"{where}.window_open_s"),
            _num(cell.get("window_close_s", ""), f"{where}.window_close_s"),
        ]
        row["service_s"] = _num(cell.get("service_s", ""), f"{where}.service_s")
        if cell.get("penalty_s"):
            row["penalty_s"] = _num(cell["penalty_s"], f"{where}.penalty_s")
        rows.append(row)
    if not rows:
        raise TaskListError("tasks_csv", "no task rows")
    return rows


def apply_tasks(instance: dict[str, Any], rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The instance document with its tasks replaced by a task list: node k is row k, named;
    ``station`` is the floor vertex of that name (``vertex``), ``penalty_s`` the seconds of
    objective per second late (``late_weight``: a soft window). Conflict pairs given for the old
    nodes are dropped (the model, if any, computes the new ones). The library then reads the
    document as any instance (every rule of the format).

    Raises:
        TaskListError: two tasks with one name, a station on an instance without a lane graph.
    """
    out = dict(instance)
    nodes, seen = [], set()
    graph = (instance.get("travel") or {}).get("model") == "graph"
    for k, row in enumerate(rows):
        where = f"tasks[{k}]"
        name = row["name"]
        if name in seen:
            raise TaskListError(f"{where}.name", f"{name[:40]!r} is given twice; every task needs its own name")
        seen.add(name)
        node: dict[str, Any] = {"name": name, "service_s": row["service_s"], "window_s": list(row["window_s"])}
        if row.get("station") is not None:
            if not graph:
                raise TaskListError(
                    f"{where}.station",
                    "a station is a floor vertex: the instance needs a lane graph "
                    "(travel model 'graph', e.g. from beamroute generate --floor); give xy_m instead",
                )
            node["vertex"] = row["station"]
        elif row.get("vertex") is not None:
            node["vertex"] = row["vertex"]
        elif row.get("xy_m") is not None:
            node["xy_m"] = list(row["xy_m"])
        else:
            raise TaskListError(where, "give the task's place: station, xy_m or vertex")
        if row.get("penalty_s") is not None:
            node["late_weight"] = row["penalty_s"]
        nodes.append(node)
    out["nodes"] = nodes
    conflicts = instance.get("conflicts")
    if isinstance(conflicts, dict) and "pairs" in conflicts:
        rest = {k: v for k, v in conflicts.items() if k != "pairs"}
        if rest:
            out["conflicts"] = rest
        else:
            out.pop("conflicts")
    fleet = instance.get("fleet")
    if isinstance(fleet, list):
        out["fleet"] = [{k: v for k, v in r.items() if k != "tasks"} if isinstance(r, dict) else r for r in fleet]
    return out


def tasks_table(solution: dict[str, Any], tasks: list[str | None], serials: list[str]) -> list[dict[str, Any]]:
    """The task list of a plan's solution document: per visit node its name, place, window,
    service, and the robot (serial) and start of service the plan gives it (``None``: not
    served — cancelled, or no plan)."""
    inst = solution.get("instance") or {}
    served: dict[int, tuple[int, float]] = {}
    for k, route in enumerate(solution.get("routes") or []):
        for v, t in zip(route.get("nodes") or [], route.get("arrival_s") or []):
            served[int(v)] = (int(route.get("robot", k + 1)) - 1, float(t))
    out = []
    for k, node in enumerate(inst.get("nodes") or []):
        robot: int | None
        start: float | None
        robot, start = served.get(k + 1, (None, None))
        row: dict[str, Any] = {"node": k + 1, "name": tasks[k] if k < len(tasks) else None}
        if "vertex" in node:
            row["vertex"] = node["vertex"]
        row["xy_m"] = node.get("xy_m")
        row.update(
            {
                "window_s": node.get("window_s"),
                "service_s": node.get("service_s"),
                "penalty_s": node.get("late_weight"),
                "robot": None if robot is None else (serials[robot] if robot < len(serials) else robot + 1),
                "start_s": start,
            }
        )
        out.append(row)
    return out


def tasks_to_csv(rows: list[dict[str, Any]]) -> str:
    """:func:`tasks_table` as CSV (``x_m``, ``y_m``, ``window_open_s``, ``window_close_s``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "node",
            "name",
            "vertex",
            "x_m",
            "y_m",
            "window_open_s",
            "window_close_s",
            "service_s",
            "penalty_s",
            "robot",
            "start_s",
        ]
    )
    for r in rows:
        xy = r.get("xy_m") or ["", ""]
        win = r.get("window_s") or ["", ""]
        w.writerow(
            [
                r["node"],
                r["name"] or "",
                r.get("vertex", ""),
                xy[0],
                xy[1],
                win[0],
                win[1],
                r["service_s"],
                "" if r["penalty_s"] is None else r["penalty_s"],
                "" if r["robot"] is None else r["robot"],
                "" if r["start_s"] is None else r["start_s"],
            ]
        )
    return buf.getvalue()
