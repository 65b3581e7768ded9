"""beamroute: interference-aware path planning for mobile robots in mmWave multi-cell networks.

The public API, re-exported explicitly. See the README for an example.
"""

from ._version import __version__
from .channel import ChannelParams, main_lobe_gain
from .conflicts import CONFLICT_MODELS, conflict_pairs, count_pairs
from .fleet import Robot
from .instance import DEFAULTS, Instance, InstanceError, InstanceWarning, generate
from .io import read_instance, write_instance
from .network import Network, NetworkError, from_positions, hex_grid, three_cell
from .operations import Schedule, replan
from .plan import Collision, Plan, Violation, collisions, validate
from .solvers import SolveError, solve
from .solvers.result import Result, Status

__all__ = [
    "ChannelParams",
    "main_lobe_gain",
    "CONFLICT_MODELS",
    "conflict_pairs",
    "count_pairs",
    "DEFAULTS",
    "Instance",
    "InstanceError",
    "Robot",
    "InstanceWarning",
    "generate",
    "read_instance",
    "write_instance",
    "Network",
    "NetworkError",
    "from_positions",
    "hex_grid",
    "three_cell",
    "Collision",
    "Plan",
    "Violation",
    "collisions",
    "validate",
    "SolveError",
    "solve",
    "replan",
    "Schedule",
    "Result",
    "Status",
    "__version__",
]
