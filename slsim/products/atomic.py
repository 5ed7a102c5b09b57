"""Commit outputs as a unit, and check output locations before any work.

A render's files (``passes.exr``, ``preview.png``, ``scene.json``, the
camera frames) belong together: a ``scene.json`` beside another run's
``passes.exr`` would pair images with the wrong labels. So an output
directory is written as a whole into a hidden staging folder beside it,
then swapped into place with two renames; an interrupted run leaves the
previous set untouched and its staging folder is swept by the next run.
Single files go through a hidden temporary name and one rename. Files are
created with the process umask, like any other file the user writes.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

from slsim import interrupts

#: The file that marks a directory as an slsim output set (written last).
MANIFEST = "scene.json"


class OutputError(ValueError):
    """An output location that cannot be written; ``str()`` is the message."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale(path: Path, tag: str) -> bool:
    """A staging name ``.<name>.<tag>-<pid>`` whose process is gone."""
    try:
        pid = int(path.name.rsplit("-", 1)[1])
    except (IndexError, ValueError):
        return False
    return f".{tag}-" in path.name and not _pid_alive(pid)


def sweep_stale(target: Path) -> None:
    """Tidy what interrupted runs left beside ``target``: a set put aside by
    a run that died between its two renames is put back (if ``target`` is
    missing); other leftovers are removed."""
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        return
    for p in sorted(parent.glob(f".{glob.escape(target.name)}.*")):
        if _stale(p, "old") and not target.exists():
            os.replace(p, target)
        elif _stale(p, "staging") or _stale(p, "old") or _stale(p, "tmp"):
            shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink(missing_ok=True)


def cannot_create_in(directory: Path) -> str | None:
    """Why no file can be created in ``directory``, or None when one can.

    Permission bits do not say it: root passes every ``access()`` check, a
    read-only mount or a pseudo-filesystem (``/proc``, ``/sys``) refuses
    what its modes allow. So a hidden file is created there and removed."""
    try:
        fd, name = tempfile.mkstemp(prefix=".slsim-probe-", dir=directory)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def _require_creatable(path: Path, directory: Path, option: str) -> None:
    why = cannot_create_in(directory)
    if why is not None:
        raise OutputError(f"{option} {path}: cannot create files in {directory} ({why})")


def _writable_ancestor(path: Path, option: str) -> None:
    """The nearest existing ancestor of ``path`` must be a directory where
    files can be created."""
    probe = path.parent
    while not probe.exists():
        if probe == probe.parent:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{option} {path}: {probe} is not a directory")
    _require_creatable(path, probe, option)


def check_output_dir(path: Path, option: str = "-o", manifest: str = MANIFEST) -> Path:
    """An output directory: what :func:`check_work_dir` asks, and either
    new, empty, or an earlier slsim output (it holds ``manifest``); it is
    replaced whole, so its parent must take the staging folder too."""
    path = check_work_dir(path, option)
    if path.exists():
        if any(path.iterdir()) and not (path / manifest).is_file():
            raise OutputError(f"{option} {path}: holds other files and is not an slsim output "
                              f"directory (no {manifest}); choose a new or empty directory")
        _require_creatable(path, path.parent if str(path.parent) else Path("."), option)
    return path


def check_work_dir(path: Path, option: str = "-o") -> Path:
    """A folder a resumable command fills over several runs (``slsim fit``,
    ``slsim screen``): not empty as a name, not a file, and new or a
    directory where files can be created."""
    if str(path).strip() in ("", "."):
        raise OutputError(f"{option}: give a directory name (got {str(path)!r})")
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{option} {path}: exists and is not a directory")
        _require_creatable(path, path, option)
    else:
        _writable_ancestor(path, option)
    return path


def check_output_file(path: Path, suffixes: Sequence[str], option: str = "-o") -> Path:
    """An output file: a name with one of ``suffixes``, not a directory, in
    an existing or creatable writable directory."""
    if str(path).strip() in ("", "."):
        raise OutputError(f"{option}: give a file name (got {str(path)!r})")
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise OutputError(f"{option} {path}: must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a directory")
    if path.parent.exists():
        if not path.parent.is_dir():
            raise OutputError(f"{option} {path}: {path.parent} is not a directory")
        _require_creatable(path, path.parent, option)
    else:
        _writable_ancestor(path, option)
    return path


def _umask_mode(mode: int) -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


@contextlib.contextmanager
def committed_directory(target: Path) -> Iterator[Path]:
    """Yield a staging directory; on success it replaces ``target`` whole.

    The swap is two renames (old set aside, new set in), so a reader sees
    the old set, or the new one, never a mix. On any exception (including
    KeyboardInterrupt) the staging directory is removed and ``target`` is
    left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    sweep_stale(target)
    staging = target.parent / f".{target.name}.staging-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(mode=0o777)
    try:
        yield staging
        interrupts.check()  # an interrupt kept by a failed native section: commit nothing
        os.chmod(staging, _umask_mode(0o777))
        old = target.parent / f".{target.name}.old-{os.getpid()}" if target.exists() else None
        try:
            if old is not None:
                os.replace(target, old)
            os.replace(staging, target)
        except BaseException:
            if old is not None and old.exists() and not target.exists():
                os.replace(old, target)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


@contextlib.contextmanager
def committed_files(*targets: Path) -> Iterator[list[Path]]:
    """Yield temporary paths, one per target; on success each is renamed onto
    its target (all written before any is renamed); on failure none is."""
    temps = []
    for t in targets:
        t = Path(t)
        t.parent.mkdir(parents=True, exist_ok=True)
        sweep_stale(t)
        temps.append(t.parent / f".{t.name}.tmp-{os.getpid()}")
    try:
        yield temps
        interrupts.check()
        for tmp, t in zip(temps, targets):
            os.replace(tmp, t)
    except BaseException:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
