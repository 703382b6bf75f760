"""The plant is not the model (issue 21): the controller keeps the nominal arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_plants import assert_same_run, needs_native

from planar_ctrl.arm.model import ArmModel
from planar_ctrl.errors import ConfigError, URDFError
from planar_ctrl.runs.plan import RunPlan
from planar_ctrl.runs.run import RunSpec, run
from planar_ctrl.runs.spec import valid_keys
from planar_ctrl.sim.realism import PlantConfig

ROOT = Path(__file__).resolve().parents[1]


def test_plant_keys_exist_and_default_off() -> None:
    """plant.* and friction.* are keys; their defaults leave the plant the model."""
    keys = valid_keys("wall", "pd")
    for key in ("plant.payload", "plant.mass_scale", "plant.inertia_scale", "plant.urdf",
                "plant.armature", "friction.viscous", "friction.coulomb", "friction.static",
                "friction.stribeck_v", "friction.model"):
        assert key in keys, key
    assert not PlantConfig().differs
    arm = ArmModel.from_urdf()
    assert PlantConfig().arm(arm) is arm


def test_default_run_records_no_plant_and_keeps_its_id() -> None:
    """A run of before records no ``plant`` entry, and its sweep values are unchanged."""
    out = run(RunSpec("wall", "pd", duration=0.2))
    assert "plant" not in out.recording.scenario
    assert "realism" not in out.metrics
    assert not any(k.startswith(("plant.", "friction.")) for k in out.plan.values())


@pytest.mark.parametrize("backend", ["python", pytest.param("native", marks=needs_native)])
def test_mass_scale_changes_the_run_and_is_recorded(backend: str) -> None:
    spec = dict(scenario="wall", controller="computed-torque", duration=1.0, backend=backend)
    base = run(RunSpec(**spec))  # type: ignore[arg-type]
    heavy = run(RunSpec(**spec, overrides={"plant.mass_scale": "1.1"}))  # type: ignore[arg-type]
    assert float(np.max(np.abs(base.result.q - heavy.result.q))) > 1e-6
    meta = heavy.recording.scenario["plant"]
    nominal, plant = meta["nominal_arm"]["mass"], meta["plant_arm"]["mass"]
    payload = heavy.recording.scenario["payload"]
    assert plant[:-1] == pytest.approx([1.1 * m for m in nominal[:-1]])
    assert plant[-1] == pytest.approx(1.1 * (nominal[-1] - payload) + payload)
    assert meta["config"]["mass_scale"] == 1.1
    assert any("mass_scale 1.1" in line for line in heavy.metrics["realism"])


def test_plant_payload_and_inertia_scale() -> None:
    arm = ArmModel.from_urdf(payload=0.1)
    other = PlantConfig(payload=0.5, inertia_scale=2.0).arm(arm)
    assert other is not arm and other.payload == 0.5
    for i in range(1, arm.model.njoints):
        assert other.model.inertias[i].mass >= arm.model.inertias[i].mass
    assert float(other.model.inertias[1].inertia[2, 2]) == pytest.approx(
        2.0 * float(arm.model.inertias[1].inertia[2, 2]))
    assert arm.model.inertias[3].mass == pytest.approx(other.model.inertias[3].mass - 0.4)


@needs_native
def test_plants_agree_with_model_error() -> None:
    """Both plants agree when the plant differs (the kernel keeps the nominal model)."""
    keys = {"plant.mass_scale": "1.1", "plant.inertia_scale": "1.3", "plant.payload": "0.3"}
    spec = dict(scenario="wall", controller="computed-torque", duration=2.0, overrides=keys)
    nat = run(RunSpec(**spec, backend="native")).result  # type: ignore[arg-type]
    py = run(RunSpec(**spec, backend="python")).result  # type: ignore[arg-type]
    assert nat.controller_path == "kernel"
    assert_same_run(nat, py)


def test_other_structure_is_refused() -> None:
    """plant.urdf with another joint structure is refused, naming the difference."""
    with pytest.raises(URDFError, match="2 joints"):
        run(RunSpec("wall", "pd", duration=0.1,
                    overrides={"plant.urdf": str(ROOT / "tests/data/planar_2r_xz.urdf")}))
    with pytest.raises(URDFError, match="joint"):
        run(RunSpec("wall", "pd", duration=0.1,
                    overrides={"plant.urdf": str(ROOT / "tests/data/planar_3r_other.urdf")}))


def test_same_structure_urdf_is_accepted(tmp_path: Path) -> None:
    text = ArmModel.from_urdf().urdf_text.replace('mass value="1', 'mass value="1.2', 1)
    path = tmp_path / "heavier.urdf"
    path.write_text(text)
    out = run(RunSpec("wall", "pd", duration=0.2, overrides={"plant.urdf": str(path)}))
    meta = out.recording.scenario["plant"]
    assert meta["plant_arm"]["source"] == str(path)
    assert meta["plant_arm"]["mass"] != meta["nominal_arm"]["mass"]


def test_bad_plant_values_are_named() -> None:
    for key, value in (("plant.mass_scale", "0"), ("plant.inertia_scale", "-1"),
                       ("plant.payload", "-0.1"), ("plant.armature", "-1")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            RunPlan.from_spec(RunSpec("wall", "pd", overrides={key: value}))
