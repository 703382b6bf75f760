"""Figures of one recording: the analogues of the paper's Figs. 5-17.

Everything is drawn from the recording alone (datasets, controller signals and
scenario metadata), so ``planar-ctrl report`` redraws them for any run.  Every
recording gets the same set of files (:func:`figure_keys`); a title carries the
paper's figure number, as "Fig. N analogue" when the task and controller are
the paper's, else as "cf. the paper's Fig. N".  Matplotlib is used through its
object API on the Agg canvas: no pyplot state, no display needed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..errors import RecordingError, mathtext_safe
from ..results.recording import Recording
from ._common import ACTUAL, DESIRED, ERROR, find_signal, mark_events, save_figure, thin

__all__ = ["LAST_WINDOW", "FigureFile", "PaperRef", "figure_keys", "paper_reference",
           "render_figures"]

#: Length of Fig. 14's window, before the stop instant [s].
LAST_WINDOW = 10.0


class PaperRef(NamedTuple):
    """A figure of the paper a plot corresponds to."""

    number: int
    exact: bool  # same task and controller as the paper's figure


class FigureFile(NamedTuple):
    """One written figure."""

    key: str
    path: Path
    title: str
    paper: PaperRef | None
    note: str | None  # why the figure holds no data, if it does not


def paper_reference(kind: str, scenario: str, controller: str, joint: int = 0) -> PaperRef | None:
    """The paper's figure for plot ``kind`` (joint numbers from 1), or ``None``."""
    wall_p = scenario == "wall" and controller == "proposed"
    if kind == "joint":
        if scenario == "wall" and controller == "nn-pid" and joint == 1:
            return PaperRef(5, True)
        return PaperRef(5 + joint, wall_p) if 1 <= joint <= 3 else None
    if kind == "tau_f":
        return PaperRef(9 + joint, wall_p) if 1 <= joint <= 3 else None
    fixed = {"tau": (13, wall_p), "force_normal": (14, wall_p),
             "force_x": (16, scenario == "circle" and controller == "proposed"),
             "force_y": (17, scenario == "circle" and controller == "proposed")}
    if kind == "path":
        circle = scenario == "circle"
        return PaperRef(15 if circle else 9,
                        controller == "proposed" and scenario in ("wall", "circle"))
    if kind in fixed:
        return PaperRef(*fixed[kind])
    return None


def figure_keys(nv: int) -> list[str]:
    """File stems every recording with ``nv`` joints gets, in the paper's order."""
    joints = [f"joint{i}" for i in range(1, nv + 1)]
    tau_f = [f"tau_f_joint{i}" for i in range(1, nv + 1)]
    return [*joints, "path", *tau_f, "tau", "force_normal", "force_x", "force_y"]


class _Ctx(NamedTuple):
    data: Mapping[str, np.ndarray]
    signals: Mapping[str, np.ndarray]
    scenario: str
    controller: str
    events: Mapping[str, float]
    status: str
    surface: Mapping[str, Any]


def _title(ref: PaperRef | None, text: str, ctx: _Ctx) -> str:
    if ref is not None and ref.exact:
        return f"Fig. {ref.number} analogue: {text} ({ctx.controller})"
    base = f"{text[0].upper()}{text[1:]} ({ctx.controller}, {ctx.scenario} task"
    return base + (f"; cf. the paper's Fig. {ref.number})" if ref is not None else ")")


def _two_panels(fig: Figure) -> tuple[Axes, Axes]:
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (3, 1.3)})
    return top, bottom


def _draw_joint(fig: Figure, ctx: _Ctx, j: int) -> str | None:
    d = ctx.data
    t = d["t"]
    top, bottom = _two_panels(fig)
    top.plot(*thin(t, d["q_ref"][:, j]), label="desired $q_{ref}$", **DESIRED)
    top.plot(*thin(t, d["q"][:, j]), label="actual $q$", **ACTUAL)
    top.set_ylabel(f"joint {j + 1} angle [rad]")
    top.legend(loc="best", fontsize=8)
    # Log scale: the start errors (~0.1 rad) would hide Table 3's ~1e-4 rad.
    err = np.abs(d["q_ref"][:, j] - d["q"][:, j])
    bottom.semilogy(*thin(t, np.maximum(err, 1e-9)), **ERROR)
    bottom.set_ylabel("|error| [rad]")
    bottom.set_xlabel("time t [s]")
    for ax in (top, bottom):
        mark_events(ax, ctx.events, t)
    return None


