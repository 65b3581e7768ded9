"""``python -m beamroute`` runs the command line."""

from .cli import run

run()
