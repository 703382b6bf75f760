"""Export and import of fuzzy systems: a JSON-able dict and MATLAB's ``.fis`` text.

The JSON form::

    {"inputs": [{"name": "e", "range": [lo, hi],
                 "terms": {"NB": {"shape": "trapezoid", "params": [a, b, c, d]}, ...}}, ...],
     "output": {same form},
     "rules": [{"if": ["NB", "NM"], "then": "NB"}, ...],
     "and": "min", "implication": "min", "aggregation": "max", "defuzzifier": "centroid"}

Numbers are written with ``repr`` precision so both formats round-trip
exactly.  Only what the engine implements is accepted on import: Mamdani,
AND = min, implication = min, aggregation = max, centroid, one output, rules
with weight 1, AND connective and no "don't care"/NOT terms.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from planar_ctrl.errors import FuzzyError
from planar_ctrl.fuzzy.engine import FuzzySystem, Rule
from planar_ctrl.fuzzy.membership import Term, Variable, make_mf

__all__ = ["from_fis", "from_json", "to_fis", "to_json"]

_OPERATORS = {"and": "min", "implication": "min", "aggregation": "max", "defuzzifier": "centroid"}
_FIS_SHAPE = {"triangle": "trimf", "trapezoid": "trapmf"}
_FIS_SYSTEM = {"Type": "mamdani", "AndMethod": "min", "OrMethod": "max", "ImpMethod": "min",
               "AggMethod": "max", "DefuzzMethod": "centroid"}


def _var_to_json(v: Variable) -> dict[str, Any]:
    return {
        "name": v.name,
        "range": [v.universe[0], v.universe[1]],
        "terms": {t.name: {"shape": t.mf.shape, "params": list(t.mf.params)} for t in v.terms},
    }


def to_json(system: FuzzySystem) -> dict[str, Any]:
    """The system as a plain dict of lists, strings and floats (``json.dumps``-able)."""
    return {
        "inputs": [_var_to_json(v) for v in system.inputs],
        "output": _var_to_json(system.output),
        "rules": [{"if": list(r.antecedent), "then": r.consequent} for r in system.rules],
        **_OPERATORS,
    }


def _get(d: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise FuzzyError(f"{where}: missing key {key!r}")
    if not isinstance(d[key], kind):
        raise FuzzyError(f"{where}.{key} has the wrong type: {d[key]!r}")
    return d[key]


def _var_from_json(d: Any, where: str) -> Variable:
    name = _get(d, "name", str, where)
    rng = _get(d, "range", list, where)
    if len(rng) != 2:
        raise FuzzyError(f"{where}.range must be [lo, hi], got {rng!r}")
    terms = []
    for tname, spec in _get(d, "terms", Mapping, where).items():
        tw = f"{where}.terms.{tname}"
        terms.append(Term(tname, make_mf(_get(spec, "shape", str, tw),
                                         _get(spec, "params", list, tw))))
    return Variable(name, (rng[0], rng[1]), tuple(terms))


def from_json(data: Mapping[str, Any]) -> FuzzySystem:
    """Rebuild a system from :func:`to_json` output; FuzzyError on any malformed part.

    The operator keys may be omitted; they default to the only values supported.
    """
    if not isinstance(data, Mapping):
        raise FuzzyError(f"a fuzzy system JSON must be an object, got {type(data).__name__}")
    for key, want in _OPERATORS.items():
        got = data.get(key, want)
        if got != want:
            raise FuzzyError(f"unsupported {key}={got!r}: this engine implements only {want!r}")
    inputs = tuple(_var_from_json(v, f"inputs[{i}]")
                   for i, v in enumerate(_get(data, "inputs", list, "system")))
    output = _var_from_json(_get(data, "output", Mapping, "system"), "output")
    rules = []
    for i, r in enumerate(_get(data, "rules", list, "system")):
        ant = _get(r, "if", list, f"rules[{i}]")
        rules.append(Rule(tuple(ant), _get(r, "then", str, f"rules[{i}]")))
    return FuzzySystem(inputs, output, tuple(rules))


def _num(x: float) -> str:
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


def _fis_var(section: str, v: Variable) -> list[str]:
    lines = [f"[{section}]", f"Name='{v.name}'",
             f"Range=[{_num(v.universe[0])} {_num(v.universe[1])}]", f"NumMFs={len(v.terms)}"]
    for n, t in enumerate(v.terms, 1):
        params = " ".join(_num(p) for p in t.mf.params)
        lines.append(f"MF{n}='{t.name}':'{_FIS_SHAPE[t.mf.shape]}',[{params}]")
    return [*lines, ""]


def to_fis(system: FuzzySystem, *, name: str = "planar_ctrl") -> str:
    """MATLAB Fuzzy Logic Toolbox ``.fis`` text (Version 2.0, Mamdani) for the system."""
    if "'" in name or "\n" in name:
        raise FuzzyError(f"FIS system name must not contain quotes or newlines: {name!r}")
    lines = ["[System]", f"Name='{name}'", "Type='mamdani'", "Version=2.0",
             f"NumInputs={len(system.inputs)}", "NumOutputs=1", f"NumRules={len(system.rules)}",
             "AndMethod='min'", "OrMethod='max'", "ImpMethod='min'", "AggMethod='max'",
             "DefuzzMethod='centroid'", ""]
    for n, v in enumerate(system.inputs, 1):
        lines += _fis_var(f"Input{n}", v)
    lines += _fis_var("Output1", system.output)
    lines.append("[Rules]")
    for r in system.rules:
        ant = " ".join(str(v.index(t) + 1)
                       for v, t in zip(system.inputs, r.antecedent, strict=True))
        lines.append(f"{ant}, {system.output.index(r.consequent) + 1} (1) : 1")
    return "\n".join(lines) + "\n"


_MF_RE = re.compile(r"^'([^']*)'\s*:\s*'(\w+)'\s*,\s*\[([^\]]*)\]$")
_RULE_RE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(([^)]*)\)\s*:\s*(\d+)$")


def _fis_sections(text: str) -> dict[str, dict[str, str] | list[str]]:
    out: dict[str, dict[str, str] | list[str]] = {}
    cur: dict[str, str] | list[str] | None = None
    for ln, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        if line.startswith("[") and line.endswith("]"):
            cur = out[line[1:-1]] = [] if line == "[Rules]" else {}
        elif isinstance(cur, list):
            cur.append(line)
        elif isinstance(cur, dict) and "=" in line:
            key, val = line.split("=", 1)
            cur[key.strip()] = val.strip()
        else:
            raise FuzzyError(f"FIS line {ln}: cannot parse {raw!r}")
    return out


def _fis_get(sec: Any, key: str, where: str) -> str:
    if not isinstance(sec, dict) or key not in sec:
        raise FuzzyError(f"FIS [{where}] lacks {key}")
    return str(sec[key]).strip("'")


def _fis_floats(s: str, where: str) -> list[float]:
    try:
        return [float(p) for p in s.strip("[]").split()]
    except ValueError as exc:
        raise FuzzyError(f"FIS {where}: bad number list {s!r}") from exc


def _fis_var_from(sec: Any, where: str) -> Variable:
    rng = _fis_floats(_fis_get(sec, "Range", where), f"[{where}] Range")
    if len(rng) != 2:
        raise FuzzyError(f"FIS [{where}] Range must have 2 numbers, got {rng!r}")
    inv = {v: k for k, v in _FIS_SHAPE.items()}
    terms = []
    for n in range(1, int(_fis_get(sec, "NumMFs", where)) + 1):
        m = _MF_RE.match(str(sec.get(f"MF{n}", "")))
        if m is None or m.group(2) not in inv:
            raise FuzzyError(f"FIS [{where}] MF{n}: expected 'NAME':'trimf'|'trapmf',[...]")
        terms.append(Term(m.group(1), make_mf(inv[m.group(2)],
                                              _fis_floats(m.group(3), f"[{where}] MF{n}"))))
    return Variable(_fis_get(sec, "Name", where), (rng[0], rng[1]), tuple(terms))


def from_fis(text: str) -> FuzzySystem:
    """Parse ``.fis`` text (the subset :func:`to_fis` writes) back into a system."""
    secs = _fis_sections(text)
    system = secs.get("System")
    for key, want in _FIS_SYSTEM.items():
        if _fis_get(system, key, "System") != want:
            raise FuzzyError(f"FIS {key}={_fis_get(system, key, 'System')!r}: only {want!r} "
                             "is supported")
    if _fis_get(system, "NumOutputs", "System") != "1":
        raise FuzzyError("FIS: only one output is supported")
    n_in = int(_fis_get(system, "NumInputs", "System"))
    inputs = tuple(_fis_var_from(secs.get(f"Input{n}"), f"Input{n}") for n in range(1, n_in + 1))
    output = _fis_var_from(secs.get("Output1"), "Output1")
    rules = []
    for line in secs.get("Rules", []):
        m = _RULE_RE.match(str(line))
        ant = [int(t) for t in m.group(1).split()] if m else []
        cons = [int(t) for t in m.group(2).split()] if m else []
        if m is None or len(ant) != n_in or len(cons) != 1 or m.group(4) != "1" \
                or float(m.group(3)) != 1.0 or min(ant + cons) < 1:
            raise FuzzyError(f"FIS rule {line!r}: need '{n_in} indices, 1 index (1) : 1' "
                             "with indices >= 1 (weight 1, AND, no NOT/don't-care)")
        try:
            rules.append(Rule(tuple(v.terms[i - 1].name for v, i in zip(inputs, ant, strict=True)),
                              output.terms[cons[0] - 1].name))
        except IndexError as exc:
            raise FuzzyError(f"FIS rule {line!r}: membership index out of range") from exc
    if len(rules) != int(_fis_get(system, "NumRules", "System")):
        raise FuzzyError(f"FIS: NumRules={_fis_get(system, 'NumRules', 'System')} but "
                         f"{len(rules)} rule lines")
    return FuzzySystem(inputs, output, tuple(rules))
