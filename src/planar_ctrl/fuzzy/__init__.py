"""Fuzzy inference engine: membership functions, exact Mamdani inference, the paper's tables.

No fuzzy library is used at run time.  Typical use::

    from planar_ctrl.fuzzy import table1_system
    fis = table1_system()
    u = fis.evaluate(e, de)            # scalar, for the control loop
    U = fis.evaluate_many(E, DE)       # arrays, same numbers
"""

from __future__ import annotations

from planar_ctrl.fuzzy.engine import FuzzySystem, Rule
from planar_ctrl.fuzzy.export import from_fis, from_json, to_fis, to_json
from planar_ctrl.fuzzy.membership import (
    MembershipFunction,
    Shape,
    Term,
    Trapezoid,
    Triangle,
    Variable,
    clipped_union_centroid,
    make_mf,
)
from planar_ctrl.fuzzy.tables import (
    TABLE1,
    TABLE1_TERMS,
    TABLE2,
    TABLE2_INPUT_TERMS,
    TABLE2_OUTPUT_TERMS,
    rules_from_table,
    table1_system,
    table2_system,
    uniform_partition,
)

__all__ = [
    "TABLE1",
    "TABLE1_TERMS",
    "TABLE2",
    "TABLE2_INPUT_TERMS",
    "TABLE2_OUTPUT_TERMS",
    "FuzzySystem",
    "MembershipFunction",
    "Rule",
    "Shape",
    "Term",
    "Trapezoid",
    "Triangle",
    "Variable",
    "clipped_union_centroid",
    "from_fis",
    "from_json",
    "make_mf",
    "rules_from_table",
    "table1_system",
    "table2_system",
    "to_fis",
    "to_json",
    "uniform_partition",
]
