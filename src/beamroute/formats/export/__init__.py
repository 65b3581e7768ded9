"""Plans out: VDA 5050 2.1.0 orders (:mod:`.vda5050`) and VRPLIB solution files
(:mod:`.vrplib_sol`), for ``beamroute export``."""

from .vda5050 import SERVE_ACTION, VDA5050_VERSION, vda5050_orders, write_vda5050
from .vrplib_sol import vrplib_solution_text, write_vrplib_solution

__all__ = [
    "vda5050_orders",
    "write_vda5050",
    "SERVE_ACTION",
    "VDA5050_VERSION",
    "vrplib_solution_text",
    "write_vrplib_solution",
]
