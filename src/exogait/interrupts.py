"""SIGINT / SIGTERM as an exception, deferred inside critical sections.

The CLI installs :func:`install`; then Ctrl-C or SIGTERM raises
:class:`exogait.errors.Interrupted` in the main thread, except while a :func:`critical` block
runs (committing a generation's files, or the local pool forking its workers): there the
signal is remembered and raised when the block ends, so a commit is never half done and a
signal is not dropped inside the fork's after-fork hooks.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from exogait.errors import Interrupted

_depth = 0
_pending: int | None = None
_installed = False


def _handler(signum: int, _frame) -> None:
    global _pending
    if _depth > 0:
        _pending = signum
        return
    raise Interrupted(signum)


def install() -> None:
    """Route SIGINT and SIGTERM to :class:`Interrupted` (main thread only; idempotent)."""
    global _installed
    if _installed or threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    _installed = True


@contextmanager
def critical() -> Iterator[None]:
    """Defer SIGINT / SIGTERM until the block has finished (nestable)."""
    global _depth, _pending
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0 and _pending is not None:
            s, _pending = _pending, None
            raise Interrupted(s)
