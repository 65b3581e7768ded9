"""YAML as the floor files need it: safe, bounded, strict about keys, YAML 1.2 numbers.

:func:`load_yaml` parses with libyaml's C parser when PyYAML has it (``yaml.CSafeLoader``, about
four times faster than the pure-Python one), the safe constructor (tags run nothing), and, on
the composed document before any Python object is built:

* **aliases are bounded**: the document, counted with every alias expanded, may hold at most
  :data:`MAX_ALIAS_NODES` nodes more than the file itself writes (a 491-byte "billion laughs"
  expands to 10⁹); a recursive alias (``&a [*a]``) is refused;
* **duplicate keys are refused**, naming the map (YAML forbids them; PyYAML keeps the last
  silently, so a second level ``L1`` replaced the first);
* **YAML 1.2 floats** (``1e3``, ``-2E-1``: YAML 1.1 wants a dot, so PyYAML read them as text)
  are numbers.

Errors are :class:`YamlError` (a ``ValueError``) with ``part``, the path of what is wrong
(``levels.L1``), and a message.
"""

from __future__ import annotations

import re
from typing import Any

import yaml  # type: ignore[import-untyped]

from ..errors import FieldError

__all__ = ["YamlError", "load_yaml", "MAX_ALIAS_NODES", "C_LOADER"]

#: the most nodes aliases may add to a document (counted expanded): anchors for shared options
#: stay well below; a billion laughs is refused while composing, before anything is built
MAX_ALIAS_NODES = 1_000_000

_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: whether the C parser is used
C_LOADER = _BASE is not yaml.SafeLoader
_MERGE = "tag:yaml.org,2002:merge"


class YamlError(FieldError):
    """A YAML document this refuses; ``field`` names where (``<file>`` for the syntax); the
    message is the reason alone (the floor reader names the file and the part)."""

    def render(self) -> str:
        return self.reason

    @property
    def part(self) -> str:
        """Where (the same as ``field``)."""
        return str(self.field)


_INT, _FLOAT, _STR = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:str"
#: plain scalars whose tag is known at a glance (a nav graph is mostly these): decimal integers,
#: decimal fractions, and names that start with a letter no implicit resolver claims
_FAST_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")
_FAST_FLOAT = re.compile(r"[-+]?[0-9]+\.[0-9]*\Z")
_FAST_STR = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class _Loader(_BASE):  # type: ignore[misc,valid-type]
    """The safe loader (C parser when present) with YAML 1.2's float syntax, and a fast path
    for the plain scalars that make up most of a nav graph (PyYAML's resolver tries every
    implicit pattern in Python, a third of the parse)."""

    def resolve(self, kind: type, value: str, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode and implicit[0] and not self.yaml_path_resolvers:
            if _FAST_INT.match(value):
                return _INT
            if _FAST_FLOAT.match(value):
                return _FLOAT
            if _FAST_STR.match(value) and value[0] not in _CLAIMED:
                return _STR
        return str(super().resolve(kind, value, implicit))


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)
#: first characters some implicit resolver claims (yes/no/on/off/true/null/~/…): never fast-pathed
_CLAIMED = frozenset(k for k in _Loader.yaml_implicit_resolvers if k is not None)


_SCALAR, _SEQ = yaml.ScalarNode, yaml.SequenceNode


def _where(parent: dict[int, tuple[int | None, str | int]], nid: int | None) -> str:
    """The path (``levels.L1.lanes[3]``) of the node ``nid`` from the parent links."""
    keys: list[str | int] = []
    while nid is not None and nid in parent:
        nid, key = parent[nid]
        if nid is not None:
            keys.append(key)
    path = ""
    for key in reversed(keys):
        path = f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else str(key))
    return path or "<file>"


def _check(root: yaml.Node) -> None:
    """Refuse duplicate keys, recursive aliases and more than :data:`MAX_ALIAS_NODES` nodes added
    by aliases: one pass over the distinct nodes, no recursion, paths built only for an error."""
    size: dict[int, int] = {}  # expanded node count of each finished collection
    open_: set[int] = set()
    parent: dict[int, tuple[int | None, str | int]] = {id(root): (None, "")}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    distinct = 0
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            total = 1
            kids = node.value if node.__class__ is _SEQ else [n for kv in node.value for n in kv]
            for k in kids:
                total += 1 if k.__class__ is _SCALAR else size[id(k)]
            size[nid] = total
            open_.discard(nid)
            if total > distinct + MAX_ALIAS_NODES:
                raise YamlError(
                    _where(parent, nid),
                    f"aliases expand to more than {MAX_ALIAS_NODES:,} extra values; "
                    "write the values out (or use fewer nested aliases)",
                )
            continue
        if nid in size or node.__class__ is _SCALAR:
            continue
        if nid in open_:
            raise YamlError(_where(parent, nid), "a recursive alias (a value containing itself); remove it")
        open_.add(nid)
        stack.append((node, True))
        if node.__class__ is _SEQ:
            distinct += 1 + len(node.value)
            for i, v in enumerate(node.value):
                if v.__class__ is not _SCALAR:
                    parent.setdefault(id(v), (nid, i))
                    stack.append((v, False))
            continue
        distinct += 1 + 2 * len(node.value)
        seen: set[tuple[str, str]] = set()
        for k, v in node.value:
            if k.__class__ is _SCALAR:
                label: str | int = str(k.value)
                if k.tag != _MERGE:
                    key = (k.tag, k.value)
                    if key in seen:
                        path = _where(parent, nid)
                        raise YamlError(
                            f"{path}.{label}" if path != "<file>" else str(label),
                            "given twice in one "
                            "map; give each key once (a second entry would silently replace the first)",
                        )
                    seen.add(key)
            else:
                label = "<key>"
                parent.setdefault(id(k), (nid, label))
                stack.append((k, False))
            if v.__class__ is not _SCALAR:
                parent.setdefault(id(v), (nid, label))
                stack.append((v, False))


def load_yaml(text: str) -> Any:
    """The Python value of the YAML document ``text`` (module docstring), or a :class:`YamlError`."""
    loader = _Loader(text)
    try:
        try:
            node = loader.get_single_node()
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise YamlError("<file>", f"not valid YAML{where}; fix the syntax") from None
        if node is None:
            return None
        _check(node)
        try:
            return loader.construct_document(node)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise YamlError(
                "<file>",
                f"a value the safe loader cannot build{where} "
                f"({' '.join(str(getattr(exc, 'problem', '') or 'unknown tag').split())[:80]}); "
                "use plain maps, lists, numbers and text",
            ) from None
        except (ValueError, OverflowError, RecursionError):  # a timestamp or number out of range
            raise YamlError("<file>", "a value out of range (a date or number Python cannot hold); fix it") from None
    finally:
        loader.dispose()
