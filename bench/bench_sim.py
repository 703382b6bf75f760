"""Real-time factor of every registry controller on the wall task, next to MuJoCo.

Usage::

    python bench/bench_sim.py           # the paper's 20 s wall task (RK4, dt = 1 ms)
    python bench/bench_sim.py --quick   # the first 2 s of it
    python bench/bench_sim.py --repeat 3   # best of 3 for every row (less load noise)

RTF = simulated seconds per wall-clock second of the stepping loop
(``SimResult.rtf``: controller, contact and RK4 dynamics; no recording I/O).
Each controller runs with the default backend (``auto``: the compiled loop of
``planar_ctrl.native`` for proposed, nn-pid and fuzzy-pid, Python for the
others); those three also run on the Python loop, so the speed-up of the
compiled loop is measured side by side, in the same process.

MuJoCo (the ``bench`` extra) steps the same arm, built below from an MJCF
string that matches ``urdf/planar_3dof.urdf``: point masses at the distal link
ends (1, 1, 0.25 kg), the 0.1 kg tip payload, hinges about z, gravity
(0, -9.81, 0), RK4, dt = 1 ms, contacts off.  Its controller is a Python PD
loop with the paper's gains, K_P = (31, 45, 15), K_D = (60, 80, 25), on the
same joint reference, in this process.  Variants: free of the wall; with the
wall spring (k_e = 1 kN/m at x_e = 1.94 m) added as J^T f once per step (ours
evaluates it at every RK4 stage); and with MuJoCo's own gravity compensation
(``gravcomp``), the analogue of our ``pd-gravity``, which does reach the wall
(the plain PD arm sags and never touches it).  Before timing, M(q) and g(q) of
the two models are compared, and the trajectories of ours and MuJoCo's are
compared, so that "the same arm" is checked, not assumed.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np

try:  # the installed package (with its compiled loop); else this checkout's source
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from planar_ctrl.controllers.registry import controller_names
from planar_ctrl.run import RunSpec, load_arm, run
from planar_ctrl.scenarios import build_task

T = TypeVar("T", bound=tuple)
TARGET_RTF = 100.0
KP = np.array((31.0, 45.0, 15.0))  # [N m/rad]
KD = np.array((60.0, 80.0, 25.0))  # [N m s/rad]
K_E, X_E = 1000.0, 1.94  # wall stiffness [N/m] and position [m]
# A point mass has no rotational inertia; 1e-6 kg m^2 as in the URDF (MuJoCo needs > 0).
MJCF = """
<mujoco model="planar_3dof">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" gravity="0 -9.81 0">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1">
      <joint name="joint1" type="hinge" axis="0 0 1"/>
      <inertial pos="1 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
      <body name="link2" pos="1 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1"/>
        <inertial pos="1 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
        <body name="link3" pos="1 0 0">
          <joint name="joint3" type="hinge" axis="0 0 1"/>
          <inertial pos="0.25 0 0" mass="0.25" diaginertia="1e-6 1e-6 1e-6"/>
          <body name="payload" pos="0.25 0 0">
            <inertial pos="0 0 0" mass="0.1" diaginertia="1e-12 1e-12 1e-12"/>
            <site name="tip"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


class Row(NamedTuple):
    """One benchmark line."""

    name: str
    sim_seconds: float
    wall_seconds: float

    @property
    def rtf(self) -> float:
        return self.sim_seconds / self.wall_seconds


def check_model(mj: Any, model: Any) -> tuple[float, float]:
    """Max |M_mujoco - M_pinocchio| [kg m^2] and |g_mujoco - g_pinocchio| [N m] on seeded poses."""
    arm = load_arm(None)
    data = mj.MjData(model)
    rng = np.random.default_rng(7)
    dm = dg = 0.0
    for q in rng.uniform(-np.pi, np.pi, (20, 3)):
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mj.mj_forward(model, data)
        M = np.zeros((3, 3))
        mj.mj_fullM(model, data, M)  # MuJoCo >= 4 signature: (m, d, dst)
        dm = max(dm, float(np.abs(M - arm.mass_matrix(q)).max()))
        dg = max(dg, float(np.abs(data.qfrc_bias - arm.gravity_torque(q)).max()))
    return dm, dg