def _draw_path(fig: Figure, ctx: _Ctx) -> str | None:
    d = ctx.data
    t = d["t"]
    top, bottom = fig.subplots(2, 1, gridspec_kw={"height_ratios": (3, 1.2)})
    step = max(1, t.shape[0] // 4000)  # the path is smooth: striding loses nothing visible
    top.plot(d["x_ref"][::step, 0], d["x_ref"][::step, 1], label="desired path", **DESIRED)
    top.plot(d["x"][::step, 0], d["x"][::step, 1], label="actual path", **ACTUAL)
    top.plot(*d["x_ref"][0, :2], "o", color="black", markersize=4, label="home")
    draw_surface = _SURFACE.get(str(ctx.surface.get("kind")))
    if draw_surface is not None:
        draw_surface(top, ctx.surface)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", fontsize=8)
    err = np.hypot(*(d["x_ref"][:, :2] - d["x"][:, :2]).T) * 1e3
    bottom.semilogy(*thin(t, np.maximum(err, 1e-6)), **ERROR)
    bottom.set_xlabel("time t [s]")
    bottom.set_ylabel("|tip error| [mm]")
    mark_events(bottom, ctx.events, t)
    return None


def _wall(ax: Axes, s: Mapping[str, Any]) -> None:
    ax.axvline(float(s["x_e"]), color="tab:brown", linewidth=2.0, alpha=0.6,
               label=f"wall x_e = {float(s['x_e']):g} m")


def _bore(ax: Axes, s: Mapping[str, Any]) -> None:
    ax.add_patch(Circle((float(s["center_x"]), float(s["center_y"])), float(s["radius"]),
                        fill=False, color="tab:brown", linewidth=2.0, alpha=0.6,
                        label=f"bore surface R = {float(s['radius']):g} m"))


_SURFACE: dict[str, Callable[[Axes, Mapping[str, Any]], None]] = {"wall": _wall, "bore": _bore}


def _draw_tau_f(fig: Figure, ctx: _Ctx, j: int) -> str | None:
    key = find_signal(ctx.signals, "tau_f")
    if key is None:
        ax = fig.subplots()
        ax.set_axis_off()
        note = (f"controller {ctx.controller!r} records no tau_f signal: it has no "
                "impedance-force part, so there is no torque of the force alone to plot")
        ax.text(0.5, 0.5, note.replace(": ", ":\n", 1), ha="center", va="center", wrap=True,
                transform=ax.transAxes, fontsize=10)
        return note
    t = ctx.data["t"]
    ax = fig.subplots()
    ax.plot(*thin(t, np.asarray(ctx.signals[key])[:, j]), label=f"$\\tau_f$ ({key})",
            **ACTUAL)
    # -J^T f is the torque that exactly balances the measured contact force.
    ax.plot(*thin(t, -ctx.data["tau_ext"][:, j]),
            label="$-J^T f$ (balances the measured force)", **DESIRED)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"joint {j + 1} torque [N m]")
    ax.legend(loc="best", fontsize=8)
    mark_events(ax, ctx.events, t)
    return None


def _draw_tau(fig: Figure, ctx: _Ctx) -> str | None:
    t = ctx.data["t"]
    tau = ctx.data["tau"]
    axes: list[Axes] = list(fig.subplots(tau.shape[1], 1, sharex=True, squeeze=False)[:, 0])
    for j, ax in enumerate(axes):
        ax.plot(*thin(t, tau[:, j]), color=f"C{j}", linewidth=1.0, label=f"$\\tau_{j + 1}$")
        ax.set_ylabel(f"joint {j + 1} [N m]")
        ax.legend(loc="upper right", fontsize=8)
        mark_events(ax, ctx.events, t)
    axes[-1].set_xlabel("time t [s]")
    return None


def _window(ctx: _Ctx) -> np.ndarray:
    t = ctx.data["t"]
    stop = min(float(ctx.events.get("stop", t[-1])), float(t[-1]))
    return (t >= stop - LAST_WINDOW - 1e-12) & (t <= stop + 1e-12)


