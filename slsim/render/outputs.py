"""Render outputs: ``passes.exr``, ``preview.png`` and ``scene.json``.

All three are written to temporary names in the output directory and
renamed into place only when complete, so an interrupted run leaves no
half-written file behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from slsim.render.passes import Passes

EXR_UNITS = "photo-electrons per second per pixel (e-/s), float32"


def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_passes_exr(path: Path, images: dict[str, np.ndarray]) -> None:
    """One float32 channel per pass, named as the pass (see ``slsim.render.passes``)."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "slsim_units": EXR_UNITS}
    channels = {name: np.ascontiguousarray(img, dtype=np.float32) for name, img in images.items()}
    _atomic(Path(path), lambda p: OpenEXR.File(header, channels).write(str(p)))


def read_passes_exr(path: Path) -> dict[str, np.ndarray]:
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: np.array(ch.pixels, dtype=np.float32) for name, ch in f.channels().items()}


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


def write_preview_png(path: Path, images: dict[str, np.ndarray], weights: dict[str, float] | None = None) -> None:
    """Preview of the passes combined with ``weights`` (default 1 each)."""
    from PIL import Image

    weights = weights or {}
    shape = next(iter(images.values())).shape
    w = lambda k: np.float32(weights.get(k, 1.0))  # noqa: E731
    ambient = sum((w(k) * v for k, v in images.items() if not k.startswith("laser_")), np.zeros(shape, np.float32))
    laser = sum((w(k) * v for k, v in images.items() if k.startswith("laser_")), np.zeros(shape, np.float32))
    rgb = tone_map(ambient, laser)
    _atomic(Path(path), lambda p: Image.fromarray(rgb).save(p, format="PNG"))


def write_scene_json(path: Path, record: dict) -> None:
    text = json.dumps(record, indent=2, default=_default)
    _atomic(Path(path), lambda p: p.write_text(text + "\n"))


def _default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    raise TypeError(type(obj).__name__)


def dots_record(passes: Passes) -> dict:
    return {name: {"pixel_uv": d.pixel_uv, "pinhole_uv": d.pinhole_uv, "visible": d.visible, "hit": d.hit, "range_m": d.range_m,
                   "hit_m": d.hit_m} for name, d in passes.dots.items()}


FRAME_FORMATS = {".png": "PNG", ".tif": "TIFF", ".tiff": "TIFF"}


def write_dn_png(path: Path, dn: np.ndarray, bits: int) -> None:
    """DN frame as PNG or TIFF (by suffix): 8-bit for ADCs of up to 8 bits,
    else 16-bit (codes stored as they are, not rescaled)."""
    from PIL import Image

    fmt = FRAME_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: frames are written as {', '.join(FRAME_FORMATS)}")
    if bits <= 8:
        img = Image.fromarray(dn.astype(np.uint8), mode="L")
    else:
        img = Image.fromarray(dn.astype(np.uint16))
    _atomic(Path(path), lambda p: img.save(p, format=fmt))


def read_dn_png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.array(Image.open(path))


def write_electrons_exr(path: Path, electrons: np.ndarray) -> None:
    write_passes_exr(path, {"electrons": electrons.astype(np.float32)})