def mujoco_pd(mj: Any, model: Any, q_ref: np.ndarray, v_ref: np.ndarray,
              wall: bool) -> tuple[Row, np.ndarray, int]:
    """Step MuJoCo under a Python PD loop along the reference; the row, q (N, 3), contacts."""
    data = mj.MjData(model)
    data.qpos[:] = q_ref[0]
    data.qvel[:] = 0.0
    mj.mj_forward(model, data)
    site = model.site("tip").id
    jacp = np.zeros((3, 3))
    n = q_ref.shape[0]
    q_log = np.zeros((n, 3))
    touching = 0
    qpos, qvel, qfrc, xpos = data.qpos, data.qvel, data.qfrc_applied, data.site_xpos
    start = time.perf_counter()
    for k in range(n):
        q_log[k] = qpos
        tau = KP * (q_ref[k] - qpos) + KD * (v_ref[k] - qvel)
        if wall:
            d = xpos[site, 0] - X_E
            if d > 0.0:
                touching += 1
                mj.mj_jacSite(model, data, jacp, None, site)
                tau = tau - jacp[0] * (K_E * d)  # J^T f with f = (-k_e d, 0)
        qfrc[:] = tau
        mj.mj_step(model, data)
    wall_s = time.perf_counter() - start
    label = "MuJoCo + Python PD" + (", wall spring per step" if wall else ", free")
    if model.body_gravcomp.any():
        label = label.replace("PD", "PD + gravcomp")
    return Row(label, n * model.opt.timestep, wall_s), q_log, touching


def ours(name: str, duration: float | None, scenario: str = "wall",
         backend: str = "auto") -> tuple[Row, np.ndarray]:
    """Our simulator with a registry controller; the row and q (N, nv)."""
    out = run(RunSpec(scenario=scenario, controller=name, duration=duration, backend=backend))
    res = out.result
    dt = float(res.t[1] - res.t[0])
    status = "" if out.completed else " (diverged)"
    return (Row(f"planar-ctrl {name} [{res.backend} loop]{status}", res.steps * dt,
                res.wall_seconds), res.q)


def best(reps: int, fn: Callable[[], T]) -> T:
    """The result of ``fn`` with the shortest wall time (its first item is a :class:`Row`)."""
    results = [fn() for _ in range(reps)]
    return min(results, key=lambda r: r[0].wall_seconds)


def binding_floor(steps: int = 20000) -> float:
    """Seconds per step of only the Pinocchio calls one RK4 step with contact makes.

    Five ``computeFrameJacobian`` (one for the controller, one per stage), four
    tip-position reads and four ``aba``: no controller, no arithmetic, no logging.
    This is the floor of any Python loop over Pinocchio's bindings here.
    """
    import pinocchio as pin

    arm = load_arm(None)
    m, d, tip = arm.model, arm.data, arm.tip_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q, v, tau = np.array([0.58, -1.1, 0.52]), np.zeros(3), np.zeros(3)
    frames = d.oMf
    start = time.perf_counter()
    for _ in range(steps):
        pin.computeFrameJacobian(m, d, q, tip, lwa)
        for _stage in range(4):
            pin.computeFrameJacobian(m, d, q, tip, lwa)
            frames[tip].translation  # noqa: B018 - the read is what is timed
            pin.aba(m, d, q, v, tau)
    return (time.perf_counter() - start) / steps


