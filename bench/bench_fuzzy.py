"""Benchmark planar_ctrl.fuzzy against scikit-fuzzy (and pyfuzzylite if installed).

Usage::

    python bench/bench_fuzzy.py           # full: 1000 comparison points per engine
    python bench/bench_fuzzy.py --quick   # 100 comparison points, shorter timing

For the paper's Table 1 and Table 2 systems it builds the same membership
functions and rules in each library (scikit-fuzzy on its usual 201-point
universes), then prints per engine: microseconds per scalar evaluation, the
ratio of that time to ours, and the max absolute difference from our output
over the seeded random points.  All engines run side by side in this process.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

try:  # the installed package (with its compiled loop); else this checkout's source
    import planar_ctrl  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from planar_ctrl.fuzzy import FuzzySystem, table1_system, table2_system

SEED = 20240611


def best_time(fn: Callable[[], Any], calls: int, repeat: int) -> float:
    """Best-of-``repeat`` seconds per call of ``fn`` (``calls`` calls per repetition)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def points(system: FuzzySystem, n: int, seed: int = SEED) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(*v.universe, n) for v in system.inputs])


def skfuzzy_engine(system: FuzzySystem, n_universe: int = 201) -> Callable[[float, float], float]:
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    def make(var: Any, cls: Any) -> Any:
        lo, hi = var.universe
        v = cls(np.linspace(lo, hi, n_universe), var.name)
        for t in var.terms:
            f = fuzz.trimf if t.mf.shape == "triangle" else fuzz.trapmf
            v[t.name] = f(v.universe, list(t.mf.params))
        return v

    e, de = (make(v, ctrl.Antecedent) for v in system.inputs)
    out = make(system.output, ctrl.Consequent)
    out.defuzzify_method = "centroid"
    rules = [ctrl.Rule(e[r.antecedent[0]] & de[r.antecedent[1]], out[r.consequent])
             for r in system.rules]
    # Library defaults (cache=True); the timing feeds distinct inputs, so no call is a cache hit.
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    name_e, name_de, name_out = e.label, de.label, out.label

    def compute(x: float, y: float) -> float:
        sim.input[name_e] = x
        sim.input[name_de] = y
        sim.compute()
        return float(sim.output[name_out])

    return compute


def fuzzylite_engine(system: FuzzySystem) -> Callable[[float, float], float]:
    import fuzzylite as fl

    def terms(var: Any) -> list[Any]:
        return [fl.Triangle(t.name, *t.mf.params) if t.mf.shape == "triangle"
                else fl.Trapezoid(t.name, *t.mf.params) for t in var.terms]

    ins = [fl.InputVariable(name=v.name, minimum=v.universe[0], maximum=v.universe[1],
                            terms=terms(v)) for v in system.inputs]
    o = system.output
    outv = fl.OutputVariable(name=o.name, minimum=o.universe[0], maximum=o.universe[1],
                             aggregation=fl.Maximum(), defuzzifier=fl.Centroid(),
                             terms=terms(o))
    rules = [fl.Rule.create(f"if {ins[0].name} is {r.antecedent[0]} and {ins[1].name} is "
                            f"{r.antecedent[1]} then {o.name} is {r.consequent}")
             for r in system.rules]
    engine = fl.Engine(name="bench", input_variables=ins, output_variables=[outv],
                       rule_blocks=[fl.RuleBlock(conjunction=fl.Minimum(),
                                                 implication=fl.Minimum(),
                                                 activation=fl.General(), rules=rules)])
    iv0, iv1 = engine.input_variables

    def compute(x: float, y: float) -> float:
        iv0.value = x
        iv1.value = y
        engine.process()
        return float(np.asarray(outv.value).reshape(-1)[0])

    return compute


def bench_system(
    label: str, system: FuzzySystem, n_cmp: int, quick: bool, extra_skfuzzy: int = 0
) -> float:
    pts = points(system, n_cmp)
    xs = [(float(a), float(b)) for a, b in pts]
    ours = np.array([system.evaluate(x, y) for x, y in xs])
    ev = system.evaluate
    it = iter(xs * 1000)
    t_ours = best_time(lambda: ev(*next(it)), calls=min(len(xs) * 1000, 20000), repeat=5)
    big = points(system, 200_000 if not quick else 50_000)
    t_many = best_time(lambda: system.evaluate_many(big[:, 0], big[:, 1]), 1, 3) / len(big)
    many_diff = float(np.abs(system.evaluate_many(pts[:, 0], pts[:, 1]) - ours).max())

    rows = [("planar_ctrl scalar", t_ours, 0.0),
            ("planar_ctrl evaluate_many", t_many, many_diff)]
    engines: list[tuple[str, Callable[[], Callable[[float, float], float]]]] = [
        ("scikit-fuzzy 201-pt", lambda: skfuzzy_engine(system)),
        ("pyfuzzylite", lambda: fuzzylite_engine(system)),
    ]
    if extra_skfuzzy:
        # Universe whose grid holds every breakpoint: shows where the 201-pt difference comes from.
        engines.insert(1, (f"scikit-fuzzy {extra_skfuzzy}-pt",
                           lambda: skfuzzy_engine(system, extra_skfuzzy)))
    headline = float("nan")
    n_t = 40 if quick else 200
    fresh = [(float(a), float(b)) for a, b in points(system, 3 * n_t, SEED + 1)]
    for name, factory in engines:
        try:
            fn = factory()
        except ImportError as exc:
            print(f"  ({name} not available: {exc})")
            continue
        theirs = np.array([fn(x, y) for x, y in xs])
        it2 = iter(fresh)

        def call(fn: Callable[[float, float], float] = fn, it2: Any = it2) -> float:
            return fn(*next(it2))

        t = best_time(call, calls=n_t, repeat=3)
        rows.append((name, t, float(np.abs(theirs - ours).max())))
        if name == "scikit-fuzzy 201-pt":
            headline = t / t_ours
    print(f"\n{label}: {len(system.rules)} rules, {n_cmp} seeded random points")
    print(f"  {'engine':<28}{'us/eval':>12}{'ratio vs ours':>16}{'max |diff|':>14}")
    for name, t, diff in rows:
        print(f"  {name:<28}{t * 1e6:>12.3f}{t / t_ours:>16.1f}{diff:>14.3e}")
    return headline


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="100 comparison points")
    args = parser.parse_args(argv)
    n = 100 if args.quick else 1000
    import skfuzzy

    versions = [f"python {sys.version.split()[0]}", f"numpy {np.__version__}",
                f"scikit-fuzzy {skfuzzy.__version__}"]
    try:
        import fuzzylite

        versions.append(f"pyfuzzylite {fuzzylite.__version__}")
    except ImportError:
        pass
    print("versions: " + ", ".join(versions))
    h1 = bench_system("Table 1 (fuzzy PID)", table1_system(), n, args.quick)
    h2 = bench_system("Table 2 (fuzzy gain)", table2_system(), n, args.quick, extra_skfuzzy=301)
    print(f"\nheadline: scikit-fuzzy compute() / planar_ctrl evaluate() = {h1:,.0f}x (Table 1), "
          f"{h2:,.0f}x (Table 2)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
