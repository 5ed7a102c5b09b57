"""Choose the Mitsuba variant once per process."""

from __future__ import annotations

import functools
import glob
import os
import platform
import subprocess
import sys
import warnings
from pathlib import Path

from slsim.interrupts import native_section

PREFERENCE = ("cuda_ad_spectral", "llvm_ad_spectral", "scalar_spectral")
_chosen: str | None = None
#: Seconds the one-pixel probe render may take (a cold JIT cache on a busy
#: machine takes a few seconds).
PROBE_TIMEOUT_S = 120


class RendererWarning(UserWarning):
    """The renderer fell back to a slower variant."""


class RendererUnavailable(RuntimeError):
    """No Mitsuba variant can render here (``str()`` says which were tried)."""


def _find_libllvm() -> str | None:
    """libLLVM 19 as installed by Debian's ``libllvm19`` package."""
    for pattern in ("/usr/lib/*/libLLVM.so.19*", "/usr/lib/llvm-19/lib/libLLVM*.so*", "/usr/lib/*/libLLVM-19.so*"):
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def _probe(variant: str) -> bool:
    """Render one pixel in a child process: a broken libLLVM aborts the
    process ("LLVM ERROR: Cannot select"), which must not take us down.
    A definite verdict (the child rendered, or it failed) is cached per
    Mitsuba version and libLLVM path; a probe that timed out (a loaded
    machine) or could not start is not cached, so the next run asks again."""
    import hashlib
    from pathlib import Path

    import mitsuba as mi

    key = hashlib.sha1(f"{mi.__version__}|{variant}|{os.environ.get('DRJIT_LIBLLVM_PATH')}".encode()).hexdigest()
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "slsim" / f"probe-{key[:16]}"
    if cache.exists():
        return cache.read_text() == "ok"
    ok = _probe_uncached(variant)
    if ok is None:
        return False
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text("ok" if ok else "fail")
    except OSError:
        pass
    return ok


def _probe_uncached(variant: str) -> bool | None:
    """True if the child rendered, False if it failed, None if it could not
    tell (timed out or did not start)."""
    code = ("import mitsuba as mi; mi.set_variant(%r); "
            "s = mi.load_dict({'type': 'scene', 'integrator': {'type': 'direct'}, "
            "'sensor': {'type': 'perspective', "
            "'film': {'type': 'specfilm', 'width': 1, 'height': 1, "
            "'band': {'type': 'irregular', 'wavelengths': '400,700', 'values': '1,1'}}}}); "
            "mi.render(s, spp=1)" % variant)
    try:
        return subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=PROBE_TIMEOUT_S,
                              env=os.environ.copy()).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return None


def ensure_variant(prefer: str | None = None) -> str:
    """Set and return the Mitsuba variant (idempotent within a process).

    ``prefer`` (or the ``SLSIM_VARIANT`` environment variable) forces one.
    An interrupt waits until the extensions are loaded (a KeyboardInterrupt
    inside their initialisation reads as a variant that failed).
    """
    if _chosen is not None:
        return _chosen
    with native_section():
        return _choose_variant(prefer)


def _choose_variant(prefer: str | None) -> str:
    global _chosen
    import mitsuba as mi

    if _chosen is not None:
        return _chosen
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        lib = _find_libllvm()
        if lib:
            os.environ["DRJIT_LIBLLVM_PATH"] = lib
    forced = prefer or os.environ.get("SLSIM_VARIANT")
    candidates = [forced] if forced else list(PREFERENCE)
    available = set(mi.variants())
    for v in candidates:
        if v not in available:
            continue
        if v.startswith("cuda") and not _has_cuda():
            continue
        if v.startswith("llvm") and not (forced or _probe(v)):
            continue
        try:
            mi.set_variant(v)
        except Exception:  # e.g. a CUDA driver the wheel cannot use
            continue
        _chosen = v
        if v.startswith("scalar") and not forced:
            warnings.warn("libLLVM 19 is missing or broken: rendering with scalar_spectral, about 4x slower "
                          "and single-threaded for Python plugins (install libllvm19)", RendererWarning,
                          stacklevel=2)
        return v
    raise RendererUnavailable(f"no usable Mitsuba variant among {', '.join(candidates)}"
                              + (" (set by SLSIM_VARIANT)" if forced else ""))


def _has_cuda() -> bool:
    return any(os.path.exists(p) for p in ("/dev/nvidia0", "/dev/nvidiactl"))


def versions() -> dict[str, str]:
    """Versions of slsim and of what renders with it, recorded in every
    ``scene.json`` and ``dataset.json``: ``git`` is the revision of the
    checkout slsim runs from (``+dirty`` when it has changes to tracked
    files; null when slsim is not run from a git checkout)."""
    import drjit
    import mitsuba
    import numpy

    import slsim

    return {"slsim": slsim.__version__, "git": git_revision(), "mitsuba": mitsuba.__version__,
            "drjit": drjit.__version__, "numpy": numpy.__version__, "python": platform.python_version()}


@functools.lru_cache(maxsize=1)
def git_revision() -> str | None:
    """The git revision of slsim's source tree (see :func:`versions`)."""
    src = Path(__file__).resolve().parents[2]
    if not (src / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("+dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")
