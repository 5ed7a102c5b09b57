"""Location maps and spot identification ([SEED001] Sec III).

**Location maps.** Each beam's spot can only appear where its calibrated
line (Eq. 16) images over the working depth range: a trajectory on an
epipolar line. Its map is every pixel within the spot's radius of that
trajectory, dilated by ``dilate_px`` (2 px in the paper) for errors. A
spot whose centroid lies in exactly one map is that beam's.

**Where maps overlap.** The paper designs its grids so they do not; a
grid whose rows lie along the baseline shares one epipolar line per row,
and its beams' maps overlap along it. Identification then uses two
constraints:

1. *Order.* Along an epipolar line the spots keep their beams' order
   (as in stereo, unless the depth jumps by more than the beam spacing
   between neighbouring spots). The spots of a group of overlapping maps
   are given to its beams by every increasing assignment that respects
   map membership (missing spots leave gaps); a full row has exactly one.
   Neighbouring pieces of one spot -- split by the shadow of a step
   (Fig. 15) -- may share a beam; their centroid is then their combined
   one (Eq. 9-10's moments add); a spot as bright as two may be two
   neighbours' spots run together (a rim 2 mm proud moves a spot 50 px,
   onto its neighbour) and take both their beams, unranged. Assignments
   that give the most beams a spot, with the fewest spots left out, are
   kept.
2. *Surface.* Of several assignments, the one whose triangulated points
   lie nearest the planes of their neighbours in the image, and that leaves
   no beam without a spot where the surface puts it inside the image, is
   chosen; a choice with too little margin is flagged ``ambiguous``,
   never silently trusted.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from slsim.perception.pixl_instrument import PixlCalibration, fit_plane
from slsim.perception.pixl_spots import Spot
from slsim.physics.optics import CameraModel

#: Status of each spot's identification: its beam is the only one its
#: map allows (``unique``), the only one in order (``ordered``), chosen by
#: the surface (``plane``) or not sure (``ambiguous``); or it is left out
#: (``stray``: a spot too many in its maps; ``outside``: in no map); or
#: it is two neighbouring beams' spots run together (``blended``: relief
#: moved one onto the other), present but not rangeable.
STATUSES = ("unique", "ordered", "plane", "ambiguous", "blended", "stray", "outside")
#: A spot this many times brighter than the frame's typical spot may be
#: two spots run together.
BLEND_SIGNAL = 1.6
#: Pieces of one spot may lie this many spot radii apart, edge to edge
#: (the 0.93 mm step of Fig. 15 shadows 0.7 mm of the lower side: 18 px,
#: 2 radii, at 53 mm).
MERGE_RADII = 2.5
#: Most assignments tried per group of overlapping maps, and jointly.
MAX_HYPOTHESES = 4096


@dataclass(frozen=True)
class LocationMaps:
    """One boolean map (H, W) per beam, the trajectories they were drawn
    from (raw pixels, (beams, samples, 2)), and the overlapping pairs with
    their shared pixel counts."""

    maps: np.ndarray
    trajectories_px: np.ndarray
    overlaps: dict[tuple[int, int], int]
    radius_px: float

    def members(self, centroid_px: np.ndarray) -> np.ndarray:
        """Beams whose maps hold the (raw) pixel of ``centroid_px``."""
        x, y = np.floor(np.asarray(centroid_px, float)).astype(int)
        h, w = self.maps.shape[1:]
        if not (0 <= x < w and 0 <= y < h):
            return np.zeros(0, int)
        return np.flatnonzero(self.maps[:, y, x])

    def groups(self) -> list[list[int]]:
        """Beams joined by overlapping maps (connected components)."""
        n = len(self.maps)
        parent = list(range(n))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, j in self.overlaps:
            parent[root(i)] = root(j)
        out: dict[int, list[int]] = {}
        for i in range(n):
            out.setdefault(root(i), []).append(i)
        return list(out.values())

    def report(self) -> dict:
        return {"beams": int(len(self.maps)), "radius_px": self.radius_px,
                "overlapping_pairs": len(self.overlaps),
                "overlaps": [{"beams": [int(i), int(j)], "pixels": int(n)} for (i, j), n in sorted(self.overlaps.items())],
                "groups": self.groups()}


def location_maps(calibration: PixlCalibration, camera: CameraModel, dilate_px: float = 2.0,
                  depth_range_m: tuple[float, float] | None = None, samples: int = 400) -> LocationMaps:
    """Every beam's location map (module doc) over ``depth_range_m``
    (default: the calibrated range): the trajectory of its spot, distorted
    onto the raw image, widened by the spot radius plus ``dilate_px``."""
    z0, z1 = depth_range_m or calibration.depth_range_m
    depths = np.linspace(z0, z1, samples)
    h, w = camera.height_px, camera.width_px
    radius = calibration.spot_radius_px + dilate_px
    maps, trajectories = [], []
    for k in range(len(calibration.beams)):
        uv = camera.distort(calibration.project(k, depths))
        trajectories.append(uv)
        line = np.zeros((h, w), bool)
        # Dense enough that the polyline's pixels touch: resample at 0.5 px.
        seg = np.hypot(*np.diff(uv, axis=0).T)
        t = np.concatenate([[0], np.cumsum(seg)])
        fine = np.linspace(0, t[-1], max(int(t[-1] / 0.5), 2))
        px = np.column_stack([np.interp(fine, t, uv[:, 0]), np.interp(fine, t, uv[:, 1])])
        ix, iy = np.floor(px[:, 0]).astype(int), np.floor(px[:, 1]).astype(int)
        ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        line[iy[ok], ix[ok]] = True
        if not line.any():
            maps.append(line)
            continue
        maps.append(ndimage.distance_transform_edt(~line) <= radius)
    maps = np.array(maps)
    overlaps = {}
    for i, j in itertools.combinations(range(len(maps)), 2):
        n = int(np.count_nonzero(maps[i] & maps[j]))
        if n:
            overlaps[(i, j)] = n
    return LocationMaps(maps, np.array(trajectories), overlaps, radius)


@dataclass(frozen=True)
class Identification:
    """Beam of each spot (-1: none; a blended spot's first beam), each
    spot's status (:data:`STATUSES`), the beams no spot was given to and
    the blended spots' beam pairs."""

    beam_of_spot: np.ndarray
    status: tuple[str, ...]
    missing_beams: tuple[int, ...]
    blends: dict = None

    @property
    def trusted(self) -> np.ndarray:
        """Spots whose beam is known without doubt (not ambiguous or outside)."""
        return np.array([s in ("unique", "ordered", "plane") for s in self.status], bool)


def _along(maps: LocationMaps, beams: list[int]) -> np.ndarray:
    """The direction the group's trajectories run (unit 2-vector)."""
    d = np.concatenate([np.diff(maps.trajectories_px[b][[0, -1]], axis=0) for b in beams])
    v = d.sum(axis=0)
    return v / max(np.hypot(*v), 1e-12)


def _box_gap_px(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    """Distance between two boxes (y0, y1, x0, x1) [px]; 0 if they overlap."""
    gy = max(0, a[0] - b[1], b[0] - a[1])
    gx = max(0, a[2] - b[3], b[2] - a[3])
    return float(np.hypot(gx, gy))


def _assignments(spot_members: list[set[int]], beams_sorted: list[int], boxes: list,
                 signals: np.ndarray, merge_px: float, spot_signal: float) -> list[tuple[int, ...]]:
    """Every increasing assignment of spots (in order) to beams (in order),
    each spot to a beam whose map holds it; a spot may share its
    predecessor's beam (pieces of one spot: boxes less than ``merge_px``
    apart, together no brighter than 1.5 typical spots, ``spot_signal``)
    or be left out (-1). Kept: those giving the most beams a spot, then with the
    fewest spots left out, then leaving out the least signal."""
    order = {b: i for i, b in enumerate(beams_sorted)}
    best: list[tuple[int, ...]] = []
    best_key = (-1, 0, 0.0)

    def walk(j: int, last: int, chosen: tuple[int, ...], prev: int):
        nonlocal best, best_key
        # Prune: even two beams for every spot left cannot reach the best.
        if (sum(1 if isinstance(c, int) and c >= 0 else 2 * (not isinstance(c, int)) for c in chosen)
                + 2 * (len(spot_members) - j)) < best_key[0]:
            return
        if j == len(spot_members):
            beams = [c for c in chosen if not isinstance(c, int)]
            key = (len({c for c in chosen if isinstance(c, int) and c >= 0}) + 2 * len(beams),
                   -sum(c == -1 for c in chosen),
                   -round(float(sum(signals[i] for i, c in enumerate(chosen) if c == -1)), 6))
            if key > best_key:
                best, best_key = [chosen], key
            elif key == best_key and len(best) < MAX_HYPOTHESES:
                best.append(chosen)
            return
        for b in sorted(spot_members[j], key=order.get):
            if order[b] > last:
                walk(j + 1, order[b], chosen + (b,), j)
                nxt = order[b] + 1
                if signals[j] >= BLEND_SIGNAL * spot_signal and nxt < len(beams_sorted):
                    walk(j + 1, nxt, chosen + ((b, beams_sorted[nxt]),), -1)
            elif (prev >= 0 and chosen[prev] == b and isinstance(b, int) and chosen.count(b) == 1
                  and _box_gap_px(boxes[j], boxes[prev]) <= merge_px
                  and signals[j] + signals[prev] <= 1.5 * spot_signal):
                walk(j + 1, last, chosen + (b,), j)
        walk(j + 1, last, chosen + (-1,), prev)  # a stray spot, left out

    walk(0, -1, (), -1)
    return best


def identify(spots: list[Spot], maps: LocationMaps, calibration: PixlCalibration,
             margin: float = 4.0) -> Identification:
    """Give each spot its beam (module doc). An assignment chosen by the
    plane is ``plane`` when the next best fits at least ``margin`` times
    worse (sum of squared distances), else ``ambiguous``."""
    n = len(spots)
    beam_of = -np.ones(n, int)
    status = ["outside"] * n
    members = [set(maps.members(s.centroid_px).tolist()) for s in spots]
    open_groups = []  # (spot indices, hypotheses) still to choose
    blends: dict[int, tuple[int, int]] = {}
    typical = float(np.median([s.signal_dn for s in spots])) if spots else 0.0
    for group in maps.groups():
        g = set(group)
        idx = [j for j in range(n) if members[j] and members[j] <= g]
        if not idx:
            continue
        along = _along(maps, group)
        mid = maps.trajectories_px[:, maps.trajectories_px.shape[1] // 2]
        beams_sorted = sorted(group, key=lambda b: float(mid[b] @ along))
        idx.sort(key=lambda j: float(spots[j].centroid_px @ along))
        signals = np.array([spots[j].signal_dn for j in idx])
        hyps = _assignments([members[j] for j in idx], beams_sorted, [spots[j].box for j in idx], signals,
                            MERGE_RADII * calibration.spot_radius_px, typical)
        if len(hyps) == 1:
            for j, b in zip(idx, hyps[0]):
                _assign(j, b, ("unique" if len(group) == 1 else "ordered"), beam_of, status, blends)
        else:
            open_groups.append((idx, hyps))
    rows_seen = sum(1 for group in maps.groups() if any(b in group for b in beam_of[beam_of >= 0])) + len(open_groups)
    if open_groups and rows_seen < 2:
        # One epipolar line alone: every assignment's points lie in its
        # epipolar plane, so no surface can choose between them.
        for idx, hyps in open_groups:
            for j, b in zip(idx, hyps[0]):
                _assign(j, b, "ambiguous", beam_of, status, blends)
    elif open_groups:
        _choose_by_surface(spots, calibration, beam_of, status, blends, open_groups, margin, maps.maps.shape[1:])
    found = set(beam_of[beam_of >= 0].tolist()) | {b for pair in blends.values() for b in pair}
    missing = tuple(b for b in range(len(calibration.beams)) if b not in found)
    return Identification(beam_of, tuple(status), missing, blends)


def _assign(j: int, b, label: str, beam_of, status, blends) -> None:
    """Give spot ``j`` beam ``b`` (an int, -1, or a blended pair) with ``label``."""
    if isinstance(b, tuple):
        beam_of[j], status[j], blends[j] = b[0], "blended", b
    else:
        beam_of[j], status[j] = b, (label if b >= 0 else "stray")


def _ranged(pair) -> bool:
    """A (spot, beam) pair whose spot can be triangulated on one beam."""
    return isinstance(pair[1], (int, np.integer)) and pair[1] >= 0


def merged_centroids(spots: list[Spot], members: list[int], undistorted: bool = False) -> np.ndarray:
    """The centroid [px] of several pieces of one spot: their signal-weighted
    mean, which is Eq. 9-10 over their union (of the raw centroids, or of
    the undistorted ones: the distortion is linear over a spot)."""
    w = np.array([spots[j].signal_dn for j in members])
    c = np.array([spots[j].undistorted_px if undistorted else spots[j].centroid_px for j in members])
    return (w[:, None] * c).sum(axis=0) / max(w.sum(), 1e-300)


#: A point's distance from its neighbours' plane counts up to this much
#: (neighbours across an edge say little about it).
DEPTH_CAP_M = 5.0e-3


#: Each point is checked against the plane of this many nearest others.
NEIGHBOURS = 4


class _Surface:
    """Scores a whole frame's assignment (spots to beams) by how well it
    explains the frame: each beam's point against the plane through its
    :data:`NEIGHBOURS` nearest other ranged beams in the image (squared
    distance, capped at :data:`DEPTH_CAP_M`; a tilted surface costs
    nothing),
    plus a capped penalty for each beam left without a spot although the
    surface through the ranged points puts its spot inside the image (a
    consistently shifted row explains its spots as well as the true one,
    but not its empty places). Points are triangulated once per (spot,
    beam) pair."""

    def __init__(self, spots, calibration: PixlCalibration, image_shape: tuple[int, int]):
        self.spots, self.calibration = spots, calibration
        self.h, self.w = image_shape
        self.cache: dict[tuple, np.ndarray] = {}

    def point(self, beam: int, js: tuple[int, ...]) -> np.ndarray:
        key = (beam, js)
        if key not in self.cache:
            uv = (self.spots[js[0]].undistorted_px if len(js) == 1 else
                  merged_centroids(self.spots, list(js), undistorted=True))
            self.cache[key] = self.calibration.triangulate(beam, uv)[0]
        return self.cache[key]

    def cost(self, pairs: list, beams_of_interest: list[int]) -> tuple[float, float]:
        """(depth disagreement, penalty) [m^2] of the ranged ``pairs`` (spot,
        beam), the penalty counted for ``beams_of_interest`` without a spot."""
        by_beam: dict[int, list[int]] = {}
        for j, b in pairs:
            by_beam.setdefault(int(b), []).append(j)
        if len(by_beam) < 3:
            return float("inf"), 0.0
        pts = np.array([self.point(b, tuple(js)) for b, js in by_beam.items()])
        pos = np.array([np.mean([self.spots[j].centroid_px for j in js], axis=0) for js in by_beam.values()])
        d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        np.fill_diagonal(d, np.inf)
        near = np.argsort(d, axis=1)[:, :NEIGHBOURS]
        # Each point against the plane of its nearest neighbours (one batched
        # SVD); neighbours in a line give their mean depth instead.
        others = pts[near]
        centre = others.mean(axis=1)
        sv, vt = np.linalg.svd(others - centre[:, None], full_matrices=False)[1:]
        r = np.einsum("ij,ij->i", pts - centre, vt[:, 2])
        flat = sv[:, 1] <= 1e-9 * np.maximum(sv[:, 0], 1e-300)
        r = np.where(flat, pts[:, 2] - centre[:, 2], r)
        cost = float(np.sum(np.minimum(r * r, DEPTH_CAP_M**2)))
        penalty = 0.0
        try:
            plane = fit_plane(pts)
        except ValueError:
            return cost, penalty
        for b in beams_of_interest:
            if b in by_beam:
                continue
            line = self.calibration.beams[b]
            t = (plane.centroid_m - line.origin_m) @ plane.normal / (line.direction @ plane.normal)
            z = (line.origin_m + t * line.direction)[2]
            if not z > 0:
                continue
            u, v = self.calibration.project(b, z)[0]
            r = self.calibration.spot_radius_px
            if r <= u <= self.w - r and r <= v <= self.h - r:
                penalty += DEPTH_CAP_M**2
        return cost, penalty


def _choose_by_surface(spots, calibration, beam_of, status, blends, open_groups, margin,
                     image_shape) -> None:
    """Choose every open group's assignment by the frame's total cost
    (:class:`_Surface`): all combinations when they are few, else
    coordinate descent from several starts. A spot is sure when every
    assignment whose cost is within (``margin`` - 1) x the best one's depth
    disagreement of the best gives it the same beam."""
    surface = _Surface(spots, calibration, image_shape)
    fixed = [(j, int(b)) for j, b in enumerate(beam_of) if b >= 0 and j not in blends]
    groups = [[list(zip(idx, h)) for h in hyps] for idx, hyps in open_groups]
    # The beams some assignment of an open group gives a spot: the ones
    # another may leave empty in view (fixed beams always have theirs).
    interest = sorted(set().union(*(_beams_of(h) for g in groups for h in g)))

    def total(pick) -> tuple[float, float]:
        pairs = fixed + [p for gi, k in enumerate(pick) for p in groups[gi][k] if _ranged(p)]
        return surface.cost(pairs, interest)

    combos = int(np.prod([len(g) for g in groups], dtype=float))
    scored: dict[tuple, float] = {}
    if combos <= MAX_HYPOTHESES:
        for pick in itertools.product(*[range(len(g)) for g in groups]):
            scored[pick] = total(pick)
    else:
        for start in np.linspace(0, 1, 5):
            pick = [int(round(start * (len(g) - 1))) for g in groups]
            for _ in range(3):
                before = list(pick)
                for gi, g in enumerate(groups):
                    trial = {}
                    for k in range(len(g)):
                        cand = tuple(pick[:gi] + [k] + pick[gi + 1:])
                        if cand not in scored:
                            scored[cand] = total(cand)
                        trial[cand] = sum(scored[cand])
                    pick = list(min(trial, key=trial.get))
                if pick == before:
                    break
    best = min(scored, key=lambda p: sum(scored[p]))
    depth, penalty = scored[best]
    limit = depth + penalty + (margin - 1) * max(depth, 1e-12)
    rivals = [p for p, c in scored.items() if np.isfinite(sum(c)) and sum(c) <= limit]
    for gi, g in enumerate(groups):
        for pos, (j, b) in enumerate(g[best[gi]]):
            sure = np.isfinite(depth) and all(g[r[gi]][pos][1] == b for r in rivals)
            _assign(j, b, "plane" if sure else "ambiguous", beam_of, status, blends)


def _beams_of(assignment) -> set[int]:
    out = set()
    for _, b in assignment:
        out.update(b if isinstance(b, tuple) else (b,))
    return {b for b in out if b >= 0}
