"""Labelled traverse sets: layout, truth against the rendered dots, hazard
labels against a hand-placed rock, resume, refusals."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from slsim.cli import app

pytestmark = pytest.mark.render

TRAVERSE = """\
extends: {base}
name: test_traverse
camera:
  sensor: {{width_px: {w}, height_px: {h}}}
  lens: {{focal_length_mm: {f}}}
  speckle: null
world:
{world}
render: {{window_px: 10, laser_spp: 64, window_spp: 16}}
traverse: {{speed_m_per_s: {speed}, drive: steady}}
"""
GRAVEL = """\
  terrain_mesh: {size_x_m: 3.6, size_y_m: 5.0, centre_y_m: 2.0, grid_spacing_m: 0.02}
  rock_field: {density_per_m2: 0}
  obstacles: null"""


def _scene_file(tmp_path, scene_dir, base="bumper_night_1p2m", width=160, world=GRAVEL, speed=0.1):
    path = tmp_path / f"{base}_{width}_{speed:g}.yaml"
    path.write_text(TRAVERSE.format(base=scene_dir / f"{base}.yaml", w=width, h=width * 3 // 4,
                                    f=3.5 * width / 1292, world=world, speed=speed))
    return path


def _run(*args):
    result = CliRunner().invoke(app, ["dataset", *map(str, args)])
    return result.exit_code, result.output


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_layout_schema_and_counts(renderer, tmp_path, scene_dir):
    scene = _scene_file(tmp_path, scene_dir)
    code, out = _run(scene, "-o", tmp_path / "set", "--frames", 4, "--seed", 1, "--reference-frames")
    assert code == 0, out
    root = tmp_path / "set"
    names = set(_files(root))
    assert {"dataset.json", "labels.jsonl", "README.md"} <= names
    assert {f"frames/{i:06d}{s}.png" for i in range(4) for s in ("", "_ref")} <= names
    records = [json.loads(line) for line in (root / "labels.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in records] == [0, 1, 2, 3]
    manifest = json.loads((root / "dataset.json").read_text())
    assert manifest["complete"] and manifest["frames"] == 4 and manifest["identity"]["seed"] == 1
    for r in records:
        assert set(r) == {"frame", "time_s", "rover", "sun", "exposure_s", "hazard", "dots", "files"}
        kp = r["dots"]["laser_laser"]["keypoints"]
        beams = r["dots"]["laser_laser"]["beams"]
        assert len(kp) == len(beams) == 11
        for (x, y, v), b in zip(kp, beams):
            assert v == {"seen": 2, "hidden": 1, "off_image": 0, "no_hit": 0}[b["visibility"]]
            assert (x, y) == ((0.0, 0.0) if v == 0 else tuple(b["pixel_uv"]))
        assert r["time_s"] == pytest.approx(r["frame"] / 0.5)  # traverse.frame_rate_hz
        assert r["rover"]["y_m"] == pytest.approx(0.1 * r["time_s"], abs=1e-12)  # 0.1 m/s straight ahead
    assert manifest["counts"]["hazard"] + manifest["counts"]["clear"] == 4
    # Every record validates against the schema the set ships, and the
    # schema is strict enough to refuse a broken record.
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((root / "labels.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    for r in records:
        validator.validate(r)
    broken = json.loads(json.dumps(records[0]))
    broken["dots"]["laser_laser"]["keypoints"][0][2] = 3
    assert not validator.is_valid(broken)


def test_truth_positions_are_the_rendered_dots(renderer, tmp_path, scene_dir):
    """Every seen dot's truth position is the centroid of its noise-free
    laser pass (--exr) within 0.3 px, on gravel and rocks."""
    from slsim.products.io import read_passes_exr

    scene = _scene_file(tmp_path, scene_dir, width=480)
    code, out = _run(scene, "-o", tmp_path / "set", "--frames", 3, "--exr")
    assert code == 0, out
    checked = 0
    for line in (tmp_path / "set" / "labels.jsonl").read_text().splitlines():
        r = json.loads(line)
        laser = read_passes_exr(tmp_path / "set" / r["files"]["passes"]["path"])["laser_laser"]
        yy, xx = np.mgrid[0:laser.shape[0], 0:laser.shape[1]] + 0.5
        for x, y, v in r["dots"]["laser_laser"]["keypoints"]:
            if v != 2:
                continue
            near = (np.abs(xx - x) < 4) & (np.abs(yy - y) < 4)
            w = laser * near
            assert math.hypot((w * xx).sum() / w.sum() - x, (w * yy).sum() / w.sum() - y) < 0.3
            checked += 1
    assert checked >= 25


def _ray_distances(mesh, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Distance along each ray to its first triangle of ``mesh`` (inf: no
    hit), by the Moller-Trumbore test over every triangle (numpy)."""
    tri = mesh.vertices[mesh.faces]
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.full(len(origins), np.inf)
    for i, (o, d) in enumerate(zip(origins, dirs)):
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if hit.any():
            out[i] = t[hit].min()
    return out


