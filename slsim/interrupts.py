"""Interrupts that wait for native code to return.

A KeyboardInterrupt raised while Mitsuba or Dr.Jit is running Python code
-- importing and initialising their extensions, calling slsim's plugins
while tracing a kernel, loading a scene -- can abort the process, or come
back as an ordinary error that a fallback then swallows (a variant that
"failed" to load). The command line's SIGINT and SIGTERM handlers call
:func:`request`: outside a :func:`native_section` it raises
KeyboardInterrupt at once; inside one the request is kept and raised as
soon as the outermost section ends. Everything after that is the usual
interrupt: staged outputs removed, committed ones kept.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

_depth = 0
_pending = False


def request() -> None:
    """Interrupt now, or at the end of the native section under way."""
    global _pending
    if _depth > 0:
        _pending = True
        return
    raise KeyboardInterrupt


@contextlib.contextmanager
def native_section() -> Iterator[None]:
    """A stretch of Mitsuba / Dr.Jit work an interrupt must not cut."""
    global _depth, _pending
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
    if _depth == 0 and _pending:
        _pending = False
        raise KeyboardInterrupt
