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
import threading
from typing import Iterator

#: strerror texts a native library puts into its messages, and their errno.
_KNOWN_ERRNOS = (errno.ENOSPC, errno.EIO, errno.EACCES, errno.EROFS, errno.ENOENT, errno.EDQUOT, errno.EFBIG,
                 errno.ENOTDIR, errno.EISDIR, errno.EPERM)


#: Descriptors 1 and 2 are the process's, shared by its threads (re-exposure
#: reads and writes EXR files on a pool): the first thread in redirects them,
#: the last one out restores them.
_lock = threading.Lock()
_users = 0
_saved: list[int] = []
_sink = None


@contextlib.contextmanager
def quiet_native() -> Iterator[None]:
    """Descriptors 1 and 2 go to a scratch file inside the block (module
    doc); Python's own streams are flushed first, so nothing of slsim's
    is lost or reordered. Safe across threads (see ``_users``)."""
    global _users, _sink
    with _lock:
        if _users == 0:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            try:
                _saved[:] = [os.dup(1), os.dup(2)]
                _sink = tempfile.TemporaryFile()
                os.dup2(_sink.fileno(), 1)
                os.dup2(_sink.fileno(), 2)
            except OSError:
                for fd in _saved:
                    os.close(fd)
                _saved.clear()
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
            if _users == 0 and _saved:
                os.dup2(_saved[0], 1)
                os.dup2(_saved[1], 2)
                for fd in _saved:
                    os.close(fd)
                _saved.clear()
                _sink.close()
                _sink = None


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
