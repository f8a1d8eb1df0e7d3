"""vpf_data.paths: statistics, the reference paths against the paper's Table 1, the waypoint file
loader and its error messages, and the checks against a scene."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from vpf_data.paths import (REFERENCE_PATHS, Path, PathError, get_path, load_path_file, reference_paths_for_scene,
                            resample, turtle, validate_in_scene)
from vpf_data.scenes import make_scene

PI = math.pi

# The paper's Table 1 (Samy et al.): distance (m) and Sum of Angle Change (rad) of each path.
PAPER_TABLE1 = {
    "path1": ("blocks", 145.90, 5.00),
    "path2": ("blocks", 239.39, 4.48),
    "path3": ("mountains", 267.22, 4.23),
    "path4": ("mountains", 412.61, 6.63),
}


def _path(wp, name="hand"):
    return Path(name=name, scene="blocks", waypoints=np.asarray(wp, dtype=float))


# ---------------------------------------------------------------- statistics on hand-made paths

def test_square_three_sides_and_a_bit():
    p = _path([(0, 0), (10, 0), (10, 10), (0, 10), (0, 2)])
    assert p.distance == pytest.approx(38.0)
    assert p.sum_angle_change == pytest.approx(3 * PI / 2)
    np.testing.assert_allclose(p.segment_lengths, [10, 10, 10, 8])
    np.testing.assert_allclose(p.segment_headings, [0, PI / 2, PI, -PI / 2])
    assert p.heading0 == 0.0
    assert not p.crosses_itself()


def test_u_turn_angle_change_is_wrapped():
    # Headings 0 -> +pi/2 -> pi: two left turns of pi/2.
    assert _path([(0, 0), (10, 0), (10, 2), (0, 2)]).sum_angle_change == pytest.approx(PI)
    # Straight back along itself: the heading change is pi (wrapped to -pi, counted |.|).
    assert _path([(0, 0), (10, 0), (5, 0)]).sum_angle_change == pytest.approx(PI)
    # Headings 3.0 then -3.0 rad: the turn is 2*pi - 6 (about 16 degrees), not 6 rad.
    a = np.array([0.0, 0.0])
    b = a + 10 * np.array([math.cos(3.0), math.sin(3.0)])
    c = b + 10 * np.array([math.cos(-3.0), math.sin(-3.0)])
    p = _path([a, b, c])
    assert p.sum_angle_change == pytest.approx(2 * PI - 6.0)
    assert p.distance == pytest.approx(20.0)


def test_zigzag_sums_absolute_turns_and_collinear_points_add_nothing():
    p = _path([(0, 0), (10, 0), (20, 10), (30, 10), (40, 10)])
    assert p.sum_angle_change == pytest.approx(PI / 4 + PI / 4)
    assert p.distance == pytest.approx(30 + 10 * math.sqrt(2))


def test_start_heading_override_is_wrapped():
    p = Path("h", "blocks", np.array([[0.0, 0.0], [0.0, 5.0]]), start_heading=3 * PI / 2)
    assert p.heading0 == pytest.approx(-PI / 2)
    assert _path([(0, 0), (0, 5)]).heading0 == pytest.approx(PI / 2)


def test_turtle_splits_long_runs_without_adding_angle_change():
    wp = turtle((1.0, 2.0), 0.0, [(0.0, 20.0), (PI / 2, 10.0)], max_spacing=8.0)
    p = _path(wp)
    assert len(wp) == 1 + 3 + 2  # 20 m -> 3 pieces, 10 m -> 2 pieces
    assert p.segment_lengths.max() <= 8.0
    assert p.distance == pytest.approx(30.0)
    assert p.sum_angle_change == pytest.approx(PI / 2, abs=1e-9)
    np.testing.assert_allclose(wp[-1], [21.0, 12.0], atol=1e-12)


def test_resample_spacing_and_arc_length():
    pts, arc = resample(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]), 0.5)
    assert arc[-1] == pytest.approx(7.0) and len(arc) == 15
    np.testing.assert_allclose(pts[6], [3.0, 0.0])
    np.testing.assert_allclose(pts[-1], [3.0, 4.0])


def test_crossing_and_return_distance_on_hand_made_paths():
    assert _path([(0, 0), (10, 0), (10, 10), (5, -5)]).crosses_itself()
    assert not _path([(0, 0), (10, 0), (10, 10), (0, 10)]).crosses_itself()
    # A hairpin: two parallel legs 4 m apart come back near each other.
    hairpin = _path([(0, 0), (50, 0), (50, 4), (0, 4)])
    assert not hairpin.crosses_itself()
    assert hairpin.min_return_distance() == pytest.approx(4.0)


def test_path_constructor_rejects_bad_waypoints():
    with pytest.raises(PathError, match=r"^<registry>: a path needs at least two waypoints, got 1$"):
        _path([(0, 0)])
    with pytest.raises(PathError, match=r"waypoint 1 is not a finite number"):
        _path([(0, 0), (np.nan, 1), (2, 2)])
    with pytest.raises(PathError, match=r"waypoints 1 and 2 coincide .*zero-length segment"):
        _path([(0, 0), (1, 1), (1, 1)])
    with pytest.raises(PathError, match=r"waypoint 2 duplicates waypoint 0"):
        _path([(0, 0), (1, 1), (0, 0)])
    with pytest.raises(PathError, match=r"\(N, 2\) array"):
        _path([(0, 0, 0), (1, 1, 1)])


def test_to_dict_keys_and_values():
    d = get_path("path1").to_dict()
    assert set(d) == {"name", "scene", "waypoints", "altitude_m", "start_heading_rad", "n_waypoints",
                      "distance_m", "sum_angle_change_rad"}
    assert d["name"] == "path1" and d["scene"] == "blocks" and d["altitude_m"] == 2.5
    assert d["n_waypoints"] == len(d["waypoints"]) == len(get_path("path1").waypoints)


# ---------------------------------------------------------------- the registry

def test_registry_holds_the_four_reference_paths():
    assert list(REFERENCE_PATHS) == ["path1", "path2", "path3", "path4"]
    assert [p.name for p in reference_paths_for_scene("blocks")] == ["path1", "path2"]
    assert [p.name for p in reference_paths_for_scene("mountains")] == ["path3", "path4"]


def test_unknown_path_error_names_it_and_the_choices():
    with pytest.raises(PathError) as exc:
        get_path("nope")
    assert str(exc.value) == ("unknown path 'nope'; registered paths: path1, path2, path3, path4 "
                              "(or path=custom path.file=FILE)")


@pytest.mark.parametrize("name", list(PAPER_TABLE1))
def test_reference_path_matches_paper_table1(name):
    scene, distance, angle = PAPER_TABLE1[name]
    p = get_path(name)
    assert p.scene == scene
    assert p.distance == pytest.approx(distance, rel=0.02)
    assert p.sum_angle_change == pytest.approx(angle, rel=0.02)


@pytest.mark.parametrize("name", list(REFERENCE_PATHS))
def test_registered_path_is_simple_and_inside_its_scene(name):
    """Every registered path: no self-crossing, never back near itself, inside its scene with a
    margin and clear of its obstacles (mountains paths need vpf_data/scenes/mountains.py)."""
    p = REFERENCE_PATHS[name]
    assert not p.crosses_itself()
    assert p.min_return_distance() > 15.0
    validate_in_scene(p, make_scene(p.scene, 0))
    assert p.segment_lengths.max() <= 8.0 + 1e-3  # dense enough for the per-waypoint metric (waypoints rounded to mm)


# ---------------------------------------------------------------- waypoint files

def _write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_csv_loads_with_header_comments_and_blank_lines(tmp_path):
    f = _write(tmp_path, "square.csv", "x, y\n# a comment\n0, 0\n\n10, 0\n10, 10\n")
    p = load_path_file(f, scene="blocks")
    assert p.name == "square" and p.scene == "blocks" and p.altitude == 2.5 and p.source == str(f)
    np.testing.assert_array_equal(p.waypoints, [[0, 0], [10, 0], [10, 10]])
    assert p.start_heading is None and p.heading0 == 0.0


def test_yaml_list_and_mapping_forms(tmp_path):
    f = _write(tmp_path, "l.yaml", "- [0, 0]\n- [0, 10]\n- {x: 5, y: 10}\n")
    p = load_path_file(f, scene="blocks")
    np.testing.assert_array_equal(p.waypoints, [[0, 0], [0, 10], [5, 10]])
    f = _write(tmp_path, "m.yml", "scene: blocks\naltitude: 3.5\nstart_heading: 0.25\n"
                                  "waypoints:\n  - [1, 2]\n  - [11, 2]\n")
    p = load_path_file(f, scene=None)
    assert (p.name, p.scene, p.altitude, p.start_heading, p.heading0) == ("m", "blocks", 3.5, 0.25, 0.25)
    np.testing.assert_array_equal(p.waypoints, [[1, 2], [11, 2]])
    # Explicit arguments win over the file's own settings.
    p = load_path_file(f, scene="mountains", altitude=4.0, start_heading=-1.0, name="mine")
    assert (p.name, p.scene, p.altitude, p.heading0) == ("mine", "mountains", 4.0, -1.0)


@pytest.mark.parametrize("name, text, message", [
    ("three.csv", "0,0\n1,2,3\n4,4\n",
     r"line 2: expected two numbers 'x, y', got 3 values: \['1', '2', '3'\]"),
    ("word.csv", "x,y\n0,0\n1,abc\n", r"line 3: expected two numbers 'x, y', got \['1', 'abc'\]"),
    ("one.csv", "x,y\n5,5\n", r"a path needs at least two waypoints, got 1"),
    ("empty.csv", "# nothing\n", r"a path needs at least two waypoints, got 0"),
    ("nan.csv", "0,0\nnan,1\n2,2\n", r"line 2: waypoint \[nan, 1.0\] is not finite \(NaN or inf\)"),
    ("inf.csv", "0,0\n1,inf\n", r"line 2: waypoint \[1.0, inf\] is not finite"),
    ("repeat.csv", "0,0\n5,0\n5,0\n5,5\n",
     r"line 3: waypoint 2 \[5.0, 0.0\] repeats the previous one \(zero-length segment\)"),
    ("dup.csv", "x,y\n0,0\n5,0\n5,5\n0,0\n",
     r"line 5: waypoint 3 \[0.0, 0.0\] duplicates waypoint 0 \(line 2\)"),
    ("pair.yaml", "- [0, 0]\n- [1, 2, 3]\n", r"line 2: expected two numbers 'x, y', got 3 values"),
    ("null.yaml", "- [0, 0]\n- [1, null]\n", r"line 2: expected two numbers 'x, y', got \[1, None\]"),
    ("word.yaml", "- [0, 0]\n- hello\n", r"line 2: expected a waypoint \[x, y\], got 'hello'"),
    ("nan.yaml", "- [0, 0]\n- [.nan, 1]\n", r"line 2: waypoint \[nan, 1.0\] is not finite"),
    ("dup.yaml", "waypoints:\n  - [0, 0]\n  - [3, 0]\n  - [3, 3]\n  - [3, 0]\n",
     r"line 5: waypoint 3 \[3.0, 0.0\] duplicates waypoint 1 \(line 3\)"),
    ("bad.yaml", "- [0, 0]\n- [1, 2\n- [3, 4]\n", r"line \d+: not valid YAML"),
    ("nowp.yaml", "scene: blocks\n", r"a YAML mapping needs a 'waypoints' list"),
    ("scalar.yaml", "42\n", r"expected a list of \[x, y\] waypoints"),
    ("path.txt", "0,0\n1,1\n", r"unsupported waypoint file type '.txt' \(use .csv, .yaml or .yml\)"),
])
def test_waypoint_file_errors_name_the_file_and_line(tmp_path, name, text, message):
    f = _write(tmp_path, name, text)
    with pytest.raises(PathError) as exc:
        load_path_file(f, scene="blocks")
    msg = str(exc.value)
    assert msg.startswith(f"{f}: "), msg
    assert re.search(message, msg), msg
    assert "\n" not in msg


def test_missing_waypoint_file(tmp_path):
    with pytest.raises(PathError, match=re.escape(f"{tmp_path / 'gone.csv'}: waypoint file not found")):
        load_path_file(tmp_path / "gone.csv", scene="blocks")


# ---------------------------------------------------------------- checks against a scene

def test_path_leaving_the_scene_is_refused(tmp_path):
    blocks = make_scene("blocks")
    xmin, xmax, ymin, ymax = blocks.flight_bounds
    # Start on path1's first (clear) waypoint and head out past the east edge.
    x0, y0 = get_path("path1").waypoints[0]
    f = _write(tmp_path, "out.csv", f"{x0},{y0}\n{xmax + 5},{y0}\n")
    p = load_path_file(f, scene="blocks")
    with pytest.raises(PathError) as exc:
        validate_in_scene(p, blocks)
    assert str(exc.value) == (f"{f}: waypoint 1 ({xmax + 5:.2f}, {y0:.2f}) leaves scene 'blocks': its flight area "
                              f"is x in [{xmin + 2:g}, {xmax - 2:g}], y in [{ymin + 2:g}, {ymax - 2:g}]")
    # Inside the bounds but within the 2 m margin is refused too.
    f = _write(tmp_path, "edge.csv", f"{x0},{y0}\n{x0},{ymin + 1}\n")
    with pytest.raises(PathError, match=r"waypoint 1 .* leaves scene 'blocks'"):
        validate_in_scene(load_path_file(f, scene="blocks"), blocks)


def _isolated_obstacle(scene, reach):
    """An obstacle well inside the flight area with no other obstacle near a line through it."""
    xmin, xmax, ymin, ymax = scene.flight_bounds
    for ob in scene.obstacles:
        c, hx = np.asarray(ob.center), ob.size[0]
        if not (xmin + 10 < c[0] - hx - reach and c[0] + hx + reach < xmax - 10 and ymin + 10 < c[1] < ymax - 10):
            continue
        line = c + np.linspace(-hx - reach, hx + reach, 200)[:, None] * np.array([1.0, 0.0])
        if all(other.distance(line).min() > scene.clearance + 1.0 for other in scene.obstacles if other is not ob):
            return ob
    raise AssertionError("no isolated obstacle in the blocks scene")


def test_segment_through_an_obstacle_is_refused(tmp_path):
    blocks = make_scene("blocks")
    ob = _isolated_obstacle(blocks, reach=3.0)
    (cx, cy), hx = ob.center, ob.size[0]
    a, b = (cx - hx - 3.0, cy), (cx + hx + 3.0, cy)
    f = _write(tmp_path, "through.csv", f"{a[0]:.3f},{a[1]:.3f}\n{b[0]:.3f},{b[1]:.3f}\n")
    p = load_path_file(f, scene="blocks")
    assert blocks.segment_obstruction(p.waypoints[0], p.waypoints[1], p.altitude) is not None
    with pytest.raises(PathError) as exc:
        validate_in_scene(p, blocks)
    assert str(exc.value) == (
        f"{f}: segment from waypoint 0 ({p.waypoints[0][0]:.2f}, {p.waypoints[0][1]:.2f}) to waypoint 1 "
        f"({p.waypoints[1][0]:.2f}, {p.waypoints[1][1]:.2f}) passes through obstacle {ob.name!r} "
        f"(within 1 m of its footprint) in scene 'blocks'")
    # Flown above the obstacle's top (plus the clearance) the same segment is clear.
    high = Path(p.name, p.scene, p.waypoints, altitude=ob.top + 1.5, source=p.source)
    validate_in_scene(high, blocks)
    # A parallel segment passing 1.5 m beside the footprint is clear; 0.5 m beside it is not.
    hy = ob.size[1]
    for gap, clear in ((1.5, True), (0.5, False)):
        side = np.array([[a[0], cy + hy + gap], [b[0], cy + hy + gap]])
        assert (blocks.segment_obstruction(side[0], side[1], 2.5) is None) is clear