def _draw_force_normal(fig: Figure, ctx: _Ctx) -> str | None:
    d = ctx.data
    w = _window(ctx)
    t = d["t"][w]
    top, bottom = _two_panels(fig)
    top.plot(*thin(t, d["f_n_ref"][w]), label="desired $F^d$", **DESIRED)
    top.plot(*thin(t, d["f_n"][w]), label="applied $f$", **ACTUAL)
    top.set_ylabel("normal force [N]")
    top.legend(loc="best", fontsize=8)
    bottom.plot(*thin(t, d["f_n_ref"][w] - d["f_n"][w]), **ERROR)
    bottom.set_ylabel("$F^d - f$ [N]")
    bottom.set_xlabel("time t [s]")
    for ax in (top, bottom):
        mark_events(ax, ctx.events, t)
    return None


def _draw_force_axis(fig: Figure, ctx: _Ctx, c: int) -> str | None:
    d = ctx.data
    t = d["t"]
    name = "xy"[c]
    # Recorded forces act on the tip; the paper plots what the tip exerts.
    desired, actual = -d["force_ref"][:, c], -d["force"][:, c]
    top, bottom = _two_panels(fig)
    top.plot(*thin(t, desired), label=f"desired $F^d_{name}$", **DESIRED)
    top.plot(*thin(t, actual), label=f"actual $f_{name}$", **ACTUAL)
    top.set_ylabel(f"force the tip exerts, {name} [N]")
    top.legend(loc="best", fontsize=8)
    bottom.plot(*thin(t, desired - actual), **ERROR)
    bottom.set_ylabel("error [N]")
    bottom.set_xlabel("time t [s]")
    for ax in (top, bottom):
        mark_events(ax, ctx.events, t)
    return None


_TEXT = {"path": "Cartesian coordinates path", "tau": "total torques at joints",
         "force_normal": f"applied vs desired normal force, last {LAST_WINDOW:g} s",
         "force_x": "force in the horizontal x-direction",
         "force_y": "force in the vertical y-direction"}
_SIMPLE: dict[str, Callable[[Figure, _Ctx], str | None]] = {
    "path": _draw_path, "tau": _draw_tau, "force_normal": _draw_force_normal,
    "force_x": lambda f, c: _draw_force_axis(f, c, 0),
    "force_y": lambda f, c: _draw_force_axis(f, c, 1)}


def _draw(key: str, ctx: _Ctx) -> tuple[Figure, str, PaperRef | None, str | None]:
    if key.startswith("tau_f_joint") or key.startswith("joint"):
        j = int(key.rsplit("joint", 1)[1]) - 1
        kind = "tau_f" if key.startswith("tau_f") else "joint"
        text = (f"link {j + 1} trajectory" if kind == "joint"
                else f"torque at joint {j + 1} from the impedance force only")
        ref = paper_reference(kind, ctx.scenario, ctx.controller, j + 1)
        fig = Figure(figsize=(7.0, 4.8), layout="constrained")
        note = _draw_joint(fig, ctx, j) if kind == "joint" else _draw_tau_f(fig, ctx, j)
    else:
        ref = paper_reference(key, ctx.scenario, ctx.controller)
        text = _TEXT[key]
        if key == "path" and ctx.scenario == "circle":
            text = "Cartesian coordinates of circular path"
        fig = Figure(figsize=(7.0, 6.4 if key in ("path", "tau") else 4.8), layout="constrained")
        note = _SIMPLE[key](fig, ctx)
    title = _title(ref, text, ctx)
    if ctx.status != "completed":
        title += "\n[run stopped early: " + ctx.status.split(":")[0][:60] + "]"
    fig.suptitle(title, fontsize=10)
    return fig, title, ref, note


def render_figures(rec: Recording, out_dir: str | Path,
                   keys: list[str] | None = None) -> list[FigureFile]:
    """Draw the figures of ``rec`` into ``out_dir`` (created), one PNG per key.

    Raises:
        RecordingError: The recording has no rows, or a file cannot be written.
    """
    if rec.samples == 0:
        raise RecordingError(str(rec.path), "has no rows to plot")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(str(out), f"cannot create the figures folder: {err}") from err
    scen = rec.scenario
    surface = scen.get("environment")
    # The recording's names are shown literally: a `$` in one is not mathtext.
    ctx = _Ctx(rec.data, rec.signals, mathtext_safe(scen.get("name", "?")),
               mathtext_safe(scen.get("controller", "?")),
               {mathtext_safe(k): float(v) for k, v in (scen.get("events") or {}).items()},
               rec.status, surface if isinstance(surface, dict) else {})
    files = []
    for key in keys or figure_keys(rec.data["q"].shape[1]):
        fig, title, ref, note = _draw(key, ctx)
        files.append(FigureFile(key, save_figure(fig, out / f"{key}.png"), title, ref, note))
    return files
