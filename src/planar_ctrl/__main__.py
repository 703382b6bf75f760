"""``python -m planar_ctrl``: the planar-ctrl command line."""

from .cli import _entry

_entry()
