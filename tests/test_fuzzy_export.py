"""JSON and MATLAB .fis export/import of fuzzy systems."""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from planar_ctrl.errors import FuzzyError
from planar_ctrl.fuzzy import (
    TABLE1,
    TABLE1_TERMS,
    FuzzySystem,
    from_fis,
    from_json,
    table1_system,
    table2_system,
    to_fis,
    to_json,
)

SYSTEMS = [table1_system(), table2_system()]
IDS = ["table1", "table2"]


def test_to_json_exact_form() -> None:
    """to_json has exactly the documented keys, shapes and operator strings."""
    d = to_json(table1_system())
    assert list(d) == ["inputs", "output", "rules", "and", "implication", "aggregation",
                       "defuzzifier"]
    assert (d["and"], d["implication"], d["aggregation"], d["defuzzifier"]) == (
        "min", "min", "max", "centroid")
    e = d["inputs"][0]
    assert set(e) == {"name", "range", "terms"} and e["name"] == "e" and e["range"] == [-1.0, 1.0]
    assert list(e["terms"]) == list(TABLE1_TERMS)
    assert e["terms"]["NB"] == {"shape": "trapezoid", "params": [-1.0, -1.0, -0.75, -0.5]}
    assert e["terms"]["ZE"] == {"shape": "triangle", "params": [-0.25, 0.0, 0.25]}
    assert d["output"]["name"] == "u"
    assert len(d["rules"]) == 49
    assert d["rules"][0] == {"if": ["NB", "NB"], "then": TABLE1[0][0]}
    assert d["rules"][6] == {"if": ["NB", "PB"], "then": "ZE"}


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_json_round_trip(system: FuzzySystem) -> None:
    """to_json -> json text -> from_json rebuilds an equal system with identical outputs."""
    back = from_json(json.loads(json.dumps(to_json(system))))
    assert back == system
    rng = np.random.default_rng(5)
    E, DE = rng.uniform(-1, 1, (2, 200))
    assert_array_equal(back.evaluate_many(E, DE), system.evaluate_many(E, DE))


def _broken(path: tuple[Any, ...], value: Any, delete: bool = False) -> dict[str, Any]:
    d = copy.deepcopy(to_json(table1_system()))
    node = d
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    ("data", "match"),
    [(_broken(("and",), "prod"), r"unsupported and='prod': this engine implements only 'min'"),
     (_broken(("defuzzifier",), "mom"), r"unsupported defuzzifier='mom'"),
     (_broken(("inputs",), None, delete=True), r"system: missing key 'inputs'"),
     (_broken(("inputs", 0, "range"), [0.0]), r"inputs\[0\]\.range must be \[lo, hi\]"),
     (_broken(("inputs", 1, "terms", "NB", "shape"), "gauss"), r"unknown membership shape"),
     (_broken(("output", "terms", "PB", "params"), [1, 0, 2, 3]), r"a=1\.0 > b=0\.0"),
     (_broken(("rules", 3, "then"), "XX"), r"rule #3: unknown term 'XX' for variable 'u'"),
     (_broken(("rules", 0), {"if": ["NB", "NB"]}), r"rules\[0\]: missing key 'then'"),
     (_broken(("output", "name"), 7), r"output\.name has the wrong type"),
     ([1, 2], r"must be an object, got list")],
)
def test_from_json_rejects_malformed(data: Any, match: str) -> None:
    """from_json raises FuzzyError naming the offending key or value."""
    with pytest.raises(FuzzyError, match=match):
        from_json(data)


