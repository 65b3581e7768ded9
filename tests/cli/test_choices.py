"""The CLI's option enums list exactly the library's own names, so they cannot drift apart."""

from beamroute.channel import INTERFERENCE_MODES
from beamroute.cli.common import ConflictModel, Interference, ObjectiveKind, Scenario, Scheme
from beamroute.conflicts import CONFLICT_MODELS
from beamroute.experiments.config import SCENARIOS
from beamroute.objective import OBJECTIVES
from beamroute.solvers.registry import SCHEMES


def test_cli_choices_are_the_library_names():
    assert tuple(m.value for m in Scheme) == SCHEMES
    assert tuple(m.value for m in Scenario) == SCENARIOS
    assert tuple(m.value for m in ObjectiveKind) == OBJECTIVES
    assert tuple(m.value for m in ConflictModel) == (*CONFLICT_MODELS, "none")  # none: no conflict pairs
    assert tuple(m.value for m in Interference) == INTERFERENCE_MODES
