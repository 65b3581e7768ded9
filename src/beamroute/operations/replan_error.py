"""The error of a re-plan that cannot be made (``docs/operations.md``)."""

from __future__ import annotations

from ..errors import BeamrouteError, ErrorKind

__all__ = ["ReplanError", "EmptyBatteryError"]


class ReplanError(BeamrouteError, ValueError):
    """A re-plan that cannot be made: bad input (``bad_input``: a time after the shift, a plan
    that does not keep its frozen prefixes; kind ``bad_input``) or no plan (every robot down, the
    engine found none; kind ``no_plan``)."""

    default_kind = ErrorKind.NO_PLAN

    def __init__(self, message: str, bad_input: bool = False, *, field: str | None = None) -> None:
        self.bad_input = bad_input
        super().__init__(message, field=field, kind=ErrorKind.BAD_INPUT if bad_input else None)


class EmptyBatteryError(ReplanError):
    """No plan: robot ``robot`` (0-based) has an empty battery where it resumes (only realised
    driving in the shift simulator puts one there), ``energy_wh`` left."""

    def __init__(self, message: str, robot: int, energy_wh: float) -> None:
        self.robot, self.energy_wh = robot, energy_wh
        super().__init__(message)
