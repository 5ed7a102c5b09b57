"""The layout and label schema of a labelled image set (``slsim dataset``).

::

    OUT/dataset.json          what the set is: scene, seed, options, versions
                              (written first; ``complete`` once finished)
    OUT/frames/NNNNNN.png     laser-on DN frame
    OUT/frames/NNNNNN_ref.png laser-off frame (``--reference-frames``)
    OUT/frames/NNNNNN.exr     passes, e-/s per pixel (``--exr``)
    OUT/labels/NNNNNN.json    one frame's label record, written after its
                              files (it lists them with their SHA-256)
    OUT/labels.jsonl          every record in frame order (once finished)
    OUT/labels.schema.json    the JSON Schema of a record
    OUT/README.md             every field, for whoever opens the folder

A frame is done when its record exists and every file it lists has the
recorded checksum; anything else (a missing, truncated or foreign file)
is redone. Dots are COCO-style keypoints ``[x, y, v]``: v = 2 seen, 1 in
the image but hidden, 0 absent (off the image or no hit, x = y = 0).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from slsim.products.io import jsonable, to_json

#: 3: cropped sets (``--crop``) carry their ``crop`` in every record and in ``dataset.json``.
#: 5: the paper's label carries ``obstacle_contact_m``.
SCHEMA_VERSION = 5
MANIFEST = "dataset.json"
KEYPOINT_V = {"seen": 2, "hidden": 1, "off_image": 0, "no_hit": 0}


SCHEMA_FILE = "labels.schema.json"

_NUM = {"type": "number"}
_OPT_NUM = {"type": ["number", "null"]}
_XY = {"type": "array", "items": _OPT_NUM, "minItems": 2, "maxItems": 2}
_XYZ = {"type": "array", "items": _OPT_NUM, "minItems": 3, "maxItems": 3}
_BEAM = {
    "type": "object",
    "required": ["pixel_uv", "pinhole_uv", "expected_uv", "visible", "visibility", "hit", "range_m",
                 "camera_range_m", "hit_m", "height_m", "surface", "object", "class"],
    "properties": {
        "pixel_uv": _XY, "pinhole_uv": _XY, "expected_uv": _XY, "visible": {"type": "boolean"},
        "visibility": {"enum": ["seen", "hidden", "off_image", "no_hit"]}, "hit": {"type": "boolean"},
        "range_m": _OPT_NUM, "camera_range_m": _OPT_NUM, "hit_m": _XYZ, "height_m": _OPT_NUM,
        "surface": {"type": "string"}, "object": {"type": "string"},
        "class": {"enum": [None, "large_angular", "ejecta_block", "small_angular", "aggregate", "hole", "crater",
                           "gravel", "terrain", "backstop", "target"]},
    },
}
_ROCK_CLASSES = ["large_angular", "ejecta_block", "small_angular", "aggregate", "rounded"]
#: The swath label (``hazard.swath``).
_SWATH = {"type": "object", "additionalProperties": False,
          "required": ["hazard", "max_height_m", "min_height_m", "obstacle", "obstacle_class", "transition"],
          "properties": {"hazard": {"type": "boolean"}, "max_height_m": _OPT_NUM, "min_height_m": _OPT_NUM,
                         "obstacle": {"type": ["string", "null"]},
                         "obstacle_class": {"enum": [None, *_ROCK_CLASSES, "hole", "crater", "depression",
                                                     "terrain"]},
                         "transition": {"type": "boolean"}}}

#: JSON Schema (2020-12) of one frame record (``labels/NNNNNN.json``, a
#: line of ``labels.jsonl``); written into every set as ``labels.schema.json``.
RECORD_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "slsim dataset frame record",
    "type": "object",
    "required": ["frame", "time_s", "rover", "sun", "exposure_s", "hazard", "dots", "files"],
    "additionalProperties": False,
    "properties": {
        "frame": {"type": "integer", "minimum": 0},
        "time_s": {"type": "number", "minimum": 0},
        "rover": {"type": "object", "additionalProperties": False,
                  "required": ["x_m", "y_m", "z_m", "heading_deg", "pitch_deg", "roll_deg"],
                  "properties": {k: _NUM for k in ("x_m", "y_m", "z_m", "heading_deg", "pitch_deg", "roll_deg")}},
        "sun": {"oneOf": [{"type": "null"}, {"type": "object", "required": ["elevation_deg", "azimuth_deg"],
                                             "properties": {"elevation_deg": _NUM, "azimuth_deg": _NUM}}]},
        "exposure_s": {"type": "number", "exclusiveMinimum": 0},
        "hazard": {"type": "object", "additionalProperties": False,
                   "required": ["hazard", "obstacle", "obstacle_class", "obstacle_height_m", "beams_on_obstacles",
                                "obstacle_contact_m", "transition", "swath"],
                   "properties": {"hazard": {"type": "boolean"}, "obstacle": {"type": ["string", "null"]},
                                  "obstacle_class": {"enum": [None, *_ROCK_CLASSES, "hole", "crater"]},
                                  "obstacle_height_m": _OPT_NUM,
                                  "beams_on_obstacles": {"type": "integer", "minimum": 0},
                                  "obstacle_contact_m": _OPT_NUM,
                                  "transition": {"type": "boolean"},
                                  "swath": _SWATH}},
        "dots": {"type": "object", "additionalProperties": {
            "type": "object", "required": ["keypoints", "beams"],
            "properties": {"keypoints": {"type": "array", "items": {
                "type": "array", "prefixItems": [_NUM, _NUM, {"enum": [0, 1, 2]}], "minItems": 3, "maxItems": 3}},
                "beams": {"type": "array", "items": _BEAM}}}},
        "crop": {"type": "object", "additionalProperties": False,
                 "required": ["x0_px", "y0_px", "width_px", "height_px", "sensor_width_px", "sensor_height_px"],
                 "properties": {k: {"type": "integer", "minimum": 0} for k in
                                ("x0_px", "y0_px", "width_px", "height_px", "sensor_width_px", "sensor_height_px")}},
        "truth_objects": {"type": "object", "additionalProperties": {
            "type": "object", "required": ["name", "category", "class"],
            "properties": {"name": {"type": "string"}, "category": {"type": "string"},
                           "class": {"type": ["string", "null"]}}}},
        "files": {"type": "object", "additionalProperties": {
            "type": "object", "required": ["path", "sha256"],
            "properties": {"path": {"type": "string"}, "sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"}}}},
    },
}


def frame_stem(index: int) -> str:
    return f"{index:06d}"


def frame_files(index: int, reference: bool, exr: bool, truth_images: bool = False) -> dict[str, str]:
    """Role -> path (relative to OUT) of one frame's files."""
    stem = frame_stem(index)
    files = {"frame": f"frames/{stem}.png"}
    if reference:
        files["reference"] = f"frames/{stem}_ref.png"
    if exr:
        files["passes"] = f"frames/{stem}.exr"
    if truth_images:
        files["truth"] = f"frames/{stem}_truth.exr"
    return files


