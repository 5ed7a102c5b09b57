"""Readers and writers of slsim's files.

* ``passes.exr`` -- one float32 channel per pass, named as in
  :mod:`slsim.products.passes`, in e-/s per pixel;
* ``preview.png`` -- tone-mapped preview, laser light in red;
* ``scene.json`` -- resolved scene, versions, variant, seeds, pass units
  and weights, ray-cast dot truth (strict JSON: no NaN or Infinity);
* DN frames as PNG or TIFF; electron images as EXR (charge in e-).

Writers write exactly the path they are given: callers wrap them in
:func:`slsim.products.atomic.committed_directory` or
:func:`~slsim.products.atomic.committed_files`, which make the set atomic.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from slsim.products.passes import EXR_UNITS, is_laser_pass
from slsim.products.quiet import as_os_error, quiet_native

ELECTRONS_UNITS = "photo- and dark electrons read out per pixel (e-), float32"
FRAME_FORMATS = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF"}


class ProductError(ValueError):
    """A product file that cannot be read; ``str()`` names the file."""


def _write_exr(path: Path, channels: dict[str, np.ndarray], units: str) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, "slsim_units": units}
    data = {name: np.ascontiguousarray(img, dtype=np.float32) for name, img in channels.items()}
    try:
        with quiet_native():
            OpenEXR.File(header, data).write(str(path))
    except Exception as exc:  # OpenEXR raises RuntimeError for a failed write
        raise as_os_error(exc, path) from None


def write_passes_exr(path: Path, images: dict[str, np.ndarray]) -> None:
    """One float32 channel per pass [e-/s per pixel]."""
    _write_exr(path, images, EXR_UNITS)


def write_electrons_exr(path: Path, electrons: np.ndarray) -> None:
    """The charge image of one frame [e-], channel ``electrons``."""
    _write_exr(path, {"electrons": electrons}, ELECTRONS_UNITS)


def read_passes_exr(path: Path) -> dict[str, np.ndarray]:
    """Channels of a passes file, by name; a clear :class:`ProductError` for
    a missing, unreadable or non-EXR file."""
    import OpenEXR

    path = Path(path)
    if not path.is_file():
        raise ProductError(f"{path}: no such passes file")
    try:
        with quiet_native(), OpenEXR.File(str(path), separate_channels=True) as f:
            out = {name: np.array(ch.pixels, dtype=np.float32) for name, ch in f.channels().items()}
    except Exception as exc:  # OpenEXR raises bare exceptions for corrupt files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ProductError(f"{path}: not a readable EXR file ({first})") from None
    if not out:
        raise ProductError(f"{path}: holds no channels")
    return out


def tone_map(ambient: np.ndarray, laser: np.ndarray) -> np.ndarray:
    """8-bit RGB preview: ambient light in grey, laser light added to the red
    channel on the same scale. The white point is the 99.9th percentile of
    the lit pixels of the sum, so small bright dots saturate and the
    terrain keeps its tones; gamma 1/2.2."""
    total = ambient + laser
    lit = total[total > 0]
    ref = float(np.percentile(lit, 99.9)) if lit.size else 1.0
    g = lambda x: (np.clip(x / ref, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)  # noqa: E731
    grey = g(ambient)
    return np.dstack([g(total), grey, grey])


def write_preview_png(path: Path, images: dict[str, np.ndarray], weights: dict[str, float]) -> None:
    """Preview of the passes combined with ``weights`` (every pass needs one)."""
    from PIL import Image

    shape = next(iter(images.values())).shape
    ambient = np.zeros(shape, np.float32)
    laser = np.zeros(shape, np.float32)
    for name, img in images.items():
        w = np.float32(weights[name])
        if is_laser_pass(name):
            laser += w * img
        else:
            ambient += w * img
    Image.fromarray(tone_map(ambient, laser)).save(path, format="PNG")


def jsonable(obj):
    """Plain JSON values: arrays become lists, numpy scalars numbers, and
    non-finite numbers ``null`` (JSON has no NaN or Infinity)."""
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    return obj


def to_json(record: dict) -> str:
    """Strict JSON text of a record (see :func:`jsonable`)."""
    return json.dumps(jsonable(record), indent=2, allow_nan=False)


def write_scene_json(path: Path, record: dict) -> None:
    """``scene.json`` as strict JSON (non-finite numbers written as null)."""
    Path(path).write_text(to_json(record) + "\n")


def read_scene_json(path: Path) -> dict:
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ProductError(f"{path}: not a readable scene.json ({exc})") from None


def write_dn_frame(path: Path, dn: np.ndarray, bits: int, fmt: str | None = None) -> None:
    """DN frame as PNG or TIFF (``fmt``, else by suffix): 8-bit for ADCs of
    up to 8 bits, else 16-bit (codes stored as they are, not rescaled).
    Continuous DN (the ADC stage off) are rounded and clipped to the
    N-bit range, as an image file can only hold codes."""
    from PIL import Image

    fmt = fmt or FRAME_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: frames are written as {', '.join(FRAME_FORMATS)}")
    dn = np.asarray(dn)
    if dn.dtype.kind in "ui":  # ADC codes already: only the clip to N bits
        codes = np.clip(dn, 0, 2**bits - 1) if dn.max(initial=0) > 2**bits - 1 or dn.min(initial=0) < 0 else dn
    else:
        codes = np.clip(np.floor(np.asarray(dn, np.float64) + 0.5), 0, 2**bits - 1)
    img = Image.fromarray(codes.astype(np.uint8), mode="L") if bits <= 8 else Image.fromarray(codes.astype(np.uint16))
    # zlib level 1: a fifth of the default's time for a few % more bytes
    # (still lossless and deterministic).
    img.save(path, format=fmt, **({"compress_level": 1} if fmt == "PNG" else {}))


def read_dn_frame(path: Path) -> np.ndarray:
    from PIL import Image

    return np.array(Image.open(path))
