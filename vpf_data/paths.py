"""Paths: ordered 2-D waypoints at a fixed altitude, their statistics, the registry, file loading.

    vpf-data paths                                   # registered paths as JSON
    from vpf_data.paths import get_path; get_path("path1").distance

A path's statistics follow the paper (Sec. 3.4 / Table 1):
  distance             = sum of the segment lengths,
  sum of angle change  = sum over successive segments of |wrap(heading_{i+1} - heading_i)|.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np
import yaml

from vpf_data.geometry import bearing, point_segment_distance, segments_intersect, wrap_to_pi


class PathError(ValueError):
    """A path (file or definition) is unusable; the message names the source and the problem."""


@dataclass(frozen=True)
class Path:
    name: str
    scene: str
    waypoints: np.ndarray = field(repr=False)  # (N, 2) float64, metres
    altitude: float = 2.5  # flight altitude above z = 0, metres
    start_heading: float | None = None  # rad; None = bearing of the first segment
    source: str = "<registry>"  # where it came from, for error messages

    def __post_init__(self):
        wp = np.asarray(self.waypoints, dtype=np.float64)
        object.__setattr__(self, "waypoints", wp)
        problem = waypoint_problem(wp)
        if problem:
            raise PathError(f"{self.source}: {problem}")

    @property
    def heading0(self) -> float:
        """The drone's heading at the start."""
        if self.start_heading is not None:
            return float(wrap_to_pi(self.start_heading))
        return bearing(self.waypoints[0], self.waypoints[1])

    @property
    def segment_lengths(self) -> np.ndarray:
        return np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)

    @property
    def segment_headings(self) -> np.ndarray:
        d = np.diff(self.waypoints, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    @property
    def distance(self) -> float:
        return float(self.segment_lengths.sum())

    @property
    def sum_angle_change(self) -> float:
        return float(np.abs(wrap_to_pi(np.diff(self.segment_headings))).sum())

    def crosses_itself(self) -> bool:
        wp = self.waypoints
        return any(
            segments_intersect(wp[i], wp[i + 1], wp[j], wp[j + 1])
            for i in range(len(wp) - 1) for j in range(i + 2, len(wp) - 1)
        )

    def min_return_distance(self, arc_gap: float = 30.0, spacing: float = 0.5) -> float:
        """Closest approach between two places on the path at least `arc_gap` metres apart along it.

        Small values mean the path comes back near itself, where one image would need two
        different answers: the method cannot tell two visits of one place apart.
        """
        pts, arc = resample(self.waypoints, spacing)
        best = math.inf
        for i in range(len(pts)):
            far = arc - arc[i] >= arc_gap
            if far.any():
                best = min(best, float(np.linalg.norm(pts[far] - pts[i], axis=1).min()))
        return best

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "scene": self.scene,
            "waypoints": [[round(float(x), 4), round(float(y), 4)] for x, y in self.waypoints],
            "altitude_m": self.altitude,
            "start_heading_rad": self.heading0,
            "n_waypoints": len(self.waypoints),
            "distance_m": round(self.distance, 4),
            "sum_angle_change_rad": round(self.sum_angle_change, 4),
        }


def waypoint_problem(wp: np.ndarray) -> str | None:
    """Why an (N, 2) waypoint array is not a path, or None."""
    if wp.ndim != 2 or wp.shape[1] != 2:
        return f"waypoints must be an (N, 2) array of x, y, got shape {wp.shape}"
    if len(wp) < 2:
        return f"a path needs at least two waypoints, got {len(wp)}"
    bad = np.flatnonzero(~np.isfinite(wp).all(axis=1))
    if bad.size:
        return f"waypoint {bad[0]} is not a finite number: {wp[bad[0]].tolist()}"
    for i in range(len(wp) - 1):
        if np.linalg.norm(wp[i + 1] - wp[i]) < 1e-6:
            return f"waypoints {i} and {i + 1} coincide at {wp[i].tolist()} (zero-length segment)"
    for i in range(len(wp)):
        for j in range(i + 2, len(wp)):
            if np.linalg.norm(wp[j] - wp[i]) < 1e-6:
                return f"waypoint {j} duplicates waypoint {i} at {wp[i].tolist()}"
    return None