def record_path(out: Path, index: int) -> Path:
    return Path(out) / "labels" / f"{frame_stem(index)}.json"


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def keypoints(truth) -> list[list[float]]:
    """COCO-style ``[x, y, v]`` per beam of a :class:`~slsim.products.truth.DotTruth`."""
    out = []
    for (x, y), vis in zip(truth.pixel_uv, truth.visibility):
        v = KEYPOINT_V[str(vis)]
        out.append([float(x), float(y), v] if v else [0.0, 0.0, 0])
    return out


def beam_records(truth, objects=None, classes=None) -> list[dict]:
    """Everything the truth knows about each beam, one dict per beam, with
    the ``object`` hit and its ``class`` when given (one per beam)."""
    rec = jsonable(truth.to_record())
    out = [{k: rec[k][i] for k in rec} for i in range(len(truth.hit))]
    if objects is not None:
        for r, o, c in zip(out, objects, classes):
            r["object"], r["class"] = o, c
    return out


def frame_done(out: Path, index: int) -> bool:
    """The frame's record exists and every file it lists is intact."""
    path = record_path(out, index)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        return record["frame"] == index and all(
            sha256(Path(out) / f["path"]) == f["sha256"] for f in record["files"].values())
    except (OSError, ValueError, KeyError, TypeError):
        return False


def write_record(path: Path, record: dict) -> None:
    Path(path).write_text(to_json(record) + "\n")


def assemble_labels(out: Path, frames: int) -> str:
    """``labels.jsonl`` text: every frame record in order, one line each."""
    lines = []
    for i in range(frames):
        record = json.loads(record_path(out, i).read_text(encoding="utf-8"))
        lines.append(json.dumps(record, separators=(",", ":"), allow_nan=False))
    return "\n".join(lines) + "\n"


