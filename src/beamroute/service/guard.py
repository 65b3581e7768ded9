"""The service's ASGI guard, in front of every route: the bearer token for ``/v1`` (constant-time
compare) and the request body's size (``docs/service.md``, "Security" and "Limits")."""

from __future__ import annotations

import hmac
import json
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .config import ServiceConfig

__all__ = ["Guard", "error_body"]


def error_body(message: str, detail: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The JSON body of every error answer: the one-line message and the field paths."""
    return {"message": message, "detail": detail or []}


class Guard:
    """Before any route: the bearer token for ``/v1`` (401 without a valid one) and the body
    size (413 above ``--max-body-bytes``; the body is read once, up to the limit, and replayed)."""

    def __init__(self, app: ASGIApp, config: ServiceConfig):
        self.app, self.config = app, config
        self._tokens = [t.encode() for t in config.tokens]

    def _authorised(self, scope: Scope) -> bool:
        if not self._tokens:
            return True
        header = dict(scope.get("headers") or []).get(b"authorization", b"")
        kind, _, token = header.partition(b" ")
        ok = False
        for t in self._tokens:  # every token compared, in constant time
            ok |= hmac.compare_digest(token.strip(), t)
        return kind.lower() == b"bearer" and ok

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        if (path == "/v1" or path.startswith("/v1/")) and not self._authorised(scope):
            await _send_json(
                send,
                401,
                error_body("a valid bearer token is needed (Authorization: Bearer TOKEN)"),
                {"www-authenticate": "Bearer"},
            )
            return
        limit = self.config.max_body_bytes
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > limit):
            await _send_json(send, 413, error_body(f"the request body is larger than {limit} bytes (--max-body-bytes)"))
            return
        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        chunks, total = [], 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            body = msg.get("body", b"")
            total += len(body)
            if total > limit:
                await _send_json(
                    send, 413, error_body(f"the request body is larger than {limit} bytes (--max-body-bytes)")
                )
                return
            chunks.append(body)
            if not msg.get("more_body"):
                break
        whole = b"".join(chunks)
        done = False

        async def replay() -> Message:
            nonlocal done
            if not done:
                done = True
                return {"type": "http.request", "body": whole, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _send_json(send: Send, status: int, body: dict[str, Any], headers: dict[str, str] | None = None) -> None:
    raw = json.dumps(body).encode()
    hdrs = [(b"content-type", b"application/json"), (b"content-length", str(len(raw)).encode())]
    hdrs += [(k.encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": hdrs})
    await send({"type": "http.response.body", "body": raw})
