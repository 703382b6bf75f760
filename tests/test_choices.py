"""Tests of planar_ctrl.choices: the CLI's light names agree with the modules that own them."""

from __future__ import annotations

from planar_ctrl import choices


def test_scenario_names_are_the_scenarios() -> None:
    """SCENARIO_NAMES is sorted(scenarios.SCENARIOS) (the drift guard of the second copy)."""
    from planar_ctrl.task.scenarios import SCENARIOS

    assert choices.SCENARIO_NAMES == tuple(sorted(SCENARIOS))


def test_owners_reexport_the_light_constants() -> None:
    """The heavy modules use the very objects of choices, not copies."""
    from planar_ctrl import sim as simulator
    from planar_ctrl.arm import kinematics
    from planar_ctrl.paper import reproduce
    from planar_ctrl.replay import runs as replay_runs
    from planar_ctrl.runs import run
    from planar_ctrl.sweep import grid

    assert simulator.BACKENDS is choices.BACKENDS
    assert simulator.INTEGRATORS is choices.INTEGRATORS
    assert kinematics.ELBOWS is choices.ELBOWS
    assert run.DEFAULT_CONTROLLER == choices.DEFAULT_CONTROLLER
    assert reproduce.QUICK_OVERRIDES is choices.QUICK_OVERRIDES
    assert replay_runs.MAX_RUNS == choices.REPLAY_MAX_RUNS
    assert grid.MAX_RUNS == choices.SWEEP_MAX_RUNS


def test_default_controller_is_registered() -> None:
    """The default controller the help names is a registry name."""
    from planar_ctrl.controllers.registry import controller_names

    assert choices.DEFAULT_CONTROLLER in controller_names()


def test_quick_overrides_name_scenario_keys() -> None:
    """--quick shortens tasks that exist, through scenario.* keys."""
    assert set(choices.QUICK_OVERRIDES) <= set(choices.SCENARIO_NAMES)
    assert all(k.startswith("scenario.") for d in choices.QUICK_OVERRIDES.values() for k in d)