def _beam_heights(mesh, rover_y_m: float, fan_deg: float = 1.522, beams: int = 11) -> np.ndarray:
    """Height above the flat ground at which each of the bumper's beams
    meets ``mesh`` with the rover at ``rover_y_m`` (NaN: it misses),
    worked out here: the projector 0.26 m right of the camera, which
    stands r cos(theta) = 1.2 cos 28 deg above flat ground; the central
    beam along (0, sin theta, -cos theta); beam m turned by m x 1.522 deg
    about the camera's y axis (grating orders: sin a_m = m sin a_1); cast
    in numpy, not by the renderer."""
    theta = math.radians(28.0)
    z_axis = np.array([0.0, math.sin(theta), -math.cos(theta)])
    x_axis = np.array([1.0, 0.0, 0.0])
    origin = np.array([0.26, rover_y_m, 1.2 * math.cos(theta)])
    s1 = math.sin(math.radians(fan_deg))
    dirs = np.array([m * s1 * x_axis + math.sqrt(1 - (m * s1) ** 2) * z_axis
                     for m in range(-(beams // 2), beams // 2 + 1)])
    t = _ray_distances(mesh, np.repeat(origin[None], beams, 0), dirs)
    return np.where(np.isfinite(t), origin[2] + np.where(np.isfinite(t), t, 0.0) * dirs[:, 2], np.nan)


def _beams_hit(mesh, rover_y_m: float) -> bool:
    """Whether any of the bumper's beams meets ``mesh`` (:func:`_beam_heights`)."""
    return bool(np.isfinite(_beam_heights(mesh, rover_y_m)).any())


def test_hazard_labels_follow_a_hand_placed_rock(renderer, tmp_path, scene_dir):
    """Flat world, one 0.3 m ejecta block 1.2 m ahead; 0.2 m between frames
    (0.1 m/s at 0.5 Hz). Worked out here from the rock's own mesh:

    * the paper's label: frame k is an obstacle frame when a beam (cast
      here from the rig's geometry) meets the rock, whose top
      stands >= 0.1 m; a transition when the rover 5 cm ahead or back
      would be labelled otherwise; its contact, the height of the highest
      point a beam meets the rock at;
    * the swath label: the rock's surface stands >= 0.1 m somewhere in the
      swath -- across the dots' flat-ground span, along 0.2 m centred on
      the dots, which land r sin(theta) = 0.5634 m ahead of the rover.

    Shifting either label by a frame, or the swath 3x deeper, fails it."""
    from slsim.config import load_scene
    from slsim.world import build_world

    world = ("  terrain_mesh: null\n  obstacles: null\n"
             "  rocks: [{rock_class: ejecta_block, position_m: [0.26, 1.2], size_m: 0.3, burial: 0}]")
    path = _scene_file(tmp_path, scene_dir, world=world)
    code, out = _run(path, "-o", tmp_path / "set", "--frames", 8)
    assert code == 0, out
    labels = [json.loads(line)["hazard"] for line in (tmp_path / "set" / "labels.jsonl").read_text().splitlines()]

    rock = next(b for b in build_world(load_scene(path)).bodies if b.name == "rock_0").mesh
    top = rock.bounds[1][2]
    assert top >= 0.1
    paper = [_beams_hit(rock, 0.2 * k) for k in range(8)]
    moved = [[_beams_hit(rock, 0.2 * k + d) for d in (-0.05, 0.05)] for k in range(8)]
    assert [lab["hazard"] for lab in labels] == paper
    assert 0 < sum(paper) < 8
    assert [lab["transition"] for lab in labels] == [any(m != p for m in mv) for p, mv in zip(paper, moved)]
    for lab, hit in zip(labels, paper):
        assert (lab["obstacle"], lab["obstacle_class"]) == (("rock_0", "ejecta_block") if hit else (None, None))
        if hit:
            assert lab["obstacle_height_m"] == pytest.approx(top, abs=1e-6) and lab["beams_on_obstacles"] >= 1
    contacts = [np.nanmax(_beam_heights(rock, 0.2 * k)) if hit else None for k, hit in enumerate(paper)]
    for lab, contact, k in zip(labels, contacts, range(8)):
        assert (lab["obstacle_contact_m"] is None) == (contact is None)
        if contact is not None:
            assert lab["obstacle_contact_m"] == pytest.approx(contact, abs=1e-4), k
            assert lab["beams_on_obstacles"] == int(np.isfinite(_beam_heights(rock, 0.2 * k)).sum())
    assert len({round(c, 3) for c in contacts if c is not None}) >= 2  # climbing the block, not one height

    # The swath label, from the rock's surface sampled on a 5 mm grid.
    gx, gy = np.meshgrid(np.arange(rock.bounds[0][0], rock.bounds[1][0], 0.005),
                         np.arange(rock.bounds[0][1], rock.bounds[1][1], 0.005))
    starts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 2.0)])
    depth = _ray_distances(rock, starts, np.repeat([[0.0, 0.0, -1.0]], len(starts), 0))
    tall = starts[2.0 - depth >= 0.1][:, :2]
    spacing = 1.2 * math.tan(math.radians(1.522))
    x_lo, x_hi = 0.26 - 5.5 * spacing, 0.26 + 5.5 * spacing  # outermost dots plus half a spacing
    swath = []
    for k in range(8):
        y_dots = 0.2 * k + 1.2 * math.sin(math.radians(28.0))
        across = (tall[:, 0] >= x_lo + 0.012) & (tall[:, 0] <= x_hi - 0.012)
        deep = across & (np.abs(tall[:, 1] - y_dots) <= 0.1 - 0.012)
        far = np.abs(tall[:, 1] - y_dots) > 0.1 + 0.012
        assert deep.any() or far.all(), f"frame {k}: the rock's edge within a grid step of the swath's"
        swath.append(bool(deep.any()))
    assert [lab["swath"]["hazard"] for lab in labels] == swath
    for lab in labels:
        if lab["swath"]["hazard"]:
            assert lab["swath"]["obstacle"] == "rock_0" and lab["swath"]["max_height_m"] >= 0.1
        else:
            assert abs(lab["swath"]["max_height_m"]) < 1e-4  # flat ground elsewhere


def test_resume_after_a_kill_gives_the_same_bytes(renderer, tmp_path, scene_dir):
    """A run stopped after two frames, then run again, ends with the same
    files as an uninterrupted run; a damaged frame is found and redone."""
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, run_dataset

    scene = load_scene(_scene_file(tmp_path, scene_dir))
    request = DatasetRequest(frames=4, seed=3, reference_frames=True)
    run_dataset(scene, tmp_path / "whole", request)

    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_dataset(scene, tmp_path / "resumed", request, progress=stop_after_two)
    assert not (tmp_path / "resumed" / "labels.jsonl").exists()
    assert sorted(p.name for p in (tmp_path / "resumed" / "labels").iterdir()) == ["000000.json", "000001.json"]
    made = []
    run_dataset(scene, tmp_path / "resumed", request, progress=lambda done, total: made.append(done))
    assert made == [2, 3, 4]  # the first two were kept
    assert _files(tmp_path / "resumed") == _files(tmp_path / "whole")
    # Truncate a frame: the next run redoes exactly that one.
    png = tmp_path / "resumed" / "frames" / "000001.png"
    png.write_bytes(png.read_bytes()[:100])
    made.clear()
    run_dataset(scene, tmp_path / "resumed", request, progress=lambda done, total: made.append(done))
    assert made == [3, 4]
    assert _files(tmp_path / "resumed") == _files(tmp_path / "whole")


def test_bad_arguments_and_foreign_folders_are_refused(renderer, tmp_path, scene_dir):
    scene = _scene_file(tmp_path, scene_dir)
    code, out = _run(scene, "-o", tmp_path / "a", "--frames", 0)
    assert code == 2 and "--frames: must be >= 1" in out
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    code, out = _run(scene, "-o", tmp_path / "mine", "--frames", 1)
    assert code == 2 and "no dataset.json" in out and (tmp_path / "mine" / "notes.txt").exists()
    assert _run(scene, "-o", tmp_path / "set", "--frames", 1, "--seed", 1)[0] == 0
    code, out = _run(scene, "-o", tmp_path / "set", "--frames", 1, "--seed", 2)
    assert code == 2 and "another scene, seed or options" in out


def test_a_long_traverse_meets_obstacles_and_clear_ground(renderer, tmp_path, scene_dir):
    """20 frames over 4 m of gravel with obstacles placed for a 35 % share:
    both hazard and clear frames occur, the hazards name placed obstacles,
    and the rover really drives out of the scene's frame-0 rectangle (the
    terrain under the last frames' dots exists: every seen dot is on
    terrain, gravel or an obstacle, never the backstop)."""
    world = GRAVEL.replace("obstacles: null", "obstacles: {share: 0.35}")
    scene = _scene_file(tmp_path, scene_dir, world=world)
    code, out = _run(scene, "-o", tmp_path / "set", "--frames", 20, "--seed", 1)
    assert code == 0, out
    records = [json.loads(line) for line in (tmp_path / "set" / "labels.jsonl").read_text().splitlines()]
    flags = [r["hazard"]["hazard"] for r in records]
    assert 0 < sum(flags) < 20
    assert any(r["hazard"]["obstacle"].startswith("obstacle_") for r in records if r["hazard"]["hazard"])
    assert records[-1]["rover"]["y_m"] == pytest.approx(3.8)
    classes = {b["class"] for r in records for b in r["dots"]["laser_laser"]["beams"] if b["visibility"] == "seen"}
    assert "backstop" not in classes and "terrain" in classes


def test_truth_images_give_depth_and_objects(renderer, tmp_path, scene_dir):
    """Per-pixel truth (--truth-images): at every seen dot the depth image
    holds the camera-frame depth of the dot's 3-D hit (within the depth
    change across a pixel), and the object there is the one the beam hit."""
    from slsim.config import load_scene
    from slsim.pipeline.traverse import posed_rig, rover_pose
    from slsim.products.io import read_passes_exr
    from slsim.rig import rig_pose
    from slsim.config.adapters import rig_mount

    world = ("  terrain_mesh: null\n  obstacles: null\n"
             "  rocks: [{rock_class: ejecta_block, position_m: [0.26, 1.2], size_m: 0.3, burial: 0}]")
    path = _scene_file(tmp_path, scene_dir, world=world, width=320)
    code, out = _run(path, "-o", tmp_path / "set", "--frames", 4, "--truth-images")
    assert code == 0, out
    scene = load_scene(path)
    checked, on_rock = 0, 0
    for line in (tmp_path / "set" / "labels.jsonl").read_text().splitlines():
        r = json.loads(line)
        truth = read_passes_exr(tmp_path / "set" / r["files"]["truth"]["path"])
        objects = {int(k): v["name"] for k, v in r["truth_objects"].items()}
        rover = rover_pose(scene.traverse, r["time_s"])
        pose = posed_rig(rig_pose(rig_mount(scene.rig)), rover)
        for (x, y, v), b in zip(r["dots"]["laser_laser"]["keypoints"], r["dots"]["laser_laser"]["beams"]):
            if v != 2:
                continue
            z = (np.asarray(b["hit_m"]) - pose.camera_position_m) @ pose.camera_to_rover[:, 2]
            px = int(y), int(x)
            assert abs(truth["depth_m"][px] - z) < 0.02 * z
            assert objects[int(truth["object_id"][px])] == b["object"]
            checked += 1
            on_rock += b["object"] == "rock_0"
    assert checked >= 30 and on_rock >= 3


def test_motion_blur_smears_the_dots_and_keeps_their_energy(renderer, tmp_path, scene_dir):
    """--motion-blur-s T integrates the frame over the rover's travel v T
    from the frame's pose. On ground the rover stands on, flat or sloped,
    the dots keep their place in the image as it drives, so the blur must
    move them where they fall on something else: here the front face of a
    block 0.8 m wide, which the three beams (6 deg apart) meet 0.08-0.24 m
    up. Driving at v = 0.1 m/s brings the face closer, so each dot climbs
    it and slides along the image row (the epipolar line) by ~7 px over
    T = 0.5 s (5 cm).

    The reference is the rover standing still: five static frames of the
    same set 1/8 s (12.5 mm) apart span the exposure, t = 0, T/4, ..., T.
    Over the exposure each dot's energy is the time average of theirs, its
    centroid their energy-weighted time average (between the first and the
    last, near the middle), and its spread along the row the time-averaged
    spread of the still dots plus the variance of their positions over time
    (the law of total variance; L^2 / 12 for a slide of L at constant
    speed), all by Simpson's rule (exact for a slide and an energy linear in
    time). At 1024 laser spp a window's energy is good to 0.3 %. Measured:
    energy within 0.2 %, centroid 0.01 px, spread 1.2 % below (the blur's
    eight subframes see (1 - 1/64) of the slide's variance), so 1 %, 0.1 px
    and 4 %. The image-space smear (``--motion-method image``) moves the
    mid-exposure dot at its mid-exposure brightness along the straight
    segment from its start to its end position, so it misses the slide's
    speeding up and the dot's brightening, second order: measured 0.22 px
    and 3 % off, so 0.3 px and 6 %."""
    from slsim.products.io import read_passes_exr

    world = ("  terrain_mesh: null\n  obstacles: null\n"
             "  rocks: [{rock_class: ejecta_block, position_m: [0.26, 0.8], size_m: 0.8, burial: 0}]")
    path = _scene_file(tmp_path, scene_dir, world=world, width=320, speed=0.1)
    text = path.read_text().replace("drive: steady}", "drive: steady, frame_rate_hz: 8}").replace(
        "laser_spp: 64", "laser_spp: 1024")
    # Three beams 6 deg apart (about 20 px in the image); no protocol, so the
    # still frames have no shutter blur of their own.
    text += ("projectors: [{name: laser, beams: {layout: row, count: 3, inter_beam_angle_deg: 6.0}}]\n"
             "protocol: null\n")
    path.write_text(text)
    code, out = _run(path, "-o", tmp_path / "still", "--frames", 5, "--exr")
    assert code == 0, out
    still = [read_passes_exr(tmp_path / "still" / "frames" / f"{i:06d}.exr")["laser_laser"].astype(float)
             for i in range(5)]
    blurred = {}
    for method in ("subframes", "image"):
        code, out = _run(path, "-o", tmp_path / method, "--frames", 1, "--exr", "--motion-blur-s", 0.5,
                         "--motion-method", method)
        assert code == 0, out
        blurred[method] = read_passes_exr(tmp_path / method / "frames" / "000000.exr")["laser_laser"].astype(float)

    def moments(img, lo, hi):
        """Energy, u and v centroids and u variance of the light in columns lo..hi."""
        part = np.zeros_like(img)
        part[:, lo:hi] = img[:, lo:hi]
        vv, uu = np.mgrid[0:img.shape[0], 0:img.shape[1]] + 0.5
        e = part.sum()
        mu, mv = (part * uu).sum() / e, (part * vv).sum() / e
        return e, mu, mv, (part * (uu - mu) ** 2).sum() / e

    # Each dot's columns: from midway to its left neighbour to midway to its
    # right one, over where it is in every frame.
    first = [moments(still[0], a, b) for a, b in ((0, 190), (190, 215), (215, 320))]
    assert all(m[0] > 0 for m in first)
    u0 = np.array([m[1] for m in first])
    assert np.all(np.diff(u0) > 15)
    edges = [0, *((u0[:-1] + u0[1:]) / 2 + 3.5).round().astype(int), 320]
    weights = np.array([1, 4, 2, 4, 1]) / 12  # Simpson's rule over t = 0, T/4, ..., T
    for k in range(3):
        lo, hi = edges[k], edges[k + 1]
        e, mu, mv, var = np.array([moments(img, lo, hi) for img in still]).T
        slide = mu[-1] - mu[0]
        assert 5 < slide < 10, (k, mu)  # the dot climbs the face: to the right, ~7 px
        assert np.all(np.diff(mu) > 0) and np.ptp(mv) < 0.2  # along its row, steadily
        energy = (weights * e).sum()
        centroid = (weights * e * mu).sum() / energy
        spread = (weights * e * (var + (mu - centroid) ** 2)).sum() / energy
        for method, (px, rel) in {"subframes": (0.1, 0.04), "image": (0.3, 0.06)}.items():
            be, bmu, bmv, bvar = moments(blurred[method], lo, hi)
            assert be == pytest.approx(energy, rel=0.01), (method, k, be, energy, e)
            assert abs(bmu - centroid) < px, (method, k, bmu, centroid, mu)
            assert abs(bmv - mv.mean()) < 0.2, (method, k)
            assert bvar == pytest.approx(spread, rel=rel), (method, k, bvar, spread, var)
            # The smear itself: about L^2 / 12 on top of the still dots'
            # spread (the slide speeds up a little as the face comes closer).
            assert bvar - (weights * var).sum() == pytest.approx(slide**2 / 12, rel=0.1), (method, k)


@pytest.mark.parametrize("slope_azimuth_deg", [0, 180])
def test_motion_blur_on_a_slope_the_rover_climbs_leaves_the_dots_still(renderer, tmp_path, scene_dir,
                                                                        slope_azimuth_deg):
    """The rover stands on a 10 deg plane (its pose follows it: pitched),
    so as it drives the rig keeps its height and attitude above the plane
    and the dots keep their pixels: a blurred frame's dots sit where the
    still frame's do. Driving horizontally instead (the rig leaving or
    entering the plane by 0.3 m x sin 10 deg = 5 cm over the exposure)
    moves them by about 2 px."""
    from scipy.signal import find_peaks

    from slsim.products.io import read_passes_exr

    world = "  terrain_mesh: null\n  obstacles: null\n  rocks: []"
    path = _scene_file(tmp_path, scene_dir, world=world, width=320, speed=0.3)
    # 256 spp: each dot is a fifth of a pixel here, and at 64 the frame's
    # dot energy carried 3 % of Monte Carlo noise at a 0.75 mm waist, the
    # sum's tolerance (0.2 % at 256).
    text = path.read_text()
    assert "laser_spp: 64" in text
    path.write_text(text.replace("laser_spp: 64", "laser_spp: 256")
                    + f"terrain: {{slope_deg: 10, slope_azimuth_deg: {slope_azimuth_deg}}}\n"
                    "protocol: null\n")
    for name, extra in (("still", []), ("blur", ["--motion-blur-s", 1.0])):
        code, out = _run(path, "-o", tmp_path / name, "--frames", 1, "--exr", *extra)
        assert code == 0, out
    still, blur = (read_passes_exr(tmp_path / n / "frames" / "000000.exr")["laser_laser"].astype(float)
                   for n in ("still", "blur"))
    vv, uu = np.mgrid[0:still.shape[0], 0:still.shape[1]] + 0.5
    for img in (still, blur):
        assert img.sum() > 0
    # Each dot's centroid in a 5-column window around the still frame's
    # column peaks (the dots are 5 px apart at this size). The whole
    # frame's centroid is no measure: at 64 spp each sub-pixel dot's
    # energy carries Monte Carlo noise, which reweights the 11 dots (0.3 px
    # at a 0.75 mm waist, 0.01 px at 1,024 spp); per dot it cancels.
    columns = still.sum(axis=0)
    peaks, _ = find_peaks(columns, distance=3, height=0.1 * columns.max())
    assert len(peaks) == 11
    boxes = [(slice(None), slice(p - 2, p + 3)) for p in peaks]
    centroids = lambda img: np.array([[(img[b] * uu[b]).sum(), (img[b] * vv[b]).sum()] / img[b].sum()  # noqa: E731
                                      for b in boxes])
    # The bug this guards against moved them by 1.05 px. What is left was
    # 0.007 px per dot at 256 spp (0.025 at 64, at a 0.75 or a 1.5 mm
    # waist): 0.1 px keeps a four-fold margin over the worse.
    assert np.abs(centroids(blur) - centroids(still)).max() < 0.1
    assert blur.sum() == pytest.approx(still.sum(), rel=0.03)


def test_a_sunlit_frame_does_not_depend_on_the_regions_made_before_it(renderer, tmp_path, scene_dir):
    """Lunar day, frames 4 m apart (two per 8 m world segment): frame 3 made
    by a fresh process state equals frame 3 made after frames 0-2 had their
    regions built and swapped in (the Sun's shadow rays follow the region)."""
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker

    scene = load_scene(_scene_file(tmp_path, scene_dir, base="lunar_polar_day", speed=2.0))
    request = DatasetRequest(frames=4, seed=9, exr=True)
    walked = FrameMaker(scene, request)
    for i in range(3):
        walked.make(i)
    record_a, payload_a = walked.make(3)
    record_b, payload_b = FrameMaker(scene, request).make(3)
    assert json.dumps(record_a, sort_keys=True, default=str) == json.dumps(record_b, sort_keys=True, default=str)
    assert np.array_equal(payload_a["frame"][1][0], payload_b["frame"][1][0])
    passes_a, passes_b = payload_a["passes"][1][0], payload_b["passes"][1][0]
    assert all(np.array_equal(passes_a[k], passes_b[k]) for k in passes_a)  # the e-/s passes, bit for bit


@pytest.mark.slow
def test_two_dask_workers_give_the_same_bytes_as_one_process(renderer, tmp_path, scene_dir):
    """Frames 4 m apart (two per 8 m world segment): the workers build and
    swap regions in their own order, the bytes are those of one process."""
    pytest.importorskip("distributed")
    scene = _scene_file(tmp_path, scene_dir, speed=2.0)
    assert _run(scene, "-o", tmp_path / "one", "--frames", 4, "--seed", 5)[0] == 0
    code, out = _run(scene, "-o", tmp_path / "two", "--frames", 4, "--seed", 5, "--workers", 2)
    assert code == 0, out
    assert _files(tmp_path / "two") == _files(tmp_path / "one")


@pytest.mark.slow
def test_a_running_scheduler_takes_the_frames(renderer, tmp_path, scene_dir):
    distributed = pytest.importorskip("distributed")
    scene = _scene_file(tmp_path, scene_dir)
    assert _run(scene, "-o", tmp_path / "one", "--frames", 2, "--seed", 6)[0] == 0
    import drjit as dr

    from slsim.camera import noise

    threads = (dr.thread_count(), noise.THREADS)
    try:
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                      dashboard_address=None) as cluster:
            code, out = _run(scene, "-o", tmp_path / "remote", "--frames", 2, "--seed", 6,
                             "--scheduler", cluster.scheduler_address)
        # The worker (in this process) ran with its own single thread.
        assert (dr.thread_count(), noise.THREADS) == (1, 1)
    finally:
        dr.set_thread_count(threads[0])
        noise.THREADS = threads[1]
    assert code == 0, out
    assert _files(tmp_path / "remote") == _files(tmp_path / "one")


