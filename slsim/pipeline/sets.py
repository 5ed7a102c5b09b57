"""A labelled set as files: what a set is (its request and identity),
each frame's seeds, and writing its frames and its finished manifest.

Light on purpose (no world, renderer or camera): ``slsim dataset``
(:mod:`slsim.pipeline.dataset`) makes sets with it, and ``slsim
reexpose`` (:mod:`slsim.pipeline.reexpose`) makes them anew from stored
passes with it, in worker processes that start quickly. Layout and label
schema: :mod:`slsim.products.dataset`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from slsim.config.models import Scene
from slsim.products import dataset as layout
from slsim.products.atomic import OutputError, check_output_dir, committed_files
from slsim.products.io import to_json


def check_frames_seed_crop(frames: int, seed: int, crop: str | None) -> None:
    """What every rendered run asks for, refused as its options name it:
    ``--crop`` a known consumer, ``--frames`` >= 1, ``--seed`` in [0, 2^63)."""
    from slsim.pipeline.crop import check_consumer

    check_consumer(crop)
    if frames < 1:
        raise ValueError(f"--frames: must be >= 1 (got {frames})")
    if not 0 <= seed < 2**63:
        raise ValueError(f"--seed: must be in [0, 2^63) (got {seed})")


@dataclass(frozen=True)
class DatasetRequest:
    """What ``slsim dataset`` was asked for (checked before any work)."""

    frames: int
    seed: int = 0
    reference_frames: bool = False
    exr: bool = False
    truth_images: bool = False
    #: Integrate each frame over this long while the rover drives (None: a
    #: still frame); ``motion_method`` as ``slsim render --motion-method``.
    motion_blur_s: float | None = None
    motion_method: str = "subframes"
    #: Render only the pixels this consumer reads (:mod:`slsim.pipeline.crop`;
    #: None: whole frames).
    crop: str | None = None

    def check(self) -> None:
        from slsim.pipeline.render_job import MOTION_METHODS

        check_frames_seed_crop(self.frames, self.seed, self.crop)
        t = self.motion_blur_s
        if t is not None and not (math.isfinite(t) and t >= 0):
            raise ValueError(f"--motion-blur-s: must be a finite number of seconds >= 0 (got {t})")
        if self.motion_method not in MOTION_METHODS:
            raise ValueError(f"--motion-method: must be 'subframes' or 'image' (got {self.motion_method!r})")


def identity(scene: Scene, request: DatasetRequest) -> dict:
    """What makes two runs the same set (the frame count may grow)."""
    from slsim import __version__

    options = {k: v for k, v in asdict(request).items() if k not in ("frames", "seed")}
    return {"schema_version": layout.SCHEMA_VERSION, "slsim": __version__, "seed": request.seed, **options,
            "scene": rendered_scene(scene)}


#: Where a scene holds what only scoring reads: the model of the paper's
#: hand labels (:class:`~slsim.config.models.HandLabel`).
SCORING_ONLY = "hazard.hand_label"


def rendered_scene(scene: Scene) -> dict:
    """The scene as its frames and labels depend on it: without the
    fields only scoring reads (:data:`SCORING_ONLY`) and the unknowns
    that name them, so refitting the hand labels keeps a finished set."""
    data = scene.model_dump(mode="json")
    if data.get("hazard"):
        data["hazard"].pop("hand_label", None)
    data["unknowns"] = [u for u in data.get("unknowns", [])
                        if not all(f == SCORING_ONLY or f.startswith(SCORING_ONLY + ".") for f in u["fields"])]
    return data


_CROPS: dict = {}


def request_crop(scene: Scene, request: DatasetRequest):
    """The :class:`~slsim.products.crop.Crop` a set's frames are (None:
    whole frames); a ``ValueError`` naming ``--crop`` when the scene has
    no such consumer or the crop would not hold its region. Kept per
    scene and request: the CLI's check, the frame maker and the finished
    manifest ask for the same one (a PIXL crop's location maps take a
    second)."""
    from slsim.pipeline.crop import frame_crop

    if request.crop is None:
        return None
    key = (scene.model_dump_json(), request.crop, request.motion_blur_s)
    if key not in _CROPS:
        try:
            crop = frame_crop(scene, request.crop, request.motion_blur_s)
        except ValueError as exc:
            message = str(exc)
            raise ValueError(message if message.startswith("--crop") else f"--crop {request.crop}: {message}") \
                from None
        _CROPS.clear()
        _CROPS[key] = crop
    return _CROPS[key]


def frame_seeds(seed: int, index: int) -> tuple[int, int]:
    """(render seed, noise seed) of frame ``index`` of a set."""
    a, b = np.random.SeedSequence([seed, index]).generate_state(2, np.uint32)
    return int(a), int(b)


def check_dataset_dir(out: Path, scene: Scene, request: DatasetRequest, ident: dict | None = None) -> Path:
    """A new or empty folder, or one holding this very set (to resume):
    the set whose identity is ``ident`` (default: :func:`identity`)."""
    manifest = Path(out) / layout.MANIFEST
    if str(out).strip() not in ("", ".") and manifest.is_file():
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))["identity"]
        except (OSError, ValueError, KeyError, TypeError):
            raise OutputError(f"-o {out}: {manifest} is damaged (not readable JSON), so the set's scene and seed "
                              f"are unknown and it cannot be resumed; restore the file, or make the set in a new "
                              f"folder") from None
        if found != json.loads(to_json(identity(scene, request) if ident is None else ident)):
            raise OutputError(f"-o {out}: holds a set made with another scene, seed or options "
                              f"({layout.MANIFEST}); choose a new folder")
        return Path(out)
    return check_output_dir(Path(out), manifest=layout.MANIFEST)


def write_frame(out: Path, index: int, record: dict, payload: dict, request: DatasetRequest) -> None:
    """Write one frame's files, then its record (which lists their
    checksums): all through temporary names, the record renamed last."""
    paths = layout.frame_files(index, request.reference_frames, request.exr, request.truth_images)
    targets = [out / paths[role] for role in payload]
    with committed_files(*targets) as temps:
        for tmp, (writer, args) in zip(temps, payload.values()):
            writer(tmp, *args)
    record = dict(record, files={role: {"path": paths[role], "sha256": layout.sha256(out / paths[role])}
                                 for role in payload})
    with committed_files(layout.record_path(out, index)) as (tmp,):
        layout.write_record(tmp, record)


def finish_set(out: Path, frames: int, ident: dict, crop: dict | None, variant: str, versions: dict,
               readme: str = layout.README) -> dict:
    """Write a set's ``labels.jsonl``, schema, README and finished
    ``dataset.json`` once its ``frames`` records are all in place (one
    atomic commit); returns the manifest."""
    out = Path(out)
    records = [json.loads(layout.record_path(out, i).read_text(encoding="utf-8")) for i in range(frames)]
    manifest = {"identity": ident, "complete": False}
    if crop is not None:
        manifest["crop"] = crop
    manifest.update(complete=True, frames=frames, variant=variant, versions=versions,
                    counts={"hazard": sum(r["hazard"]["hazard"] for r in records),
                            "clear": sum(not r["hazard"]["hazard"] for r in records),
                            "transition": sum(r["hazard"]["transition"] for r in records),
                            "swath_hazard": sum(r["hazard"]["swath"]["hazard"] for r in records)})
    with committed_files(out / "labels.jsonl", out / layout.SCHEMA_FILE, out / "README.md",
                         out / layout.MANIFEST) as temps:
        temps[0].write_text(layout.assemble_labels(out, frames))
        temps[1].write_text(json.dumps(layout.RECORD_SCHEMA, indent=1) + "\n")
        temps[2].write_text(readme)
        temps[3].write_text(to_json(manifest) + "\n")
    return manifest
