"""Tests of planar_ctrl.config: dotted keys over nested frozen dataclasses."""

from __future__ import annotations

import pytest

from planar_ctrl.config import apply_overrides, flatten, parse_assignments
from planar_ctrl.controllers.proposed import ProposedConfig
from planar_ctrl.errors import ConfigError
from planar_ctrl.run import RunSpec, valid_keys


def test_flatten_lists_nested_keys() -> None:
    """The proposed controller's keys are pid.* and fuzzy.*."""
    keys = flatten(ProposedConfig())
    assert "fuzzy.gain" in keys and "pid.kp" in keys and "pid.alpha" in keys


@pytest.mark.parametrize(
    ("key", "text", "expected"),
    [("fuzzy.gain", "40,30,20", (40.0, 30.0, 20.0)), ("pid.alpha", "0.01", 0.01),
     ("pid.learn", "false", False), ("pid.delays", "2", 2), ("fuzzy.structure",
                                                             "gain-updating", "gain-updating")],
)
def test_overrides_are_parsed_by_field_type(key: str, text: str, expected: object) -> None:
    """String values become the field's type and land in the nested config."""
    cfg = apply_overrides(ProposedConfig(), {key: text})
    assert flatten(cfg)[key] == expected


@pytest.mark.parametrize(
    ("overrides", "match"),
    [({"fuzzy.gian": "1"}, r"known key: fuzzy\.alpha"), ({"pid.alpha": "x"}, "a number"),
     ({"pid.alpha": "-1"}, "alpha"), ({"pid.learn": "maybe"}, "true or false"),
     ({"fuzzy.structure": "other"}, "pid-type")],
)
def test_bad_overrides_name_key_and_allowed(overrides: dict[str, str], match: str) -> None:
    """Unknown keys list the valid ones; bad values name the allowed ones."""
    with pytest.raises(ConfigError, match=match):
        apply_overrides(ProposedConfig(), overrides)


def test_run_spec_splits_keys_by_namespace() -> None:
    """Sim, scenario, env and controller keys are routed to their configs."""
    spec = RunSpec(controller="proposed", overrides={
        "dt": "0.0005", "scenario.t_wall": "5", "env.k_e": "2000", "fuzzy.gain": "1,2,3"})
    resolved, task, env, ctrl = spec.resolved()
    assert resolved.dt == 0.0005 and task.t_wall == 5.0 and env.k_e == 2000.0
    assert ctrl.fuzzy.gain == (1.0, 2.0, 3.0)


def test_valid_keys_cover_every_namespace() -> None:
    """valid_keys has sim, scenario, env and controller keys for the circle task."""
    keys = valid_keys("circle", "proposed")
    for key in ("payload", "integrator", "scenario.radius", "env.radius", "pid.kd", "fuzzy.beta"):
        assert key in keys


def test_parse_assignments_requires_key_value() -> None:
    """`--set` items without '=' are rejected."""
    assert parse_assignments(["a=1", "b.c=x,y"]) == {"a": "1", "b.c": "x,y"}
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_assignments(["novalue"])
