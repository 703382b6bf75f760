"""Keep distributed's shutdown and cancellation chatter off the user's terminal.

When a sweep ends, the local cluster closes its scheduler and its workers; a worker
whose heartbeat is in flight at that moment logs "Failed to communicate with
scheduler during heartbeat" at ERROR level with a traceback, although nothing
went wrong; and on Ctrl-C every run in flight is cancelled, which a worker logs as
"Async instruction ... ended with CancelledError" at WARNING.  A filter on the
worker's loggers drops exactly those records; any other error a worker logs still
shows.
"""

from __future__ import annotations

import logging
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["NOISE", "QuietShutdown", "QuietShutdownPlugin", "install"]

#: Messages that mean "the scheduler went first", logged by ``distributed.worker``.
NOISE: tuple[str, ...] = ("Failed to communicate with scheduler during heartbeat",
                          # a run cancelled by the sweep itself (Ctrl-C, SIGTERM, an error)
                          "ended with CancelledError")
_LOGGERS = ("distributed.worker", "distributed.nanny", "distributed.worker.state_machine")


class QuietShutdown(logging.Filter):
    """Drops the records of :data:`NOISE`."""

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        return not any(n in text for n in NOISE)


def install() -> None:
    """Add the filter to this process's worker loggers (once)."""
    for name in _LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, QuietShutdown) for f in logger.filters):
            logger.addFilter(QuietShutdown())


class QuietShutdownPlugin(WorkerPlugin):
    """Installs the filter on every worker, restarted ones included."""

    name = "planar-ctrl-quiet-shutdown"

    def setup(self, worker: Any) -> None:
        install()