README = """# slsim labelled image set

Made by `slsim dataset` from the scene in `dataset.json` (resolved, with
the seed, options and package versions). Frame i depends only on the
scene, the seed and i.

## Files
- `frames/NNNNNN.png`: laser-on frame, DN (8-bit for ADCs up to 8 bits,
  else 16-bit codes as they are).
- `frames/NNNNNN_ref.png`: laser-off frame, same exposure, its own noise.
- `frames/NNNNNN.exr`: the passes, one float32 channel per light, e-/s per
  pixel (`sun`, `sky`, `laser_<projector>`, `leds`).
- `frames/NNNNNN_truth.exr`: per-pixel truth from one ray through each
  pixel centre: `depth_m` (camera-frame depth of the first surface seen,
  NaN for none) and `object_id` (0 for none; the ids are named in the
  record's `truth_objects`).
- `labels.jsonl`: one JSON record per frame, in frame order (the same
  records as `labels/NNNNNN.json`); `labels.schema.json` is their JSON
  Schema (2020-12).

## A frame record
- `frame`, `time_s`: index and time since the start of the traverse.
- `rover`: world-frame pose -- `x_m`, `y_m`, `z_m`, `heading_deg`
  (counter-clockwise from +y seen from above), `pitch_deg` (nose up > 0),
  `roll_deg` (right side down > 0). World frame: the rover frame of the
  scene at frame 0 (x right, y forward, z up).
- `sun`: `null` at night, else `elevation_deg` and `azimuth_deg`
  (clockwise from the rover's forward axis at frame 0).
- `exposure_s`: the shutter of both frames. With motion blur the frame
  integrates that long from `time_s` on, and the dots' truth and the truth
  images are taken at mid-exposure (the labels at `time_s`).
- `hazard`: the labels, from the scene's geometry (see below). The
  paper's label, which scoring uses: `hazard` (bool: a beam lands on an
  obstacle), `obstacle` (the tallest or deepest obstacle a beam lands on:
  a rock such as `rock_3`, `field_rock_2_5_0` or `obstacle_0_7`, a pit
  such as `obstacle_1_9` or `hole_0`; null when clear), `obstacle_class`
  (a rock's seed 000 Fig. 10 class, `hole` or `crater`),
  `obstacle_height_m` (its top above the ground, or its depth),
  `beams_on_obstacles`, `obstacle_contact_m` (how far above the wheels'
  plane the highest of those beams meets its rock, or below it the
  deepest in a pit: the label's contact, which a hand label that asks
  the dots to climb the rock thresholds; null when clear),
  `transition` (moving the rover 5 cm ahead or back
  would change the label: the dots are at an obstacle's edge). The swath
  label, `swath`: `hazard` (bool), `max_height_m` and `min_height_m` over
  the swath, `obstacle` (what stands at the swath's largest |height|, or
  `terrain`), `obstacle_class` (also `depression` for terrain below the
  plane outside any pit, `terrain` above it), `transition` (the swath
  label of the previous or next frame differs).
- `dots`: per projector, `keypoints` -- `[x, y, v]` per beam like COCO
  (v = 2 seen, 1 in the image but hidden, 0 absent with x = y = 0) -- and
  `beams`, one record per beam: `pixel_uv` (image position after lens
  distortion; origin at the image's top-left corner, pixel centres at
  +0.5), `pinhole_uv`, `expected_uv` (the position on the flat ground
  under the wheels: seed 000's reference), `visibility` (`seen`,
  `hidden`, `off_image`, `no_hit`), `hit`, `range_m` (from the projector),
  `camera_range_m`, `hit_m` (world frame), `height_m` (above the plane of
  the wheels; negative below it), `surface` (the mesh hit), `object` (the
  object hit: a rock, a pit, `terrain`, `backstop`) and `class` (a rock
  class, `hole`, `crater`, `gravel`, `terrain`, `backstop` for the flat
  far field beyond the built terrain, `target`).
- `truth_objects` (with truth images): id -> `name`, `category`, `class`.
- `files`: role -> `path` and `sha256` of this frame's files.

## The world
Terrain and obstacles are defined over the whole plane from the world
seed and built, region by region, where the rover drives: the scene's
terrain rectangle carried with the rover along each 8 m of path. The
night set of a scene and its day set see the same world.

## The hazard labels
**The paper's label** (`hazard.hazard`, what Fig. 13 is scored on). Seed
000 hand-labelled the obstacles its images show. Here a frame is an
obstacle frame when at least one beam lands on an obstacle: a rock whose
top stands at least `hazard.min_obstacle_height_m` above the ground under
its centre, or a hole or crater at least that deep. Where on the rock the
beam lands does not matter. A frame is a transition when the label of the
rover 5 cm ahead or 5 cm back along its heading differs from its own.

**The swath label** (`hazard.swath`). The swath of a frame is the patch of the wheels' plane the dots cover:
across, from the outermost dots' flat-ground positions (plus half the
spacing of neighbouring dots); along, the distance the rover drives in one
frame interval, centred on the dots (at least 5 cm). The scene's geometry
is sampled over the swath by vertical ray casts on a 1 cm grid; the frame
is a hazard when any sample stands at least `hazard.min_obstacle_height_m`
above the plane or lies that far below it.
"""


