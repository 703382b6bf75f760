"""Import meshcat once, quietly.

meshcat 0.3.2 imports ``zmq.eventloop.ioloop``, deprecated since pyzmq 17, so
every import of it prints a DeprecationWarning that is neither ours nor the
user's to fix.  This package never uses meshcat's ZeroMQ server.
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", category=DeprecationWarning,
                            message=r"zmq\.eventloop\.ioloop is deprecated")
    import meshcat

__all__ = ["meshcat"]