def resample(waypoints: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every `spacing` metres along the polyline, and their arc length."""
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    arc = np.arange(0.0, cum[-1] + 1e-9, spacing)
    pts = np.stack([np.interp(arc, cum, waypoints[:, k]) for k in range(2)], axis=1)
    return pts, arc


def turtle(start, heading: float, moves: list[tuple[float, float]], max_spacing: float = 8.0) -> np.ndarray:
    """Waypoints from a turtle program: for each (turn_rad, length_m), turn, then go straight.

    Straight runs are split into pieces no longer than `max_spacing`, so waypoints are dense
    enough for the per-waypoint metric; the extra waypoints are collinear and add no angle change.
    """
    pts = [np.asarray(start, dtype=np.float64)]
    for turn, length in moves:
        heading += turn
        n = max(1, math.ceil(length / max_spacing - 1e-9))
        step = np.array([math.cos(heading), math.sin(heading)]) * (length / n)
        for _ in range(n):
            pts.append(pts[-1] + step)
    return np.stack(pts)


# Reference paths, after the paper's Table 1 (distance / Sum of Angle Change): each is a turtle
# program whose lengths sum to the paper's distance and whose |turns| sum to its angle change.
# They were laid out by hand to stay inside their scene with a margin, never cross or come back
# near themselves, and thread between the scene's landmarks (the scenes keep their obstacles
# clear of these corridors).
_REFERENCE = {
    "path1": dict(  # blocks: 145.90 m, 5.00 rad
        scene="blocks", heading=0.0,
        moves=[(0.0, 22.0), (0.9, 14.0), (-1.0, 16.0), (0.8, 18.0), (0.7, 14.0),
               (-0.6, 20.0), (-1.0, 20.0), (0.0, 21.9)],
    ),
    "path2": dict(  # blocks: 239.39 m, 4.48 rad
        scene="blocks", heading=-0.2,
        moves=[(0.0, 30.0), (-0.8, 25.0), (-0.9, 28.0), (0.7, 30.0), (0.6, 32.0),
               (-0.68, 30.0), (0.8, 34.0), (0.0, 30.39)],
    ),
    "path3": dict(  # mountains: 267.22 m, 4.23 rad
        scene="mountains", heading=0.3,
        moves=[(0.0, 40.0), (0.7, 35.0), (-0.9, 40.0), (-0.6, 38.0), (0.8, 40.0),
               (0.63, 34.0), (-0.6, 40.22)],
    ),
    "path4": dict(  # mountains: 412.61 m, 6.63 rad
        scene="mountains", heading=-0.4,
        moves=[(0.0, 45.0), (-0.8, 40.0), (0.9, 42.0), (-1.0, 38.0), (0.7, 45.0), (0.8, 40.0),
               (-0.93, 44.0), (-0.7, 40.0), (0.8, 38.0), (0.0, 40.61)],
    ),
}


def _build_reference(name: str) -> Path:
    spec = _REFERENCE[name]
    wp = turtle((0.0, 0.0), spec["heading"], spec["moves"])
    # Centre the path's bounding box on the scene's origin (plus an optional offset).
    wp = wp - (wp.min(axis=0) + wp.max(axis=0)) / 2 + np.asarray(spec.get("offset", (0.0, 0.0)))
    return Path(name=name, scene=spec["scene"], waypoints=np.round(wp, 3))


REFERENCE_PATHS: dict[str, Path] = {name: _build_reference(name) for name in _REFERENCE}


def get_path(name: str) -> Path:
    try:
        return REFERENCE_PATHS[name]
    except KeyError:
        raise PathError(f"unknown path {name!r}; registered paths: {', '.join(REFERENCE_PATHS)} (or path=custom path.file=FILE)") from None


def reference_paths_for_scene(scene: str) -> list[Path]:
    return [p for p in REFERENCE_PATHS.values() if p.scene == scene]


# ---------------------------------------------------------------- waypoint files

def load_path_file(file, scene: str, altitude: float | None = None, start_heading: float | None = None,
                   name: str | None = None) -> Path:
    """Load waypoints from a CSV or YAML file (format in the README). Errors name file and line."""
    file = FilePath(file)
    if not file.is_file():
        raise PathError(f"{file}: waypoint file not found")
    suffix = file.suffix.lower()
    if suffix == ".csv":
        rows, meta = _read_csv(file), {}
    elif suffix in (".yaml", ".yml"):
        rows, meta = _read_yaml(file)
    else:
        raise PathError(f"{file}: unsupported waypoint file type {suffix!r} (use .csv, .yaml or .yml)")
    wp = np.array([xy for _, xy in rows], dtype=np.float64).reshape(-1, 2)
    # Re-check here so the message can name the file line, not just the waypoint index.
    if len(wp) < 2:
        raise PathError(f"{file}: a path needs at least two waypoints, got {len(wp)}")
    for i, (line, xy) in enumerate(rows):
        if i and np.allclose(xy, rows[i - 1][1], atol=1e-6):
            raise PathError(f"{file}: line {line}: waypoint {i} {list(xy)} repeats the previous one (zero-length segment)")
        for j in range(i - 1):
            if np.allclose(xy, rows[j][1], atol=1e-6):
                raise PathError(f"{file}: line {line}: waypoint {i} {list(xy)} duplicates waypoint {j} (line {rows[j][0]})")
    alt = altitude if altitude is not None else meta.get("altitude", 2.5)
    heading = start_heading if start_heading is not None else meta.get("start_heading")
    return Path(name=name or file.stem, scene=meta.get("scene", scene) if scene is None else scene,
                waypoints=wp, altitude=float(alt),
                start_heading=None if heading is None else float(heading), source=str(file))


def _number_pair(values, file, line) -> tuple[float, float]:
    if len(values) != 2:
        raise PathError(f"{file}: line {line}: expected two numbers 'x, y', got {len(values)} values: {values}")
    try:
        xy = (float(values[0]), float(values[1]))
    except (TypeError, ValueError):
        raise PathError(f"{file}: line {line}: expected two numbers 'x, y', got {values}") from None
    if not all(math.isfinite(v) for v in xy):
        raise PathError(f"{file}: line {line}: waypoint {list(xy)} is not finite (NaN or inf)")
    return xy


def _read_csv(file) -> list[tuple[int, tuple[float, float]]]:
    rows = []
    with open(file, newline="") as fh:
        for line_no, row in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in row]
            if not cells or not any(cells) or cells[0].startswith("#"):
                continue
            if not rows and [c.lower() for c in cells] == ["x", "y"]:
                continue  # optional header
            rows.append((line_no, _number_pair(cells, file, line_no)))
    return rows


def _read_yaml(file):
    text = open(file).read()
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark else ""
        raise PathError(f"{file}: {where}not valid YAML ({getattr(exc, 'problem', exc)})") from None
    meta = {}
    if isinstance(doc, dict):
        meta = {k: doc[k] for k in ("scene", "altitude", "start_heading") if k in doc}
        if "waypoints" not in doc:
            raise PathError(f"{file}: a YAML mapping needs a 'waypoints' list of [x, y] pairs")
        doc = doc["waypoints"]
    if not isinstance(doc, list):
        raise PathError(f"{file}: expected a list of [x, y] waypoints (or a mapping with 'waypoints')")
    # Line numbers: YAML lists of pairs are usually one per line; find each item's line via the
    # composed node tree so messages can point at it.
    node = yaml.compose(text)
    if isinstance(node, yaml.MappingNode):
        node = next(v for k, v in node.value if k.value == "waypoints")
    lines = [item.start_mark.line + 1 for item in node.value]
    rows = []
    for item, line in zip(doc, lines):
        values = list(item.values()) if isinstance(item, dict) else item
        if not isinstance(values, (list, tuple)):
            raise PathError(f"{file}: line {line}: expected a waypoint [x, y], got {item!r}")
        rows.append((line, _number_pair(list(values), file, line)))
    return rows, meta


# ---------------------------------------------------------------- checks against a scene

def validate_in_scene(path: Path, scene, margin: float = 2.0) -> None:
    """Raise PathError when the path leaves the scene's flight area or a segment hits an obstacle.

    `scene` is any object with `name`, `flight_bounds` (xmin, xmax, ymin, ymax) and
    `segment_obstruction(a, b, altitude) -> str | None` (see vpf_data.scenes).
    """
    xmin, xmax, ymin, ymax = scene.flight_bounds
    for i, (x, y) in enumerate(path.waypoints):
        if not (xmin + margin <= x <= xmax - margin and ymin + margin <= y <= ymax - margin):
            raise PathError(
                f"{path.source}: waypoint {i} ({x:.2f}, {y:.2f}) leaves scene {scene.name!r}: "
                f"its flight area is x in [{xmin + margin:g}, {xmax - margin:g}], y in [{ymin + margin:g}, {ymax - margin:g}]"
            )
    for i in range(len(path.waypoints) - 1):
        a, b = path.waypoints[i], path.waypoints[i + 1]
        hit = scene.segment_obstruction(a, b, path.altitude)
        if hit:
            raise PathError(
                f"{path.source}: segment from waypoint {i} ({a[0]:.2f}, {a[1]:.2f}) to waypoint {i + 1} "
                f"({b[0]:.2f}, {b[1]:.2f}) passes through {hit} in scene {scene.name!r}"
            )