def test_coco_export_of_a_finished_set(renderer, tmp_path, scene_dir):
    scene = _scene_file(tmp_path, scene_dir)
    code, out = _run(scene, "-o", tmp_path / "set", "--frames", 3)
    assert code == 0, out
    code, out = _run("export", tmp_path / "set", "--coco", tmp_path / "coco.json")
    assert code == 0, out
    coco = json.loads((tmp_path / "coco.json").read_text())
    records = [json.loads(line) for line in (tmp_path / "set" / "labels.jsonl").read_text().splitlines()]
    assert [c["name"] for c in coco["categories"]] == ["clear", "hazard"]
    assert len(coco["categories"][0]["keypoints"]) == 11
    assert len(coco["images"]) == len(coco["annotations"]) == 3
    for ann, rec in zip(coco["annotations"], records):
        kp = np.array(ann["keypoints"]).reshape(-1, 3)
        assert kp.tolist() == rec["dots"]["laser_laser"]["keypoints"]
        assert ann["num_keypoints"] == int((kp[:, 2] > 0).sum())
        assert coco["categories"][ann["category_id"] - 1]["name"] == ("hazard" if rec["hazard"]["hazard"] else "clear")
        seen = kp[kp[:, 2] > 0]
        assert ann["bbox"][0] == pytest.approx(seen[:, 0].min()) and ann["bbox"][2] >= 0
    code, out = _run("export", tmp_path / "nothing", "--coco", tmp_path / "c.json")
    assert code == 2 and "not an slsim set" in out


