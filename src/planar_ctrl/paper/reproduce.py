"""Everything section 4 of the paper reports, in one go (``planar-ctrl reproduce``).

Runs every registry controller on the wall and the circle tasks (the paper's
runs are ``proposed`` on both, and ``nn-pid`` alone on the wall for the Fig. 5
ablation; the others are the baselines), then writes under ``out``:

* ``runs/<task>-<controller>.h5``: the recordings;
* ``figures/<task>-<controller>/*.png``: Figs. 5-17 analogues of the paper's runs
  (of every run with ``all_figures``), and ``figures/compare/*.png``;
* ``tables.md`` and ``tables.json``: Tables 3 and 4 (paper vs ours), the
  ablation, and the comparison of all controllers on both tasks.

A Markdown document with ``<!-- BEGIN GENERATED: tables -->`` /
``<!-- END GENERATED: tables -->`` markers gets the tables rewritten in place:
``doc`` if given, else ``<out>.md`` when it exists and has the markers
(``--out docs/reproduction`` rewrites ``docs/reproduction.md``).
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from tqdm import tqdm

from ..choices import QUICK_OVERRIDES  # there for the CLI's parser (no heavy import)
from ..controllers.nn_pid import NNPIDConfig
from ..controllers.registry import controller_class, controller_names
from ..errors import ConfigError, RecordingExistsError
from ..figures.compare import ablation_figure, controllers_figure
from ..figures.plots import render_figures
from ..figures.summary import TASKS, build_tables, render_markdown
from ..results.recording import Recording
from ..runs.output import make_folder
from ..runs.run import RunSpec, run

__all__ = [
    "ABLATION_VARIANTS",
    "PAPER_RUNS",
    "QUICK_OVERRIDES",
    "TASKS",
    "ReproduceConfig",
    "ReproduceResult",
    "RunItem",
    "RunRecord",
    "check_doc",
    "default_doc",
    "plan",
    "reproduce",
    "update_doc",
]

#: Fig. 5 ablation under the other reading of eq. 9's gains: no integral action
#: (section 4 gives only "the PD gains"); (label, controller, file tag, overrides).
#: Then the ADALINE's own ablation: the PID frozen at o_max x the base gains, no learning
#: (what the default training signal settles into), and the two other training-signal
#: readings of nn-pid alone (docs/paper-notes.md, eq. 12-14).
_FROZEN = {"nn-pid.learn": "false",
           "nn-pid.o_init": ",".join(f"{v:g}" for v in NNPIDConfig().o_max)}
ABLATION_VARIANTS: tuple[tuple[str, str, str, dict[str, str]], ...] = (
    ("nn-pid (K_I = 0)", "nn-pid", "ki0", {"nn-pid.ki": "0,0,0"}),
    ("proposed (K_I = 0)", "proposed", "ki0", {"nn-pid.ki": "0,0,0"}),
    ("nn-pid (frozen at o_max)", "nn-pid", "frozen", _FROZEN),
    ("proposed (frozen at o_max)", "proposed", "frozen", _FROZEN),
    ("nn-pid (learning = magnitude)", "nn-pid", "magnitude", {"nn-pid.learning": "magnitude"}),
    ("nn-pid (learning = target)", "nn-pid", "target", {"nn-pid.learning": "target"}),
)
#: The runs the paper shows figures of.
PAPER_RUNS: tuple[tuple[str, str], ...] = (("wall", "proposed"), ("circle", "proposed"),
                                           ("wall", "nn-pid"))
_MARK = "<!-- {} GENERATED: {} -->"


@dataclass(frozen=True)
class ReproduceConfig:
    """What :func:`reproduce` runs and where it writes.

    Attributes:
        out: Output folder (created).
        quick: Shortened tasks (:data:`QUICK_OVERRIDES`).
        force: Overwrite existing recordings.
        runs_dir: Recordings folder; default ``out/runs``.
        doc: Markdown file whose generated blocks to rewrite; default :func:`default_doc`.
        auto_doc: Look for the default doc when ``doc`` is ``None``.
        all_figures: Per-run figures of every run, not only :data:`PAPER_RUNS`.
        controllers: Registry names to run; default all of them.
        quiet: No progress bar.
    """

    out: Path = Path("reproduction")
    quick: bool = False
    force: bool = False
    runs_dir: Path | None = None
    doc: Path | None = None
    auto_doc: bool = True
    all_figures: bool = False
    controllers: tuple[str, ...] | None = None
    quiet: bool = False


class RunItem(NamedTuple):
    """One planned run: a registry controller on a task, possibly with overrides."""

    task: str
    label: str  # the controller's name, or a variant's ("nn-pid (K_I = 0)")
    controller: str
    overrides: dict[str, Any]
    stem: str  # file name stem

    @property
    def variant(self) -> bool:
        """True for an ablation variant (not a registry default)."""
        return bool(self.overrides)


class RunRecord(NamedTuple):
    """One run of the reproduction."""

    task: str
    label: str
    controller: str
    variant: bool
    path: Path | None
    status: str  # "completed", the divergence, or "error: ..." if it could not run
    metrics: dict[str, Any]


class ReproduceResult(NamedTuple):
    """What :func:`reproduce` wrote."""

    runs: list[RunRecord]
    tables: dict[str, Any]
    tables_md: Path
    tables_json: Path
    figures: list[Path]
    doc: Path | None

    @property
    def failed(self) -> list[RunRecord]:
        """Runs that could not run at all (a divergence is a result, not a failure)."""
        return [r for r in self.runs if r.status.startswith("error")]


def plan(controllers: tuple[str, ...] | None = None) -> list[RunItem]:
    """Every controller on both tasks (the paper's first), then the ablation variants.

    Raises:
        ConfigError: An unknown controller name.
    """
    names = list(controllers) if controllers is not None else controller_names()
    for name in names:
        controller_class(name)  # validates
    first = [n for n in ("proposed", "nn-pid") if n in names]
    order = first + [n for n in names if n not in first]
    items = [RunItem(task, name, name, {}, _stem(task, name)) for name in order
             for task in TASKS]
    items += [RunItem("wall", label, name, dict(over), _stem("wall", f"{name}-{tag}"))
              for label, name, tag, over in ABLATION_VARIANTS if name in names]
    return items


def _stem(task: str, name: str) -> str:
    return f"{task}-{re.sub(r'[^A-Za-z0-9_.-]+', '_', name)}"


def default_doc(out: Path) -> Path | None:
    """``<out>.md`` if it exists and holds the ``tables`` markers, else ``None``."""
    doc = out.parent / f"{out.name}.md"
    if doc.is_file() and _MARK.format("BEGIN", "tables") in doc.read_text():
        return doc
    return None


def check_doc(doc: Path, names: Iterable[str]) -> str:
    """``doc``'s text, checked before any work: readable, writable, and holding the
    BEGIN/END GENERATED markers of every block in ``names``.

    Raises:
        ConfigError: ``doc`` is missing, unreadable or not writable, or lacks a block's markers.
    """
    try:
        text = doc.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError("doc", str(doc), "a readable Markdown file", detail=str(err)) from err
    if not os.access(doc, os.W_OK):
        raise ConfigError("doc", str(doc), "a Markdown file this user can write")
    for name in names:
        begin, end = _MARK.format("BEGIN", name), _MARK.format("END", name)
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < i:
            raise ConfigError("doc", str(doc), f"a Markdown file with the markers {begin} ... "
                              f"{end}")
    return text


def update_doc(doc: Path, blocks: Mapping[str, str]) -> Path:
    """Replace the text between each block's BEGIN/END GENERATED markers in ``doc``.

    Raises:
        ConfigError: ``doc`` is missing or lacks a block's markers (:func:`check_doc`).
    """
    text = check_doc(doc, blocks)
    for name, body in blocks.items():
        begin, end = _MARK.format("BEGIN", name), _MARK.format("END", name)
        i, j = text.find(begin), text.find(end)
        text = text[:i + len(begin)] + "\n" + body.strip() + "\n" + text[j:]
    doc.write_text(text)
    return doc


def _run_one(item: RunItem, cfg: ReproduceConfig, path: Path, bar: tqdm,
             index: int) -> tuple[RunRecord, Recording | None]:
    def progress(k: int, n: int) -> None:
        # Absolute positions: summed float increments overshoot the total.
        bar.n = index + k / max(n, 1)
        bar.refresh()

    task, name = item.task, item.label
    overrides = {**(QUICK_OVERRIDES[task] if cfg.quick else {}), **item.overrides}
    spec = RunSpec(scenario=task, controller=item.controller, overrides=overrides)
    bar.set_description(f"{task}/{name}")
    row = (task, name, item.controller, item.variant)
    try:
        outcome = run(spec, out=path, force=cfg.force, progress=progress)
    except RecordingExistsError:
        raise
    except Exception as err:  # a broken controller is reported in the tables, not skipped
        bar.write(f"reproduce: {task}/{name} could not run: {type(err).__name__}: {err}",
                  file=sys.stderr)
        return RunRecord(*row, None, f"error: {type(err).__name__}: {err}", {}), None
    finally:
        bar.n = index + 1
        bar.refresh()
    status = outcome.metrics.get("status", "completed")
    return RunRecord(*row, outcome.path, status, outcome.metrics), outcome.recording


def _figures(cfg: ReproduceConfig, runs: list[RunRecord],
             recs: Mapping[tuple[str, str], Recording], fig_dir: Path) -> list[Path]:
    wanted = [(r.task, r.label) for r in runs] if cfg.all_figures else list(PAPER_RUNS)
    paths: list[Path] = []
    for key in wanted:
        if key in recs:
            files = render_figures(recs[key], fig_dir / _stem(*key))
            paths += [f.path for f in files]
    cmp_dir = fig_dir / "compare"
    cmp_dir.mkdir(parents=True, exist_ok=True)
    # Fig. 5's comparison under both K_I readings; the ADALINE's own variants are in the
    # tables (on one figure they hide each other).
    labels = ["nn-pid", "proposed"] + [label for label, *_ in ABLATION_VARIANTS[:2]]
    ablation = {label: recs[("wall", label)] for label in labels if ("wall", label) in recs}
    if ablation:
        paths.append(ablation_figure(ablation, cmp_dir / "ablation_joint_errors.png"))
    for task in TASKS:
        group = {r.label: recs[(r.task, r.label)] for r in runs
                 if r.task == task and not r.variant and (r.task, r.label) in recs}
        if group:
            for quantity in ("force", "tip_error"):
                paths.append(controllers_figure(group, task, quantity,
                                                cmp_dir / f"{task}_{quantity}.png"))
    return paths


def reproduce(cfg: ReproduceConfig) -> ReproduceResult:
    """Run :func:`plan`, then write figures, ``tables.md``/``tables.json`` and the doc.

    Raises:
        ConfigError: Unknown controller, or a ``doc`` without the markers.
        RecordingExistsError: A recording exists and ``force`` is off (before any run).
        RecordingError: An output folder cannot be created.
    """
    items = plan(cfg.controllers)
    runs_dir = cfg.runs_dir or cfg.out / "runs"
    doc = cfg.doc or (default_doc(cfg.out) if cfg.auto_doc else None)
    if doc is not None:
        check_doc(doc, ("tables",))  # before the runs, not after them
    paths = [runs_dir / f"{item.stem}.h5" for item in items]
    if not cfg.force:
        taken = [str(p) for p in paths if p.exists()]
        if taken:
            raise RecordingExistsError(f"{taken[0]} (and {len(taken) - 1} more)" if
                                       len(taken) > 1 else taken[0])
    make_folder(runs_dir)  # the one folder rule of every writer (runs.output)
    make_folder(cfg.out)
    runs: list[RunRecord] = []
    recs: dict[tuple[str, str], Recording] = {}
    start = time.perf_counter()
    fmt = "{desc:<28}{percentage:3.0f}%|{bar}| {n:.1f}/{total:.0f} runs [{elapsed}<{remaining}]"
    with tqdm(total=float(len(items)), file=sys.stderr, disable=cfg.quiet,
              bar_format=fmt) as bar:
        for index, item in enumerate(items):
            record, rec = _run_one(item, cfg, paths[index], bar, index)
            runs.append(record)
            if rec is not None:
                recs[(item.task, item.label)] = rec
    figures = _figures(cfg, runs, recs, cfg.out / "figures")
    tables = build_tables(runs, recs, QUICK_OVERRIDES if cfg.quick else None)
    tables["meta"]["seconds"] = round(time.perf_counter() - start, 1)
    md_path, json_path = cfg.out / "tables.md", cfg.out / "tables.json"
    md_path.write_text("# Reproduction of the paper's section 4\n\n" + render_markdown(tables))
    json_path.write_text(json.dumps(_jsonable(tables), indent=2) + "\n")
    if doc is not None:
        update_doc(doc, {"tables": render_markdown(tables, level=3)})
    return ReproduceResult(runs, tables, md_path, json_path, figures, doc)


def _jsonable(obj: Any) -> Any:
    # NaN/inf are not JSON; null says "not defined for this run".
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj
