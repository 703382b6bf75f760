"""A finished run's recording, its metadata and its summary, all built from its plan."""

from __future__ import annotations

from typing import Any

from ..arm.model import ArmModel
from ..controllers.base import Controller
from ..overrides import to_jsonable
from ..results.metrics import run_metrics
from ..results.recording import Recording, RecordingHeader
from ..sim import SimResult
from ..task.scenarios import Task
from .plan import RunPlan

__all__ = ["record", "scenario_metadata"]


def scenario_metadata(plan: RunPlan, arm: ArmModel, task: Task) -> dict[str, Any]:
    """The recording's ``scenario`` attribute: every parameter of the run, as JSON."""
    plane = arm.plane
    return {
        "name": plan.scenario,
        "controller": plan.controller_label,
        "controller_source": plan.controller,  # the registry name or class path it ran from
        "controller_config": to_jsonable(plan.controller_config),
        "task": to_jsonable(plan.task),
        "env": to_jsonable(plan.env),
        "environment": task.env.contact_surface(),
        "sim": to_jsonable(plan.sim),
        "duration": plan.duration,
        "events": task.events,
        "urdf_path": arm.source,
        "robot": plan.arm.robot,
        "payload": arm.payload,
        "gains": {"rule": plan.gain_rule, "auto": to_jsonable(dict(plan.auto_gains))},
        "placement": {"scale": plan.task_scale,
                      "rule": "scaled by reach" if plan.task_scale != 1.0 else "paper"},
        # Poses and forces are in the arm's plane coordinates: which world axes they are.
        "plane": {"axes": list(plane.axis_names()), "describe": plane.describe(),
                  **{k: v for k, v in zip(("x", "y", "normal"), plane.rotation.T.tolist(),
                                          strict=True)}},
        "overrides": dict(plan.given),
        "verdict": to_jsonable(plan.verdict),  # the thresholds the run was judged by
    }


def record(plan: RunPlan, arm: ArmModel, task: Task, result: SimResult,
           controller: Controller) -> Recording:
    """The recording of ``result`` with its metadata and summary metrics (``run --json``);
    ``controller`` (the class that ran) adds the metrics its class declares."""
    n = result.samples
    ref = task.reference
    force_ref = -ref.f_n[:n, None] * task.env.normals(ref.x[:n])  # (n, 2) [N]
    scenario = scenario_metadata(plan, arm, task)
    header = RecordingHeader(scenario, arm.urdf_text, arm.tip_frame, arm.payload, arm.gravity,
                             plan.sim.dt, plan.sim.integrator)
    rec = Recording.from_result(result, header, force_ref=force_ref)
    metrics = run_metrics(rec.data, arm, plan.scenario, task.events,
                          wall_seconds=result.wall_seconds, status=result.status,
                          signals=rec.signals, controller_config=scenario["controller_config"],
                          controller=type(controller), verdict=plan.verdict,
                          task_scale=plan.task_scale)
    # A task-space controller on a redundant arm leaves the joints free in the null space:
    # their errors against the IK reference are then no measure of the run.
    metrics["joint_errors_meaningful"] = controller.tracks_joints() or arm.nv <= 3
    metrics["backend"] = result.backend  # which plant produced the numbers (and the rtf)
    metrics["controller_path"] = result.controller_path  # kernel or per-step Python
    metrics.update(gains=plan.gain_rule, task_scale=plan.task_scale, payload=arm.payload)
    rec.metrics = metrics
    return rec
