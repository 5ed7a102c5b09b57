"""Silence what third-party native code prints, and give its failures
slsim's own form.

OpenEXR's C++ core prints diagnostics straight to the process's file
descriptors (``Warning: Exception raised reading pixel data ...`` on
stdout) before it raises; Python-level redirection cannot catch them. So
:func:`quiet_native` points descriptors 1 and 2 at a scratch file for the
duration of a third-party call, and the user sees slsim's one line only.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
import tempfile
from typing import Iterator

#: strerror texts a native library puts into its messages, and their errno.
_KNOWN_ERRNOS = (errno.ENOSPC, errno.EIO, errno.EACCES, errno.EROFS, errno.ENOENT, errno.EDQUOT, errno.EFBIG,
                 errno.ENOTDIR, errno.EISDIR, errno.EPERM)


@contextlib.contextmanager
def quiet_native() -> Iterator[None]:
    """Descriptors 1 and 2 go to a scratch file inside the block (module
    doc); Python's own streams are flushed first, so nothing of slsim's
    is lost or reordered."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:
        yield
        return
    try:
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
    finally:
        for fd in saved:
            os.close(fd)


def as_os_error(exc: BaseException, path) -> OSError:
    """A native library's write failure (OpenEXR raises ``RuntimeError``
    whose text ends in the C library's strerror) as the ``OSError`` it
    is, so the command line reports it as a failed write: one line, exit 1."""
    if isinstance(exc, OSError):
        return exc
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    for code in _KNOWN_ERRNOS:
        if os.strerror(code) in text:
            return OSError(code, os.strerror(code), str(path))
    return OSError(errno.EIO, f"cannot write it ({text})", str(path))
