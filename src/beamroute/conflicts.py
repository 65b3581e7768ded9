"""Conflict pairs: the matrix ``h_ij`` of the paper, as a list of node pairs (SPEC §2).

``h_ij = 1`` means visit nodes i and j must not be served at overlapping times. Models:

* ``beam_pairs`` (paper, default): i and j lie in the two beams of one mutually interfering
  beam pair of :attr:`Network.interfering_pairs`.
* ``main_lobe``: BS(i) ≠ BS(j) and i lies in the sector of the beam serving j, or j in the
  sector of the beam serving i.
* ``sinr``: the mean-path-loss SINR at i or at j drops by more than ``threshold_db``
  (default 3 dB) when the other is served by its own BS at the same time. The drop at i is
  ``10·log10(1 + I/N)`` with ``I = p·G·L̄(D)`` from the other node's BS (G = Gm inside its
  active beam sector, Gs outside) and ``L̄`` the LoS-averaged path gain. Pairs served by the
  same BS are never conflicts (that BS splits its power; there is no inter-beam interference).

Pairs are returned as an ``[P, 2]`` integer array of 1-based visit-node indices with
``i < j``, sorted.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .channel import ChannelParams, main_lobe_gain, mean_path_loss
from .errors import NamedFieldError
from .network import Network
from .radio_maps import RadioMap

__all__ = ["CONFLICT_MODELS", "conflict_pairs", "count_pairs", "ConflictError"]

CONFLICT_MODELS = ("beam_pairs", "main_lobe", "sinr")


class ConflictError(NamedFieldError):
    """An invalid conflict specification: ``field`` names the part (``model``, ``threshold_db``),
    ``reason`` what is wrong (``conflicts field 'model': …``)."""

    label = "conflicts"


def _as_pairs(mask: np.ndarray) -> np.ndarray:
    i, j = np.nonzero(np.triu(mask, k=1))
    return np.stack([i + 1, j + 1], axis=1).astype(np.int64).reshape(-1, 2)


def conflict_pairs(
    network: Network,
    xy: ArrayLike,
    model: str = "beam_pairs",
    *,
    threshold_db: float = 3.0,
    channel: ChannelParams | None = None,
    radio_map: RadioMap | None = None,
) -> np.ndarray:
    """Conflict pairs of visit nodes at ``xy`` (``[n, 2]``, metres) under a conflict model
    (``sinr``: with a ``radio_map`` its path gains replace the LoS-averaged ``L̄``).

    Returns:
        ``[P, 2]`` int, 1-based node indices, ``i < j``, in lexicographic order.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float)).reshape(-1, 2)
    n = len(xy)
    if n == 0:
        return np.zeros((0, 2), dtype=np.int64)
    bs, beam = network.serve(xy)
    if model == "beam_pairs":
        code = network.beam_code(bs, beam)
        return _as_pairs(network.pair_table[code[:, None], code[None, :]])
    beam_from = network.beams_seen_from_all(xy)  # [n, B]
    # in_sector[i, j]: node i lies in the sector of the beam serving node j
    in_sector = beam_from[:, bs] == beam[None, :]
    other_bs = bs[:, None] != bs[None, :]
    if model == "main_lobe":
        return _as_pairs(other_bs & (in_sector | in_sector.T))
    if model == "sinr":
        params = channel or ChannelParams()
        if not np.isfinite(threshold_db) or threshold_db < 0:
            raise ConflictError("threshold_db", f"must be a non-negative number of dB, got {threshold_db!r}")
        gm = main_lobe_gain(network.beams, params.side_gain)
        dist = np.linalg.norm(xy[:, None, :] - network.bs_xy[None, :, :], axis=-1)
        if radio_map is not None:
            lbar = radio_map.gain(xy, network).T  # [n, B]
        elif params.model is None:
            lbar = mean_path_loss(dist, params)
        else:  # a plug-in model: LoS-averaged median path gain
            p_los, g_los, g_nlos = params.model.mean_gains(network.bs_xy, xy)
            lbar = (p_los * g_los + (1.0 - p_los) * g_nlos).T
        gain = np.where(in_sector, gm, params.side_gain)  # [n, n] at i from j's beam
        interference = params.power_w * gain * lbar[:, bs]  # [n, n] at i when j is served
        drop_db = 10.0 * np.log10(1.0 + interference / params.noise_w)
        hit = (drop_db > threshold_db) & other_bs
        return _as_pairs(hit | hit.T)
    raise ConflictError("model", f"unknown model {model!r}; use one of {CONFLICT_MODELS}")


def count_pairs(network: Network, xy: ArrayLike, **kwargs: Any) -> dict[str, int]:
    """How many conflict pairs each model yields for these nodes: ``{model: count}``."""
    return {m: int(len(conflict_pairs(network, xy, m, **kwargs))) for m in CONFLICT_MODELS}
