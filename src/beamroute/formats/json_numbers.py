"""Numbers at the edge of a JSON document: the one walk every reader runs after parsing.

Python's :func:`json.loads` accepts ``NaN``, ``Infinity`` and ``-Infinity``, reads ``1e400`` as
infinity, keeps integers of any size exactly (a 400-digit integer has no float), and nests as
deep as its recursion limit. None of these is a meaningful instance or solution, and each used
to slip through (a ``NaN`` time makes every comparison false) or end in a crash later.
:func:`check_json_numbers` walks a parsed document once, without recursion, and raises an
:class:`~beamroute.instance.InstanceError` naming the first offending field by its path
(``routes[0].arrival_s[3]``, ``nodes[2].window_s[1]``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from ..instance import InstanceError

__all__ = ["MAX_JSON_DEPTH", "check_json_numbers", "json_path", "unique_keys"]

#: Deepest nesting of objects and lists a beamroute file may have (a solution file needs 5:
#: ``instance.nodes[k].xy_m[0]``; a re-planned one 7: ``original.instance.nodes[k].xy_m[0]``);
#: deeper is refused before anything else reads the document.
MAX_JSON_DEPTH = 64


class _Duplicated(dict):
    """An object of a parsed document that names a key twice (``duplicate``: the first such key);
    :func:`check_json_numbers` refuses it with the key's path."""

    __slots__ = ("duplicate",)
    duplicate: str


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` of :func:`json.loads`: the object as a ``dict``, marked when a key
    appears twice (Python keeps the last silently, other readers the first: two readers would
    see two plans), so that :func:`check_json_numbers` names it."""
    out = dict(pairs)
    if len(out) == len(pairs):
        return out
    seen: set[str] = set()
    for key, _ in pairs:
        if key in seen:
            break
        seen.add(key)
    marked = _Duplicated(out)
    marked.duplicate = key
    return marked


def json_path(parent: str, key: str | int) -> str:
    """The path of member ``key`` of the value at ``parent``: ``a.b`` for an object member,
    ``a[3]`` for a list item, ``key`` alone at the top level."""
    if isinstance(key, int):
        return f"{parent}[{key}]"
    return f"{parent}.{key}" if parent else str(key)


def check_json_numbers(data: Any, root: str = "", max_depth: int = MAX_JSON_DEPTH) -> None:
    """Refuse non-finite numbers, integers too large for a float, nesting deeper than
    ``max_depth`` and (in a document parsed with :func:`unique_keys`) a key given twice in one
    object, anywhere in a parsed JSON document.

    Args:
        data: the document (``dict``/``list``/``str``/``int``/``float``/``bool``/``None``).
        root: the path of ``data`` itself (``""`` for a whole file).
        max_depth: levels of objects and lists allowed (the top-level value is level 1).

    Raises:
        InstanceError: the field (its path, or ``<file>`` at the top) and what is wrong with it.
    """
    if not isinstance(data, (dict, list)):
        _check_leaf(data, root)
        return
    _enter(data, root, 1, max_depth)
    # depth first with each container's iterator kept on the stack: fields are judged in file
    # order, and only containers get a path built and a stack entry (a list of a million numbers
    # costs no million paths)
    stack: list[tuple[Iterator[tuple[Any, Any]], str, int]] = [(_items(data), root, 1)]
    while stack:
        items, path, depth = stack[-1]
        for k, v in items:
            if isinstance(v, (dict, list)):
                child = json_path(path, k)
                _enter(v, child, depth + 1, max_depth)
                stack.append((_items(v), child, depth + 1))
                break
            if isinstance(v, float):
                if not math.isfinite(v):
                    _check_leaf(v, json_path(path, k))
            elif isinstance(v, int) and not isinstance(v, bool) and not -(2**1023) < v < 2**1023:
                _check_leaf(v, json_path(path, k))
        else:
            stack.pop()


def _items(value: dict | list) -> Iterator[tuple[Any, Any]]:
    return iter(value.items()) if isinstance(value, dict) else enumerate(value)


def _enter(value: dict | list, path: str, depth: int, max_depth: int) -> None:
    if isinstance(value, _Duplicated):
        raise InstanceError(
            json_path(path, value.duplicate),
            "given twice in one object; give each field once (readers differ on which one counts)",
        )
    if depth > max_depth:
        raise InstanceError(
            "<file>", f"JSON nested deeper than {max_depth} levels; a beamroute file is a few levels deep"
        )


def _check_leaf(value: Any, path: str) -> None:
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InstanceError(
                path or "<file>",
                f"must be a finite number, got {value!r} (NaN, Infinity and numbers beyond ±1.8e308 are not allowed)",
            )
    elif isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            raise InstanceError(
                path or "<file>",
                f"integer with {len(str(abs(value)))} digits is too large for a float (at most ±1.8e308)",
            ) from None