def _night_makers(tmp_path, scene_dir, world):
    from slsim.config import load_scene
    from slsim.pipeline.dataset import DatasetRequest, FrameMaker

    scene = load_scene(_scene_file(tmp_path, scene_dir, world=world))
    makers = {}
    for lit in (True, False):
        makers[lit] = FrameMaker(scene, DatasetRequest(frames=50, seed=3))
        makers[lit].lit_regions = lit
    return scene, makers


def test_a_night_region_gives_the_frames_of_the_whole_region(renderer, tmp_path, scene_dir):
    """Night frames built on the ground their beams can light alone: the
    passes, dot truth and labels of 46 frames over two segments (rocks,
    obstacles, a hole whose floor lies beyond the swath, a swap) equal
    those of the whole region's world, from a few times fewer triangles."""
    from slsim.pipeline.dataset import segment_of

    world = GRAVEL.replace("rock_field: {density_per_m2: 0}", "rock_field: {density_per_m2: 1.0}").replace(
        "obstacles: null", "obstacles: {share: 0.35}")
    # The dots of frames 5-12 fall into a hole and meet its floor and far
    # wall well beyond the swath.
    world += "\n  holes: [{position_m: [0.0, 3.0], diameter_m: 0.8, depth_m: 0.4}]"
    scene, makers = _night_makers(tmp_path, scene_dir, world)
    assert makers[True].lit_regions
    triangles, hazards = {True: [], False: []}, []
    for i in range(46):
        frames = {}
        for lit, maker in makers.items():
            frames[lit] = maker.render(i)
            if i in (0, 45):
                triangles[lit].append(sum(s.primitive_count() for s in maker.rs.scene.shapes()))
        a, b = frames[True], frames[False]
        assert a.record == b.record, i  # dot truth (positions, hits, objects) and the hazard label
        for name in a.passes:
            scale = max(float(b.passes[name].max()), 1.0)
            assert np.max(np.abs(a.passes[name] - b.passes[name])) <= 1e-5 * scale, (i, name)
        hazards.append(a.record["hazard"]["hazard"])
    assert segment_of(scene.traverse, 45) == 1
    assert any(hazards) and not all(hazards)
    # Each frame's polygon holds its dots' hits a beam core away from its edge.
    from slsim.pipeline.lit_region import lit_region

    maker, in_hole = makers[True], 0
    for i in range(4, 14):
        beams = maker.render(i).record["dots"]["laser_laser"]["beams"]
        hits = np.array([b["hit_m"][:2] for b in beams if b["hit"]])
        in_hole += sum(b["class"] == "hole" for b in beams)
        still = [(maker.rover(i), scene.traverse.speed_m_per_s)]
        polygon = lit_region(scene, maker.body_pose, still, None).polygons[0]
        assert _inset_m(polygon, hits).min() >= 0.02, i
    assert in_hole > 5
    assert all(t_lit * 2 < t_full for t_lit, t_full in zip(triangles[True], triangles[False])), triangles


