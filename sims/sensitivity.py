"""How much do a run's metrics move when its start moves by round-off?

The closed loops here switch (contact on/off, the NN-PID's gain bounds and its
rule that stops pushing a saturated neuron), so a difference of 1e-13 rad can
grow to a visible one late in a run.  This script perturbs the initial joint
angles by ``--eps`` [rad] (seeded normal draws), reruns the task, and prints
the spread of the metrics next to the same run on the other plant (compiled or
Python).
A metric is only meaningful to the digits this spread leaves alone, and a
difference between the two plants is a round-off difference when it falls
inside the spread.

    python sims/sensitivity.py [--scenario circle] [--controller proposed] [--runs 8]
                               [--eps 1e-13] [--quick]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from planar_ctrl import PlanarCtrlError, RunPlan, RunSpec, build_task, load_arm, run
from planar_ctrl.cli._common import nonneg_float, nonneg_int, positive_int


def flat(metrics: Mapping[str, Any]) -> Iterator[tuple[str, float]]:
    """The Table 3/4 entries and the error summaries as (name, value) pairs."""
    items = [(f"{table}.{key}", val) for table in ("table3", "table4")
             for key, val in (metrics.get(table) or {}).items()]
    items += [(key, metrics.get(key))
              for key in ("max_abs_joint_error", "rms_force_error_contact", "max_abs_force_error")]
    for name, val in items:
        if val is None:  # e.g. no contact in a short run
            continue
        for i, x in enumerate(np.atleast_1d(val)):
            yield (f"{name}[{i}]" if np.ndim(val) else name), float(x)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the spread of the metrics; 0 (2: a bad argument, refused before any run)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="circle", choices=("wall", "circle"))
    parser.add_argument("--controller", default="proposed")
    parser.add_argument("--runs", type=positive_int, default=8, help="perturbed runs (default 8)")
    parser.add_argument("--eps", type=nonneg_float, default=1e-13,
                        help="perturbation scale [rad], finite, >= 0")
    parser.add_argument("--seed", type=nonneg_int, default=0)
    parser.add_argument("--quick", action="store_true", help="3 s of the task, 2 runs")
    args = parser.parse_args(argv)
    duration = 3.0 if args.quick else None
    runs = 2 if args.quick else max(2, args.runs)
    spec = RunSpec(scenario=args.scenario, controller=args.controller, duration=duration)
    try:
        RunPlan.from_spec(spec)  # an unknown controller: one line, before any run
    except PlanarCtrlError as err:
        print(f"sensitivity: error: {err}", file=sys.stderr)
        return 2
    _report(args, spec, runs, duration)
    return 0


def _report(args: argparse.Namespace, spec: RunSpec, runs: int, duration: float | None) -> None:
    arm = load_arm(None)
    q_start = build_task(args.scenario, arm, spec.dt, duration=duration).reference.q[0]
    base = run(spec)
    other_backend = "python" if base.result.backend == "native" else "native"
    try:
        other_run = run(RunSpec(**{**spec.__dict__, "backend": other_backend}))
    except ImportError:  # the compiled plant is not built: no second plant to compare
        other_run = None
    rng = np.random.default_rng(args.seed)
    moved = [run(spec, q0=q_start + args.eps * rng.standard_normal(arm.nq)) for _ in range(runs)]
    rows = {name: [v] for name, v in flat(base.metrics)}
    for outcome in moved:
        for name, v in flat(outcome.metrics):
            rows.setdefault(name, []).append(v)
    ref = dict(flat(other_run.metrics)) if other_run is not None else {}
    print(f"{args.scenario} / {args.controller}: {runs} runs with q0 moved by N(0, "
          f"{args.eps:g}) rad, on the {base.result.backend} plant; beside it the unperturbed "
          f"run on the {other_backend} plant\n")
    print(f"{'metric':38s} {'unperturbed':>12s} {'min':>12s} {'max':>12s} {'spread %':>9s} "
          f"{other_backend + ' plant':>12s} {'inside':>6s}")
    for name, vals in rows.items():
        lo, hi = min(vals), max(vals)
        spread = 100 * (hi - lo) / abs(vals[0]) if vals[0] else float("nan")
        o = ref.get(name)
        inside = "" if o is None else ("yes" if lo - 1e-12 <= o <= hi + 1e-12 else "no")
        print(f"{name:38s} {vals[0]:12.5g} {lo:12.5g} {hi:12.5g} {spread:9.3g} "
              f"{'' if o is None else f'{o:12.5g}':>12s} {inside:>6s}")
    t, q = base.result.t, base.result.q
    d_moved = max(float(np.abs(o.result.q - q).max()) for o in moved)
    dtau_moved = max(float(np.abs(o.result.tau - base.result.tau).max()) for o in moved)
    print(f"\nover {t[-1]:.3g} s, the {runs} moved starts: max |dq| = {d_moved:.2e} rad, "
          f"max |dtau| = {dtau_moved:.2e} N m")
    if other_run is not None:
        dq = np.abs(other_run.result.q - q).max(axis=1)  # (N,)
        dtau = float(np.abs(other_run.result.tau - base.result.tau).max())
        late = np.flatnonzero(dq > 1e-9)
        when = (f"first above 1e-9 rad at t = {t[late[0]]:.3f} s" if late.size
                else "never above 1e-9 rad")
        print(f"{other_backend} plant vs {base.result.backend} plant: max |dq| = {dq.max():.2e} "
              f"rad, max |dtau| = {dtau:.2e} N m, {when}")


if __name__ == "__main__":
    raise SystemExit(main())