def compiled_floor(calls: int) -> tuple[float, float] | None:
    """Microseconds per C++ ``aba`` and per tip Jacobian, timed inside the extension."""
    from planar_ctrl import native
    from planar_ctrl.native.spec import plant_spec

    if not native.available():
        return None
    plant = native.load().Plant(plant_spec(load_arm(None)))
    q, v, tau = np.array([0.58, -1.1, 0.52]), np.array([0.1, -0.2, 0.3]), np.zeros(3)
    best_t = min((plant.timing(q, v, tau, calls) for _ in range(3)), key=lambda d: d["aba_us"])
    return float(best_t["aba_us"]), float(best_t["jacobian_us"])


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its table; the exit code (0)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 s of the task instead of 20 s")
    parser.add_argument("--repeat", type=int, default=1,
                        help="best of N runs for every row, ours and MuJoCo's (default 1)")
    args = parser.parse_args(argv)
    reps = max(1, args.repeat)
    duration = 2.0 if args.quick else None
    import mujoco as mj

    model = mj.MjModel.from_xml_string(MJCF)
    dm, dg = check_model(mj, model)
    arm = load_arm(None)
    task = build_task("wall", arm, 1e-3, duration=duration)
    q_ref, v_ref = task.reference.q, task.reference.v
    rows: list[Row] = []
    python_rows: dict[str, Row] = {}
    for name in controller_names():
        row, q = best(reps, functools.partial(ours, name, duration))
        rows.append(row)
        if name == "pd":
            q_pd_wall = q
        if name == "pd-gravity":
            q_pdg_wall = q
        if "[native loop]" in row.name:  # the same run on the Python loop, for the ratio
            python_rows[name] = best(reps, functools.partial(ours, name, duration,
                                                             backend="python"))[0]
            rows.append(python_rows[name])
    mujoco_pd(mj, model, q_ref[:200], v_ref[:200], wall=False)  # warm-up, untimed
    mj_free, q_mj_free, _ = best(reps, lambda: mujoco_pd(mj, model, q_ref, v_ref, False))
    mj_wall, q_mj_wall, n_pd = best(reps, lambda: mujoco_pd(mj, model, q_ref, v_ref, True))
    grav = mj.MjModel.from_xml_string(MJCF.replace("<body ", '<body gravcomp="1" '))
    mj_grav, q_mj_grav, n_grav = best(reps, lambda: mujoco_pd(mj, grav, q_ref, v_ref, True))
    _, q_pd_free = ours("pd", duration, scenario="free")
    rows += [mj_free, mj_wall, mj_grav]

    print(f"Wall task, {rows[0].sim_seconds:.3f} simulated s, RK4, dt = 1 ms "
          f"(MuJoCo {mj.__version__}), best of {reps}\n")
    print(f"{'engine / controller':54s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>9s} "
          f"{'us/step':>8s}")
    for r in rows:
        steps = r.sim_seconds / 1e-3
        print(f"{r.name:54s} {r.sim_seconds:8.3f} {r.wall_seconds:9.3f} {r.rtf:9.1f} "
              f"{1e6 * r.wall_seconds / steps:8.1f}")
    print("\nSame arm? max |M_mj - M_pin| = "
          f"{dm:.2e} kg m^2, max |g_mj - g_pin| = {dg:.2e} N m (20 seeded poses)")
    print(f"  PD, free space: max |q_mj - q_ours| = {np.abs(q_mj_free - q_pd_free).max():.2e} "
          "rad (same ZOH torque, both RK4)")
    print(f"  PD, wall:       max |q_mj - q_ours| = {np.abs(q_mj_wall - q_pd_wall).max():.2e} "
          f"rad ({n_pd} steps in contact: the PD arm sags under gravity)")
    print(f"  PD + gravity compensation, wall: max |q_mj - q_ours| = "
          f"{np.abs(q_mj_grav - q_pdg_wall).max():.2e} rad ({n_grav} steps in contact; wall "
          "force per step vs per RK4 stage, G(q) per stage vs held)")
    proposed = next(r for r in rows if r.name.startswith("planar-ctrl proposed"))
    for name, py_row in python_rows.items():
        nat = next(r for r in rows if r.name.startswith(f"planar-ctrl {name} [native"))
        print(f"{name}: compiled loop {nat.rtf:.1f} vs Python loop {py_row.rtf:.1f}, "
              f"speed-up {nat.rtf / py_row.rtf:.1f}x")
    if not python_rows:
        print("(the compiled loop is not built: every row ran on the Python loop)")
    faster = (f"MuJoCo is {mj_wall.rtf / proposed.rtf:.1f}x faster" if mj_wall.rtf > proposed.rtf
              else f"ours is {proposed.rtf / mj_wall.rtf:.1f}x faster")
    print(f"\n{proposed.name} / MuJoCo PD (wall) RTF ratio: {proposed.rtf / mj_wall.rtf:.3f} "
          f"({faster}); vs MuJoCo PD (free): {proposed.rtf / mj_free.rtf:.3f}")
    floor = binding_floor(2000 if args.quick else 20000)
    print(f"Pinocchio-binding floor of one RK4 step with contact (5 Jacobians, 4 ABA, no "
          f"controller): {1e6 * floor:.1f} us/step, i.e. RTF <= {1e-3 / floor:.0f} for any "
          "Python loop over these bindings")
    cpp = compiled_floor(2000 if args.quick else 20000)
    if cpp is not None:
        aba_us, jac_us = cpp
        step = 4 * aba_us + 4 * jac_us
        print(f"Compiled (C++ Pinocchio) per call: aba {aba_us:.2f} us, computeFrameJacobian "
              f"{jac_us:.2f} us; one RK4 step with contact (4 ABA, 4 Jacobians) {step:.1f} us, "
              f"i.e. RTF <= {1e3 / step:.0f} for the compiled loop")
    if "[native loop]" in proposed.name:
        spread = sorted(ours("proposed", duration)[0].rtf for _ in range(10))
        print(f"{proposed.name} over 10 back-to-back runs: RTF min {spread[0]:.1f}, median "
              f"{(spread[4] + spread[5]) / 2:.1f}, max {spread[-1]:.1f} (load noise)")
    met = proposed.rtf >= TARGET_RTF
    print(f"target: RTF >= {TARGET_RTF:g} for proposed; measured {proposed.rtf:.1f}: "
          + ("MET" if met else f"NOT MET (a factor {TARGET_RTF / proposed.rtf:.1f} short)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
