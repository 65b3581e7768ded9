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
from typing import Any

from ..io.export.vda5050 import SERIAL_RE
from ..operations.events import EventError

__all__ = ["serials_for", "task_list", "task_names", "tasks_after", "resolve_events", "needs_names", "NameError_"]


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
                raise NameError_(f"fleet[{k}].serial", f"{str(s)[:40]!r} is not a VDA 5050 serial number; use only "
                                 "A-Z a-z 0-9 _ . : - (no leading '.')")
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
    new = sorted((e.get("at_s", 0.0), k, e.get("name")) for k, e in enumerate(events.get("events") or [])
                 if isinstance(e, dict) and e.get("type") == "new_task")
    return [*tasks, *((name if isinstance(name, str) and name else None) for _, _, name in new)]


def _needs_names(doc: Any) -> bool:
    events = doc.get("events") if isinstance(doc, dict) else None
    return isinstance(events, list) and any(
        isinstance(e, dict) and (isinstance(e.get("robot"), str) or isinstance(e.get("node"), str)
                                 or isinstance(e.get("at_node"), str)
                                 or any(isinstance(v, str) for v in (e.get("conflicts_with") or [])
                                        if isinstance(e.get("conflicts_with"), list)))
        for e in events)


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
    timed = [(e.get("at_s"), k) for k, e in enumerate(out["events"]) if isinstance(e, dict)
             and e.get("type") == "new_task" and isinstance(e.get("at_s"), (int, float))]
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
                raise NameError_(f"{where}.robot", f"no robot has serial {e['robot'][:40]!r} (serials: "
                                 f"{', '.join(serials[:10])})")
            e["robot"] = robots[e["robot"]]
        for key in ("node", "at_node"):
            if key in e:
                e[key] = task(e[key], f"{where}.{key}")
        if isinstance(e.get("conflicts_with"), list):
            e["conflicts_with"] = [task(v, f"{where}.conflicts_with[{q}]") for q, v in enumerate(e["conflicts_with"])]
    return out