def _inset_m(polygon, points):
    """Distance of each point inside a convex polygon to its nearest edge
    (negative outside), whichever the polygon's sense."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.hypot(*edges.T)[:, None]
    d = np.einsum("ek,pek->pe", normals, points[:, None, :] - polygon[None])
    centre = np.einsum("ek,ek->e", normals, polygon.mean(axis=0) - polygon)
    return (d * np.sign(centre)).min(axis=1)


def test_a_deep_hole_or_ambient_light_builds_the_whole_region(renderer, tmp_path, scene_dir):
    """The night region holds only while no ground under it lies deeper
    than the floor its beams are followed to: a 0.8 m hole where the dots
    land gives the whole region's world. Sunlit frames, and sets asking for
    per-pixel truth, always see the whole region."""
    from slsim.config import load_scene
    from slsim.pipeline.lit_region import FLOOR_DEPTH_M, beams_only

    assert FLOOR_DEPTH_M < 0.8
    world = GRAVEL + "\n  holes: [{position_m: [0.0, 1.1], diameter_m: 0.3, depth_m: 0.8}]"
    _, makers = _night_makers(tmp_path, scene_dir, world)
    counts = {}
    for lit, maker in makers.items():
        maker.enter(0)
        counts[lit] = sum(s.primitive_count() for s in maker.rs.scene.shapes())
    assert counts[True] == counts[False]
    night = load_scene(_scene_file(tmp_path, scene_dir))
    day = load_scene(_scene_file(tmp_path, scene_dir, base="bumper_day_1p2m"))
    assert beams_only(night, truth_images=False)
    assert not beams_only(night, truth_images=True) and not beams_only(day, truth_images=False)


def test_world_seed_changes_the_world_and_seed_only_the_noise(renderer, tmp_path, scene_dir):
    """--seed keeps the terrain and poses (the scene's world.seed);
    --world-seed replaces world.seed: another ground under the same rig."""
    scene = _scene_file(tmp_path, scene_dir)
    runs = {"a": ["--seed", 1], "b": ["--seed", 2], "c": ["--seed", 1, "--world-seed", 9]}
    for name, extra in runs.items():
        code, out = _run(scene, "-o", tmp_path / name, "--frames", 2, *extra)
        assert code == 0, out
    records = {n: [json.loads(line) for line in (tmp_path / n / "labels.jsonl").read_text().splitlines()]
               for n in runs}
    hits = {n: [b["hit_m"] for r in recs for b in r["dots"]["laser_laser"]["beams"]] for n, recs in records.items()}
    assert hits["a"] == hits["b"]  # same ground, same poses
    assert hits["a"] != hits["c"]  # another terrain under the dots
    ident = json.loads((tmp_path / "c" / "dataset.json").read_text())["identity"]
    assert ident["scene"]["world"]["seed"] == 9
    code, out = _run(scene, "-o", tmp_path / "d", "--frames", 2, "--world-seed", -1)
    assert code == 2 and "--world-seed: must be >= 0" in out