def parse_fis(text: str) -> dict[str, dict[str, str] | list[str]]:
    """Minimal independent .fis reader for the test: sections of key=value lines."""
    out: dict[str, dict[str, str] | list[str]] = {}
    cur: dict[str, str] | list[str] = {}
    for line in text.splitlines():
        if m := re.fullmatch(r"\[(\w+)\]", line):
            cur = out[m.group(1)] = [] if m.group(1) == "Rules" else {}
        elif line and isinstance(cur, list):
            cur.append(line)
        elif line and isinstance(cur, dict):
            k, v = line.split("=", 1)
            cur[k] = v
    return out


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_to_fis_parses_back(system: FuzzySystem) -> None:
    """The .fis text has MATLAB's [System] keys, per-variable ranges/MFs and rule lines."""
    text = to_fis(system, name="demo")
    secs = parse_fis(text)
    sys_ = secs["System"]
    assert isinstance(sys_, dict)
    assert sys_ == {"Name": "'demo'", "Type": "'mamdani'", "Version": "2.0", "NumInputs": "2",
                    "NumOutputs": "1", "NumRules": str(len(system.rules)), "AndMethod": "'min'",
                    "OrMethod": "'max'", "ImpMethod": "'min'", "AggMethod": "'max'",
                    "DefuzzMethod": "'centroid'"}
    for sec, var in (("Input1", system.inputs[0]), ("Input2", system.inputs[1]),
                     ("Output1", system.output)):
        s = secs[sec]
        assert isinstance(s, dict)
        assert s["Name"] == f"'{var.name}'"
        assert [float(v) for v in s["Range"].strip("[]").split()] == list(var.universe)
        assert s["NumMFs"] == str(len(var.terms))
        for n, t in enumerate(var.terms, 1):
            m = re.fullmatch(r"'(\w+)':'(trimf|trapmf)',\[([^\]]+)\]", s[f"MF{n}"])
            assert m is not None
            assert m.group(1) == t.name
            assert m.group(2) == {"triangle": "trimf", "trapezoid": "trapmf"}[t.mf.shape]
            assert tuple(float(v) for v in m.group(3).split()) == t.mf.params
    rules = secs["Rules"]
    assert isinstance(rules, list) and len(rules) == len(system.rules)
    for line, r in zip(rules, system.rules, strict=True):
        i, j = (v.index(t) + 1 for v, t in zip(system.inputs, r.antecedent, strict=True))
        assert line == f"{i} {j}, {system.output.index(r.consequent) + 1} (1) : 1"


def test_to_fis_first_rule_line() -> None:
    """Table 1's first rule (NB, NB -> NB) is written as MATLAB's '1 1, 1 (1) : 1'."""
    assert "[Rules]\n1 1, 1 (1) : 1\n" in to_fis(table1_system())


@pytest.mark.parametrize("system", SYSTEMS, ids=IDS)
def test_fis_round_trip(system: FuzzySystem) -> None:
    """from_fis(to_fis(s)) rebuilds an equal system (numbers written at full precision)."""
    assert from_fis(to_fis(system)) == system


def _fis_with(old: str, new: str) -> str:
    text = to_fis(table1_system())
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("text", "match"),
    [(_fis_with("Type='mamdani'", "Type='sugeno'"), r"Type='sugeno': only 'mamdani'"),
     (_fis_with("AggMethod='max'", "AggMethod='sum'"), r"AggMethod='sum'"),
     (_fis_with("1 1, 1 (1) : 1", "1 1, 1 (1) : 2"), r"FIS rule '1 1, 1 \(1\) : 2'"),
     (_fis_with("1 1, 1 (1) : 1", "1 1, 1 (0.5) : 1"), r"weight 1"),
     (_fis_with("1 1, 1 (1) : 1", "0 1, 1 (1) : 1"), r"indices >= 1"),
     (_fis_with("1 1, 1 (1) : 1", "9 1, 1 (1) : 1"), r"index out of range"),
     (_fis_with("NumRules=49", "NumRules=50"), r"NumRules=50 but 49 rule lines"),
     (_fis_with("MF2='NM':'trimf'", "MF2='NM':'gaussmf'"), r"\[Input1\] MF2: expected"),
     (_fis_with("Range=[-1 1]", "Range=[-1 x]"), r"bad number list"),
     (_fis_with("NumOutputs=1", "NumOutputs=2"), r"only one output"),
     (_fis_with("[System]", "garbage line\n[System]"), r"line 1: cannot parse")],
)
def test_from_fis_rejects_unsupported(text: str, match: str) -> None:
    """from_fis raises FuzzyError for anything the engine does not implement or cannot read."""
    with pytest.raises(FuzzyError, match=match):
        from_fis(text)


def test_to_fis_rejects_quoted_name() -> None:
    """A system name containing a quote cannot be written to .fis."""
    with pytest.raises(FuzzyError, match="must not contain quotes"):
        to_fis(table1_system(), name="it's")
