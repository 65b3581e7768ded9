"""``beamroute serve``: the planner as an HTTP service (``docs/service.md``).

* :mod:`.config` — the server's settings and limits (:class:`ServiceConfig`), bearer tokens;
* :mod:`.store` — every plan, revision, event and order in SQLite (transactions; a restart
  finds them unchanged);
* :mod:`.jobs` — what runs in the worker processes: solves, re-plans, validation, explanation,
  each calling the same library functions as the command line;
* :mod:`.manager` — the process pools, the queue and its bound, stopping, progress, the
  server-sent events;
* :mod:`.names` — robot serials and task names in requests, events and orders;
* :mod:`.models` — the pydantic models of the API (checked against the file formats);
* :mod:`.app` — the FastAPI application (routes, security, errors, metrics).

Only :mod:`.config` and :mod:`.store` are free of FastAPI: the command line imports nothing
else of this package until ``beamroute serve`` runs (uvicorn then loads :mod:`.app`).
"""

from .config import ServiceConfig

__all__ = ["ServiceConfig"]