#: COCO categories of a frame: its hazard label.
COCO_CATEGORIES = ("clear", "hazard")


def read_finished_set(out: Path) -> tuple[dict, list[dict]]:
    """(``dataset.json``, the records of ``labels.jsonl``) of a finished set."""
    out = Path(out)
    try:
        manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ValueError(f"{out}: not an slsim set (no readable {MANIFEST})") from None
    if not manifest.get("complete"):
        raise ValueError(f"{out}: the set is not finished (run slsim dataset again to finish it)")
    labels = out / "labels.jsonl"
    try:
        lines = labels.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise ValueError(f"{labels}: missing (run slsim dataset again to rebuild it)") from None
    records = []
    for n, line in enumerate(lines, 1):
        try:
            records.append(json.loads(line))
        except ValueError as exc:
            raise ValueError(f"{labels}: line {n} is not a JSON record ({exc.msg}); the file is damaged "
                             f"(run slsim dataset again to rebuild it)") from None
    if len(records) != manifest.get("frames", len(records)):
        raise ValueError(f"{labels}: {len(records)} records for the set's {manifest['frames']} frames; the "
                         f"file is damaged (run slsim dataset again to rebuild it)")
    return manifest, records


def _in_crop(keypoint: list, crop) -> list:
    """A sensor keypoint ``[x, y, v]`` in a crop's coordinates; absent
    (``[0, 0, 0]``) when it lies outside the crop."""
    x, y, v = keypoint
    if not v:
        return [0.0, 0.0, 0]
    x, y = x - crop.x0_px, y - crop.y0_px
    if not (0 <= x < crop.width_px and 0 <= y < crop.height_px):
        return [0.0, 0.0, 0]
    return [x, y, v]


def coco_annotations(out: Path) -> dict:
    """COCO keypoint annotations of a finished set: one image per frame and
    one annotation per frame whose category is its hazard label and whose
    keypoints are every beam of every projector, ``[x, y, v]`` (v = 0 not
    labelled, 1 labelled but hidden, 2 seen; ``num_keypoints`` counts v > 0).
    The box is the seen and hidden dots' bounding box. Custom keypoints
    need their own OKS sigmas in whatever scores them."""
    from slsim.products.crop import Crop

    manifest, records = read_finished_set(out)
    sensor = manifest["identity"]["scene"]["camera"]["sensor"]
    # Images are the frames as written (a cropped set's: its crop), and
    # keypoints are in their coordinates; a dot outside the crop is absent.
    crop = Crop.from_record(manifest.get("crop"), sensor["width_px"], sensor["height_px"])
    names = []
    for projector in manifest["identity"]["scene"]["projectors"]:
        beams = projector["beams"]
        count = beams["count"] if beams["layout"] == "row" else beams["rows"] * beams["columns"]
        names += [f"{projector['name']}_{k}" for k in range(count)]
    categories = [{"id": i + 1, "name": n, "supercategory": "frame", "keypoints": names, "skeleton": []}
                  for i, n in enumerate(COCO_CATEGORIES)]
    images, annotations = [], []
    for record in records:
        i = record["frame"]
        images.append({"id": i + 1, "file_name": record["files"]["frame"]["path"], "width": crop.width_px,
                       "height": crop.height_px})
        kp = [_in_crop(p, crop) for dots in record["dots"].values() for p in dots["keypoints"]]
        labelled = [(x, y) for x, y, v in kp if v > 0]
        if labelled:
            xs, ys = zip(*labelled)
            bbox = [min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)]
        else:
            bbox = [0.0, 0.0, 0.0, 0.0]
        annotations.append({"id": i + 1, "image_id": i + 1,
                            "category_id": COCO_CATEGORIES.index("hazard" if record["hazard"]["hazard"] else "clear") + 1,
                            "keypoints": [c for p in kp for c in p], "num_keypoints": len(labelled),
                            "bbox": bbox, "area": bbox[2] * bbox[3], "iscrowd": 0})
    return {"info": {"description": f"slsim set {out.name}", "version": str(SCHEMA_VERSION)},
            "images": images, "annotations": annotations, "categories": categories}
