"""Names and limits the command line shows, importable without any heavy stack.

``planar-ctrl --help`` builds every sub-command's parser, and a parser needs its
choices (scenario names, integrators, ...) and the numbers its help quotes.  The
modules that own them import Pinocchio, pandas or meshcat, which would cost
seconds before argparse prints a line; so they live here, with nothing but the
standard library, and the owners import them from this module (one definition).

The exception is :data:`SCENARIO_NAMES`: the scenarios themselves are built in
:mod:`planar_ctrl.task.scenarios` (a dict of specs that needs numpy and the tasks), so
the names are written here a second time and ``tests/test_choices.py`` checks
that both lists agree.
"""

from __future__ import annotations

__all__ = [
    "BACKENDS",
    "DEFAULT_CONTROLLER",
    "ELBOWS",
    "INTEGRATORS",
    "QUICK_OVERRIDES",
    "REPLAY_MAX_RUNS",
    "REPLAY_SPEEDS",
    "SCENARIO_NAMES",
    "SWEEP_MAX_RUNS",
]

#: ``sorted(planar_ctrl.task.scenarios.SCENARIOS)`` (a drift guard in the tests keeps it so).
SCENARIO_NAMES: tuple[str, ...] = ("circle", "free", "wall")
#: The controller a run uses when none is named (``planar_ctrl.runs.run.DEFAULT_CONTROLLER``).
DEFAULT_CONTROLLER = "proposed"
#: Integrators of :class:`planar_ctrl.sim.SimConfig`.
INTEGRATORS: tuple[str, ...] = ("rk4", "euler")
#: ``auto``: the compiled plant where it is built and applies, else the Python plant.
BACKENDS: tuple[str, ...] = ("auto", "python", "native")
#: Branches of the geometric inverse kinematics (:mod:`planar_ctrl.arm.kinematics`).
ELBOWS: tuple[str, ...] = ("up", "down")
#: ``reproduce --quick`` durations [s]: long enough for contact, short enough for CI.
QUICK_OVERRIDES: dict[str, dict[str, float]] = {
    "wall": {"scenario.t_approach": 1.0, "scenario.t_wall": 1.0},
    "circle": {"scenario.t_approach": 1.0, "scenario.t_circle": 2.0},
}
#: Most recordings one replay scene compares (the frame rate is measured up to this,
#: bench/).
REPLAY_MAX_RUNS = 8
#: Slowest and fastest replay speed: the page's keyframe times stay finite and its
#: frame count bounded for any recording.
REPLAY_SPEEDS = (1e-3, 1e3)
#: Largest sweep run without asking (``max_runs``): about an hour of full wall runs on
#: two cores.
SWEEP_MAX_RUNS = 10_000
