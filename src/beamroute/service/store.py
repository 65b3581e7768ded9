"""Every plan, revision, event and order of the service in one SQLite file (the standard
library's :mod:`sqlite3`; ``docs/service.md``, "Durability").

Each write is one transaction (``with conn:``), so a crash — ``kill -9`` included — leaves a
plan, a revision with its events, or an order whole or not at all; the journal is WAL with
``synchronous=FULL``, so a committed write survives a power cut too. Solution documents are
stored as the library writes them (JSON text), so the service does not re-shape them.
On start :meth:`Store.recover` marks jobs that were queued or running ``stopped``: their best
plan so far (revision 0, if one was found) stays.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Store", "read_solution_text", "PlanRow", "PlanHead", "RevisionRow", "STATES", "TERMINAL"]

#: a plan's states; ``done``, ``stopped`` and ``failed`` are final for its solve
STATES = ("queued", "running", "done", "stopped", "failed")
TERMINAL = frozenset({"done", "stopped", "failed"})

_SCHEMA = """
CREATE TABLE IF NOT EXISTS plans (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    state TEXT NOT NULL,
    request TEXT NOT NULL,          -- the request (JSON): instance, scheme, solver, limits, fleet
    serials TEXT NOT NULL,          -- the robots' serial numbers, robot order (JSON list)
    tasks TEXT NOT NULL,            -- the task names of the latest revision, node order (JSON list, null: unnamed)
    message TEXT NOT NULL DEFAULT '',
    progress TEXT,                  -- the last progress snapshot (JSON) while solving
    solve_s REAL,                   -- wall time of the solve
    created_s REAL NOT NULL,
    updated_s REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS revisions (
    plan_id TEXT NOT NULL REFERENCES plans(id),
    revision INTEGER NOT NULL,
    solution TEXT NOT NULL,         -- the solution document as the library writes it
    status TEXT NOT NULL,
    objective_s REAL,
    runtime_s REAL,
    created_s REAL NOT NULL,
    PRIMARY KEY (plan_id, revision)
);
CREATE TABLE IF NOT EXISTS events (
    plan_id TEXT NOT NULL REFERENCES plans(id),
    revision INTEGER NOT NULL,      -- the revision these events made
    body TEXT NOT NULL,             -- the events document (beamroute.events/1), robots and tasks by number
    received TEXT NOT NULL,         -- the document as posted (serials and task names kept)
    created_s REAL NOT NULL,
    PRIMARY KEY (plan_id, revision)
);
CREATE TABLE IF NOT EXISTS orders (
    plan_id TEXT NOT NULL REFERENCES plans(id),
    revision INTEGER NOT NULL,
    serials TEXT NOT NULL,          -- the serial numbers the orders were made for (JSON list)
    body TEXT NOT NULL,             -- {"orders": [...]}
    created_s REAL NOT NULL,
    PRIMARY KEY (plan_id, revision, serials)
);
CREATE TABLE IF NOT EXISTS fleet_links (
    plan_id TEXT PRIMARY KEY REFERENCES plans(id),
    state TEXT NOT NULL,            -- the fleet link's state of a live plan (JSON, docs/fleet_link.md)
    updated_s REAL NOT NULL
);
"""


@dataclass(frozen=True)
class PlanRow:
    id: str
    name: str
    state: str
    request: dict[str, Any]
    message: str
    progress: dict[str, Any] | None
    solve_s: float | None
    created_s: float
    updated_s: float


@dataclass(frozen=True)
class PlanHead:
    id: str
    name: str
    state: str
    message: str
    progress: dict[str, Any] | None
    serials: list[str]
    tasks: list[str | None]


@dataclass(frozen=True)
class RevisionRow:
    plan_id: str
    revision: int
    solution: str
    status: str
    objective_s: float | None
    runtime_s: float | None
    created_s: float


class Store:
    """The database: one connection, its calls serialised by a lock (each is short; solves run
    elsewhere), usable from the event loop and the pools' callback threads."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            self.path.parent.mkdir(parents=True)
        self._lock = threading.RLock()
        self._conn = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None, timeout=30)
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute("PRAGMA foreign_keys=ON")
        with self._tx() as c:
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    c.execute(stmt)

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One transaction (``BEGIN IMMEDIATE`` … ``COMMIT``, rolled back on any error)."""
        with self._lock:
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield self._conn
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise
            self._conn.execute("COMMIT")

    def close(self) -> None:
        with self._lock:
            self._conn.close()

    # ------------------------------------------------------------------ plans
    def recover(self) -> list[str]:
        """Jobs left ``queued`` or ``running`` by a server that stopped become ``stopped`` (their
        best plan so far kept); returns their ids."""
        with self._tx() as c:
            ids = [r[0] for r in c.execute("SELECT id FROM plans WHERE state IN ('queued', 'running')")]
            c.execute(
                "UPDATE plans SET state = 'stopped', progress = NULL, updated_s = ?, message = CASE WHEN "
                "EXISTS (SELECT 1 FROM revisions r WHERE r.plan_id = plans.id) THEN 'the server stopped while "
                "this plan was solved; its best plan so far is kept' ELSE 'the server stopped before this plan "
                "had a solution' END WHERE state IN ('queued', 'running')",
                (time.time(),),
            )
        return ids

    def add_plan(
        self, plan_id: str, name: str, request: dict[str, Any], serials: list[str], tasks: list[str | None]
    ) -> None:
        now = time.time()
        with self._tx() as c:
            c.execute(
                "INSERT INTO plans (id, name, state, request, serials, tasks, created_s, updated_s) VALUES "
                "(?, ?, 'queued', ?, ?, ?, ?, ?)",
                (plan_id, name, json.dumps(request), json.dumps(serials), json.dumps(tasks), now, now),
            )

    def set_state(
        self,
        plan_id: str,
        state: str,
        message: str | None = None,
        solve_s: float | None = None,
        only_from: tuple[str, ...] | None = None,
    ) -> bool:
        """Set a plan's state (and message, solve time); with ``only_from`` only from those states.
        Returns whether a row changed."""
        assert state in STATES
        sql = "UPDATE plans SET state = ?, updated_s = ?"
        args: list[Any] = [state, time.time()]
        if message is not None:
            sql += ", message = ?"
            args.append(message)
        if solve_s is not None:
            sql += ", solve_s = ?"
            args.append(solve_s)
        if state in TERMINAL:
            sql += ", progress = NULL"
        sql += " WHERE id = ?"
        args.append(plan_id)
        if only_from:
            sql += f" AND state IN ({', '.join('?' * len(only_from))})"
            args += list(only_from)
        with self._tx() as c:
            return c.execute(sql, args).rowcount > 0

    def set_progress(self, plan_id: str, progress: dict[str, Any]) -> None:
        with self._tx() as c:
            c.execute(
                "UPDATE plans SET progress = ?, updated_s = ? WHERE id = ? AND state = 'running'",
                (json.dumps(progress), time.time(), plan_id),
            )

    def plan(self, plan_id: str) -> PlanRow | None:
        with self._lock:
            r = self._conn.execute(
                "SELECT id, name, state, request, message, progress, solve_s, created_s, "
                "updated_s FROM plans WHERE id = ?",
                (plan_id,),
            ).fetchone()
        if r is None:
            return None
        return PlanRow(
            r[0], r[1], r[2], json.loads(r[3]), r[4], None if r[5] is None else json.loads(r[5]), r[6], r[7], r[8]
        )

    def plan_head(self, plan_id: str) -> PlanHead | None:
        """A plan without its request (the cheap read)."""
        with self._lock:
            r = self._conn.execute(
                "SELECT name, state, message, progress, serials, tasks FROM plans WHERE id = ?", (plan_id,)
            ).fetchone()
        return (
            None
            if r is None
            else PlanHead(
                plan_id,
                r[0],
                r[1],
                r[2],
                None if r[3] is None else json.loads(r[3]),
                json.loads(r[4]),
                json.loads(r[5]),
            )
        )

    def plans(self, limit: int = 100, offset: int = 0) -> list[tuple[str, str, str]]:
        """``(id, name, state)`` of stored plans, newest first."""
        with self._lock:
            return [
                tuple(r)
                for r in self._conn.execute(
                    "SELECT id, name, state FROM plans ORDER BY created_s DESC, id LIMIT ? OFFSET ?", (limit, offset)
                )
            ]

    def count_plans(self) -> int:
        with self._lock:
            return int(self._conn.execute("SELECT COUNT(*) FROM plans").fetchone()[0])

    def counts_by_state(self) -> dict[str, int]:
        with self._lock:
            got = dict(self._conn.execute("SELECT state, COUNT(*) FROM plans GROUP BY state").fetchall())
        return {s: int(got.get(s, 0)) for s in STATES}

    # ------------------------------------------------------------------ revisions
    def put_first(
        self, plan_id: str, solution: str, status: str, objective: float | None, runtime: float | None
    ) -> bool:
        """Revision 0 of a plan being solved: written, or replaced by a better plan so far, in one
        transaction; refused (``False``) once the plan has a later revision."""
        with self._tx() as c:
            if c.execute("SELECT 1 FROM revisions WHERE plan_id = ? AND revision > 0", (plan_id,)).fetchone():
                return False
            c.execute(
                "INSERT OR REPLACE INTO revisions (plan_id, revision, solution, status, objective_s, runtime_s, "
                "created_s) VALUES (?, 0, ?, ?, ?, ?, ?)",
                (plan_id, solution, status, objective, runtime, time.time()),
            )
            return True

    def add_revision(
        self,
        plan_id: str,
        revision: int,
        solution: str,
        status: str,
        objective: float | None,
        runtime: float | None,
        events: str,
        received: str,
        tasks: list[str | None] | None = None,
    ) -> None:
        """A re-plan: its revision, the events that made it and the task names after it, in one
        transaction (all or nothing)."""
        now = time.time()
        with self._tx() as c:
            c.execute(
                "INSERT INTO revisions (plan_id, revision, solution, status, objective_s, runtime_s, created_s) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (plan_id, revision, solution, status, objective, runtime, now),
            )
            c.execute(
                "INSERT INTO events (plan_id, revision, body, received, created_s) VALUES (?, ?, ?, ?, ?)",
                (plan_id, revision, events, received, now),
            )
            c.execute("UPDATE plans SET updated_s = ? WHERE id = ?", (now, plan_id))
            if tasks is not None:
                c.execute("UPDATE plans SET tasks = ? WHERE id = ?", (json.dumps(tasks), plan_id))

    def latest(self, plan_id: str) -> RevisionRow | None:
        with self._lock:
            r = self._conn.execute(
                "SELECT plan_id, revision, solution, status, objective_s, runtime_s, created_s "
                "FROM revisions WHERE plan_id = ? ORDER BY revision DESC LIMIT 1",
                (plan_id,),
            ).fetchone()
        return None if r is None else RevisionRow(*r)

    def latest_status(self, plan_id: str) -> tuple[int, str] | None:
        """``(revision, status)`` of a plan's latest revision, without its document."""
        with self._lock:
            r = self._conn.execute(
                "SELECT revision, status FROM revisions WHERE plan_id = ? ORDER BY revision DESC LIMIT 1", (plan_id,)
            ).fetchone()
        return None if r is None else (int(r[0]), str(r[1]))

    def revision(self, plan_id: str, revision: int) -> RevisionRow | None:
        with self._lock:
            r = self._conn.execute(
                "SELECT plan_id, revision, solution, status, objective_s, runtime_s, created_s "
                "FROM revisions WHERE plan_id = ? AND revision = ?",
                (plan_id, revision),
            ).fetchone()
        return None if r is None else RevisionRow(*r)

    def revisions(self, plan_id: str) -> list[dict[str, Any]]:
        """Every revision of a plan without its document: number, status, objective, runtime,
        time, and the events that made it (``None`` for revision 0)."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT r.revision, r.status, r.objective_s, r.runtime_s, r.created_s, e.received FROM revisions r "
                "LEFT JOIN events e ON e.plan_id = r.plan_id AND e.revision = r.revision WHERE r.plan_id = ? "
                "ORDER BY r.revision",
                (plan_id,),
            ).fetchall()
        return [
            {
                "revision": r[0],
                "status": r[1],
                "objective_s": r[2],
                "runtime_s": r[3],
                "created_s": r[4],
                "events": None if r[5] is None else json.loads(r[5]),
            }
            for r in rows
        ]

    # ------------------------------------------------------------------ orders
    def orders(self, plan_id: str, revision: int, serials: list[str]) -> str | None:
        with self._lock:
            r = self._conn.execute(
                "SELECT body FROM orders WHERE plan_id = ? AND revision = ? AND serials = ?",
                (plan_id, revision, json.dumps(serials)),
            ).fetchone()
        return None if r is None else str(r[0])

    def put_orders(self, plan_id: str, revision: int, serials: list[str], body: str) -> None:
        with self._tx() as c:
            c.execute(
                "INSERT OR IGNORE INTO orders (plan_id, revision, serials, body, created_s) VALUES (?, ?, ?, ?, ?)",
                (plan_id, revision, json.dumps(serials), body, time.time()),
            )

    # ------------------------------------------------------------------ the fleet link's hook
    def put_link(self, plan_id: str, state: str) -> None:
        """Keep the fleet link's state of a live plan (a JSON text it alone reads)."""
        with self._tx() as c:
            c.execute(
                "INSERT INTO fleet_links (plan_id, state, updated_s) VALUES (?, ?, ?) ON CONFLICT(plan_id) "
                "DO UPDATE SET state = excluded.state, updated_s = excluded.updated_s",
                (plan_id, state, time.time()),
            )

    def links(self) -> list[tuple[str, str]]:
        """Every kept fleet link state: ``(plan_id, state)``."""
        with self._lock:
            return [(str(r[0]), str(r[1])) for r in self._conn.execute("SELECT plan_id, state FROM fleet_links")]


def read_solution_text(db: str | Path, plan_id: str, revision: int) -> str | None:
    """A revision's solution document, read-only (the worker processes read it themselves
    rather than receive it: a re-plan chain grows with every revision)."""
    conn = sqlite3.connect(f"file:{Path(db).resolve()}?mode=ro", uri=True, timeout=30)
    try:
        r = conn.execute(
            "SELECT solution FROM revisions WHERE plan_id = ? AND revision = ?", (plan_id, revision)
        ).fetchone()
    finally:
        conn.close()
    return None if r is None else str(r[0])
