"""Interrupts that wait for native code to return.

A KeyboardInterrupt raised while Mitsuba or Dr.Jit is running Python code
-- importing and initialising their extensions, calling slsim's plugins
while tracing a kernel, loading a scene -- can abort the process, or come
back as an ordinary error that a fallback then swallows (a variant that
"failed" to load). The command line's SIGINT and SIGTERM handlers call
:func:`request`: outside a :func:`native_section` it raises
KeyboardInterrupt at once; inside one the request is kept and raised as
soon as the outermost section ends. A section that ends in an error keeps
the request for the next; and so that no request is lost when no section
follows, every commit of outputs (:mod:`slsim.products.atomic`) calls
:func:`check` first, and the command line exits 130 for a request still
kept when its command returns. Everything after that is the usual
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


def check() -> None:
    """Raise a request kept by a section that ended in an error (outside
    any section); a no-op otherwise. Called before outputs are committed."""
    global _pending
    if _pending and _depth == 0:
        _pending = False
        raise KeyboardInterrupt


def pending() -> bool:
    """Whether a request is kept, not yet raised."""
    return _pending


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
