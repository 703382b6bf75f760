"""Test the paper's claim that the circle's vertical error is larger "due to gravity".

    python sims/circle_gravity.py           # the 30 s circle, nine variants (~20 s)
    python sims/circle_gravity.py --quick   # a 3 s circle (CI)

Runs the circle task with ``proposed`` as reproduced, then with gravity off
(``sim.gravity_scale=0``), the payload off (``sim.payload=0``), both off, and the
elbow flipped (``scenario.elbow=down``); without the payload the paper's gains
diverge at 1 ms, so the payload variants are repeated at 0.5 ms.  For each it
prints Table 4's position errors at the start and stop instants (x, y) and splits
the tip error along the circle into its radial and tangential parts (RMS over the
circle segment).  At the
start and stop point (2, 0) the vertical y is the tangent: if the y error stays the
larger one without gravity, the cause is the tangential lag, not gravity.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence

import numpy as np

from planar_ctrl import RunSpec, run
from planar_ctrl.results.metrics import row_at

VARIANTS: tuple[tuple[str, dict[str, str]], ...] = (
    ("as reproduced", {}),
    ("gravity off", {"sim.gravity_scale": "0"}),
    ("payload off", {"sim.payload": "0"}),
    ("gravity and payload off", {"sim.gravity_scale": "0", "sim.payload": "0"}),
    ("elbow down", {"scenario.elbow": "down"}),
    # Without the payload the light last link leaves the paper's K_D past the held-torque
    # bound at 1 ms (dt M^-1 K_D = 2.24 > 2): those variants run at 0.5 ms, beside the
    # reproduced one at 0.5 ms.
    ("as reproduced, dt 0.5 ms", {"sim.dt": "0.0005"}),
    ("gravity off, dt 0.5 ms", {"sim.gravity_scale": "0", "sim.dt": "0.0005"}),
    ("payload off, dt 0.5 ms", {"sim.payload": "0", "sim.dt": "0.0005"}),
    ("both off, dt 0.5 ms", {"sim.gravity_scale": "0", "sim.payload": "0",
                             "sim.dt": "0.0005"}),
)
QUICK = {"scenario.t_approach": "1", "scenario.t_circle": "2"}


def split_errors(data: Mapping[str, np.ndarray], events: Mapping[str, float],
                 center: Sequence[float]) -> dict[str, float]:
    """Table 4's x/y errors at start and stop, and RMS radial/tangential/x/y errors [m]."""
    t = data["t"]
    e = data["x_ref"][:, :2] - data["x"][:, :2]  # (N, 2)
    d = data["x_ref"][:, :2] - np.asarray(center)[None, :]
    radial = d / np.linalg.norm(d, axis=1, keepdims=True)  # outward unit normal (N, 2)
    tangent = np.column_stack((-radial[:, 1], radial[:, 0]))  # counter-clockwise
    k0, k1 = row_at(t, events["start"]), row_at(t, events["stop"])
    seg = slice(k0, k1 + 1)
    e_r = np.einsum("ij,ij->i", e, radial)[seg]
    e_t = np.einsum("ij,ij->i", e, tangent)[seg]

    def rms(v: np.ndarray) -> float:
        return float(np.sqrt(np.mean(v * v)))

    return {"x_start": float(e[k0, 0]), "y_start": float(e[k0, 1]),
            "x_stop": float(e[k1, 0]), "y_stop": float(e[k1, 1]),
            "rms_x": rms(e[seg, 0]), "rms_y": rms(e[seg, 1]),
            "rms_radial": rms(e_r), "rms_tangential": rms(e_t)}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the variants and print one table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 3 s circle (CI)")
    args = parser.parse_args(argv)
    print("circle / proposed; errors desired - actual [mm]; RMS over the circle segment")
    head = (f"{'variant':26s}{'x start':>9s}{'y start':>9s}{'x stop':>9s}{'y stop':>9s}"
            f"{'RMS x':>9s}{'RMS y':>9s}{'RMS rad':>9s}{'RMS tan':>9s}")
    print(head)
    for label, keys in VARIANTS:
        spec = RunSpec(scenario="circle", overrides={**(QUICK if args.quick else {}), **keys})
        outcome = run(spec)
        if outcome.error is not None:
            print(f"{label:26s} did not complete: {outcome.error}")
            continue
        scen = outcome.recording.scenario
        r = split_errors(outcome.recording.data, scen["events"], scen["task"]["center"])
        print(f"{label:26s}" + "".join(f"{1e3 * r[k]:9.3f}" for k in (
            "x_start", "y_start", "x_stop", "y_stop", "rms_x", "rms_y", "rms_radial",
            "rms_tangential")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
