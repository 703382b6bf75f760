"""What a run leaves: HDF5 recordings (``recording``) and the metrics read from them
(``metrics``).  Built on ``arm`` and ``sim``.
"""

from __future__ import annotations

__all__: list[str] = []
