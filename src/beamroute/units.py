"""Unit conversions: the only place in beamroute where decibels are converted.

Inside the code power is in watts, distance in metres and time in seconds; dB and dBm
appear only at the edges (parameters, reports).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

SPEED_OF_LIGHT_MPS = 299_792_458.0


def db_to_lin(db: ArrayLike) -> np.ndarray | float:
    """Convert a power ratio in dB to linear scale: ``10 ** (db / 10)``."""
    return np.power(10.0, np.asarray(db, dtype=float) / 10.0)


def lin_to_db(lin: ArrayLike) -> np.ndarray | float:
    """Convert a linear power ratio to dB: ``10 log10(lin)``."""
    return 10.0 * np.log10(np.asarray(lin, dtype=float))


def dbm_to_watt(dbm: ArrayLike) -> np.ndarray | float:
    """Convert a power in dBm to watts (20 dBm = 0.1 W)."""
    return np.power(10.0, (np.asarray(dbm, dtype=float) - 30.0) / 10.0)


def watt_to_dbm(watt: ArrayLike) -> np.ndarray | float:
    """Convert a power in watts to dBm."""
    return 10.0 * np.log10(np.asarray(watt, dtype=float)) + 30.0
