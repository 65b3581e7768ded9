"""The conflict model an :class:`~beamroute.instance.Instance` names (its ``conflict_spec``):
the models and the parameters each takes (:data:`CONFLICT_PARAMS`), the spec checked and
normalised (:func:`check_conflict_spec`) and the pairs the model gives (:func:`model_pairs`).

Split from ``instance.py`` (which re-exports the public names): the frozen dataclass checks
its ``conflict_spec`` here, and the file formats, events and charging compute pairs here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .channel import ChannelParams
from .channel_models import ChannelModelError, parse_channel
from .conflicts import CONFLICT_MODELS, ConflictError, conflict_pairs
from .instance_fields import InstanceError, short_repr
from .network import Network

__all__ = ["CONFLICT_PARAMS", "check_conflict_spec", "model_pairs"]


#: The conflict models an instance names (those of :mod:`beamroute.conflicts` and ``none``)
#: and the parameters each takes (SPEC §2).
CONFLICT_PARAMS: dict[str, frozenset[str]] = {
    **{m: frozenset() for m in CONFLICT_MODELS},
    "sinr": frozenset({"threshold_db", "channel"}),
    "none": frozenset(),
}


def check_conflict_spec(spec: Any, network: Network | None = None) -> dict:
    """A conflict spec (the metadata ``conflict_spec``) checked and normalised.

    ``{}`` (pairs without a model) or ``{"model": name, ...params}`` with a known model, only
    the parameters it takes (``threshold_db`` for ``sinr``, a number of dB ≥ 0), and a network
    unless the model is ``none``. Pairs never belong here (they are ``Instance.conflicts``).

    Raises:
        InstanceError: naming ``conflicts``, ``conflicts.model`` or ``conflicts.threshold_db``.
    """
    if not isinstance(spec, Mapping):
        raise InstanceError("conflicts", f'expected an object like {{"model": "beam_pairs"}}, got {short_repr(spec)}')
    if "pairs" in spec:
        raise InstanceError(
            "conflicts",
            "conflict pairs are data, not part of the conflict model: give them as "
            "Instance(conflicts=...) and keep conflict_spec for the model name and its parameters",
        )
    if not spec:
        return {}
    model = spec.get("model")
    known = tuple(CONFLICT_PARAMS)
    if model is None:
        raise InstanceError("conflicts.model", f"missing; use one of {known} or give 'pairs'")
    if not isinstance(model, str) or model not in CONFLICT_PARAMS:  # (a list or object is no model name)
        raise InstanceError("conflicts.model", f"unknown model {short_repr(model)}; use one of {known}")
    params = {k: v for k, v in spec.items() if k != "model"}
    if "threshold_db" in params and model != "sinr":
        raise InstanceError("conflicts.threshold_db", f"only the 'sinr' model takes a threshold, not {model!r}")
    unknown = sorted(set(params) - CONFLICT_PARAMS[model])
    if unknown:
        allowed = ", ".join(sorted(CONFLICT_PARAMS[model])) or "none"
        raise InstanceError("conflicts", f"unknown parameter(s) {unknown} for model {model!r}; allowed: {allowed}")
    out: dict[str, Any] = {"model": model}
    if "threshold_db" in params:
        t = params["threshold_db"]
        if (
            isinstance(t, bool)
            or not isinstance(t, (int, float, np.integer, np.floating))
            or not (math.isfinite(t) and t >= 0)
        ):
            raise InstanceError("conflicts.threshold_db", f"must be a number of dB >= 0, got {short_repr(t)}")
        out["threshold_db"] = float(t)
    if "channel" in params:  # sinr: the propagation model of L̄ (docs/channels.md), NAME[:key=value,...]
        c = params["channel"]
        if not isinstance(c, str):
            raise InstanceError("conflicts.channel", f'expected a channel spec like "inf-sl", got {short_repr(c)}')
        try:
            parse_channel(c)
        except ChannelModelError as exc:
            raise InstanceError("conflicts.channel", str(exc)) from None
        if c.strip().lower() != "paper":
            out["channel"] = c.strip()
    if model != "none" and network is None:
        raise InstanceError(
            "conflicts.model",
            f"model {model!r} needs a network; give a 'network' or use explicit 'pairs' or model 'none'",
        )
    return out


def model_pairs(spec: Mapping[str, Any], network: Network | None, xy: np.ndarray) -> np.ndarray:
    """``[P, 2]``: the conflict pairs the model of ``spec`` (checked by
    :func:`check_conflict_spec`) gives for visit nodes at ``xy`` on ``network``."""
    spec = check_conflict_spec(spec, network)
    if not spec:
        raise InstanceError("conflicts.model", "no conflict model to compute pairs from")
    if spec["model"] == "none":
        return np.zeros((0, 2), dtype=np.int64)
    assert network is not None  # check_conflict_spec wants a network for every model but none
    params: dict[str, Any] = {k: v for k, v in spec.items() if k != "model"}
    if "channel" in params:
        params["channel"] = ChannelParams(model=parse_channel(params["channel"]))
    try:
        return conflict_pairs(network, np.asarray(xy, dtype=float), spec["model"], **params)
    except ConflictError as exc:
        raise InstanceError(f"conflicts.{exc.field}", exc.reason) from None
