"""vpf_data.scenes and vpf_data.camera: determinism, real renders at the tiny camera, the map and
its world-to-pixel mapping, the camera's field of view and yaw convention."""

from __future__ import annotations

import colorsys
import math

import mujoco
import numpy as np
import pytest

from vpf_data.camera import CAMERA_PRESETS, camera_spec, get_camera
from vpf_data.paths import get_path, reference_paths_for_scene
from vpf_data.scenes import SCENES, MapView, make_scene
from vpf_data.scenes.base import vertical_fov_deg, yaw_quat

SCENE_NAMES = ["blocks", "mountains"]


def _hsv(pixels):
    return np.array([colorsys.rgb_to_hsv(*(p / 255.0)) for p in np.asarray(pixels).reshape(-1, 3)])


def _hue_distance(a, b):
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


# ---------------------------------------------------------------- registry, determinism

def test_registry_and_unknown_scene():
    assert set(SCENES) == {"blocks", "mountains"}
    with pytest.raises(ValueError, match=r"^unknown scene 'nope'; registered scenes: blocks, mountains$"):
        make_scene("nope")


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_scene_is_deterministic_for_a_seed(name):
    cls = SCENES[name]()
    a, b, other = make_scene(name, 0), cls(seed=0), cls(seed=1)  # make_scene is cached: build fresh ones
    xml_a, files_a = a.mjcf(64, 36)
    xml_b, files_b = b.mjcf(64, 36)
    assert xml_a == xml_b
    assert files_a.keys() == files_b.keys() and all(files_a[k] == files_b[k] for k in files_a)
    assert [(o.name, o.kind, o.center, o.size, o.top) for o in a.obstacles] == \
           [(o.name, o.kind, o.center, o.size, o.top) for o in b.obstacles]
    xml_o, files_o = other.mjcf(64, 36)
    assert xml_o != xml_a or files_o != files_a
    assert [o.center for o in other.obstacles] != [o.center for o in a.obstacles]
    assert a.name == name and a.seed == 0 and other.seed == 1


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_scene_geometry_contract(name):
    s = make_scene(name)
    xmin, xmax, ymin, ymax = s.bounds
    fxmin, fxmax, fymin, fymax = s.flight_bounds
    assert xmin <= fxmin < fxmax <= xmax and ymin <= fymin < fymax <= ymax
    assert len(s.obstacles) > 20
    assert len({o.name for o in s.obstacles}) == len(s.obstacles)
    for o in s.obstacles[:50]:
        assert o.kind in ("box", "cylinder")
        assert o.distance(np.array([o.center]))[0] == 0.0
    # Every reference path of the scene flies clear of every obstacle and the ground.
    for p in reference_paths_for_scene(name):
        for i in range(len(p.waypoints) - 1):
            assert s.segment_obstruction(p.waypoints[i], p.waypoints[i + 1], p.altitude) is None, (p.name, i)
        assert (np.asarray(s.ground_height(p.waypoints[:, 0], p.waypoints[:, 1])) < p.altitude - s.clearance).all()


# ---------------------------------------------------------------- camera model

def test_vertical_fov_from_horizontal():
    assert vertical_fov_deg(16, 9, 90.0) == pytest.approx(58.7155, abs=1e-3)
    assert vertical_fov_deg(512, 288, 90.0) == pytest.approx(2 * math.degrees(math.atan(9 / 16)))
    assert vertical_fov_deg(100, 100, 60.0) == pytest.approx(60.0)


def test_camera_presets():
    assert (camera_spec("paper").width, camera_spec("paper").height, camera_spec("paper").hfov_deg) == (512, 288, 90.0)
    assert (camera_spec("cpu").width, camera_spec("cpu").height) == (256, 144)
    assert (camera_spec("tiny").width, camera_spec("tiny").height) == (64, 36)
    assert camera_spec(CAMERA_PRESETS["cpu"]) is CAMERA_PRESETS["cpu"]
    with pytest.raises(ValueError, match=r"unknown camera preset 'huge'; presets: paper, cpu, tiny"):
        camera_spec("huge")


def test_yaw_quat_rotates_about_z():
    np.testing.assert_allclose(yaw_quat(0.0), [1, 0, 0, 0])
    np.testing.assert_allclose(yaw_quat(math.pi), [0, 0, 0, 1], atol=1e-15)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, yaw_quat(0.7))
    np.testing.assert_allclose(mat.reshape(3, 3) @ [1, 0, 0], [math.cos(0.7), math.sin(0.7), 0], atol=1e-12)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_model_cameras(name):
    cam = get_camera(name, "tiny")
    m = cam.model
    front = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "front")
    assert front >= 0 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "map") >= 0
    assert m.cam_fovy[front] == pytest.approx(vertical_fov_deg(64, 36, 90.0), abs=1e-3)


# ---------------------------------------------------------------- renders

@pytest.mark.parametrize("name", SCENE_NAMES)
def test_onboard_render(name):
    cam = get_camera(name, "tiny")
    p = reference_paths_for_scene(name)[0]
    pose = [*p.waypoints[0], p.altitude, p.heading0]
    img = cam.render(pose)
    assert img.shape == (36, 64, 3) and img.dtype == np.uint8
    assert img.std() > 10.0  # not a constant frame
    top, bottom = img[:3].reshape(-1, 3).mean(axis=0), img[-3:].reshape(-1, 3).mean(axis=0)
    # Sky at the top (blue dominant), ground at the bottom (not blue dominant).
    assert top[2] > max(top[0], top[1]) + 20, top
    assert bottom[2] < bottom[1], bottom
    assert top.mean() > 100
    # The same pose renders the same frame; another pose another frame.
    np.testing.assert_array_equal(cam.render(pose), img)
    turned = cam.render([*p.waypoints[0], p.altitude, p.heading0 + 2.0])
    assert np.abs(turned.astype(int) - img).mean() > 5.0


def _face_viewpoints(ob, dist):
    (cx, cy), (hx, hy) = ob.center, ob.size[:2]
    return [(0.0, (cx - hx - dist, cy)), (math.pi / 2, (cx, cy - hy - dist)),
            (-math.pi, (cx + hx + dist, cy)), (-math.pi / 2, (cx, cy + hy + dist))]


def test_camera_looks_along_yaw_from_plus_x_towards_plus_y():
    """From 5 m in front of each face of a tall block, facing it (yaw 0 from the west, pi/2 from
    the south, ...), the centre of the frame is the block's colour."""
    cam = get_camera("blocks", "tiny")
    s = cam.scene
    chosen = None
    for ob, group in zip(s.obstacles, s.groups):
        if ob.top < 6.0 or max(abs(ob.center[0]), abs(ob.center[1])) > 80:
            continue
        others = [o for o in s.obstacles if o is not ob]
        clear = True
        for _, vp in _face_viewpoints(ob, 5.0):
            seg = np.asarray(vp) + np.linspace(0, 1, 30)[:, None] * (np.asarray(ob.center) - vp)
            if min(o.distance(seg).min() for o in others) < 1.5:
                clear = False
                break
        if clear:
            chosen = (ob, group)
            break
    assert chosen is not None
    ob, group = chosen
    hue = colorsys.rgb_to_hsv(*group[4])[0]
    for yaw, vp in _face_viewpoints(ob, 5.0):
        img = cam.render([vp[0], vp[1], 2.5, yaw])
        patch = _hsv(img[14:22, 28:36])
        assert _hue_distance(float(np.median(patch[:, 0])), hue) < 0.02, (yaw, vp)
        assert np.median(patch[:, 1]) > 0.4


# ---------------------------------------------------------------- map

def test_map_view_world_to_pixel_mapping():
    view = MapView(np.zeros((100, 100, 3), np.uint8), center=(10.0, -20.0), extent=50.0)
    np.testing.assert_allclose(view.world_to_pixel((10.0, -20.0)), [50, 50])
    # x right, y up: the world's top-left corner is pixel (0, 0).
    corners = np.array([[-15.0, 5.0], [35.0, 5.0], [-15.0, -45.0], [35.0, -45.0]])
    np.testing.assert_allclose(view.world_to_pixel(corners), [[0, 0], [100, 0], [0, 100], [100, 100]])
    assert view.axis_extent == (-15.0, 35.0, -45.0, -20.0 + 25.0)


def test_blocks_map_render_matches_the_obstacles():
    cam = get_camera("blocks", "tiny")
    view = cam.render_map(256)
    s = cam.scene
    assert view.image.shape == (256, 256, 3) and view.image.dtype == np.uint8
    (cx, cy), extent = s.map_extent()
    assert view.center == (cx, cy) and view.extent == extent == 190.0
    np.testing.assert_allclose(view.world_to_pixel(view.center), [128, 128])
    h = extent / 2
    np.testing.assert_allclose(view.world_to_pixel([[cx - h, cy + h], [cx + h, cy - h]]), [[0, 0], [256, 256]])
    # Blocks inside the map show their own colour at their centre pixel, seen from above (hue
    # within 0.06: lighting shifts it a little). Read through a y-flipped mapping instead, most
    # of them would not: the check can tell a wrong mapping.
    right = flipped = total = 0
    for ob, group in zip(s.obstacles, s.groups):
        if max(abs(ob.center[0] - cx), abs(ob.center[1] - cy)) > h - 5:
            continue
        hue = colorsys.rgb_to_hsv(*group[4])[0]
        u, v = view.world_to_pixel(ob.center)
        for (uu, vv), hit in (((u, v), "right"), ((u, 256 - v), "flipped")):
            px = _hsv(view.image[int(vv) - 1:int(vv) + 2, int(uu) - 1:int(uu) + 2])
            ok = _hue_distance(float(np.median(px[:, 0])), hue) < 0.06 and np.median(px[:, 1]) > 0.3
            right += ok and hit == "right"
            flipped += ok and hit == "flipped"
        total += 1
    assert total > 100
    assert right == total
    assert flipped < total / 2
    # The path's waypoints are on the (grey) floor: the corridor is kept free of blocks.
    for x, y in get_path("path1").waypoints:
        u, v = view.world_to_pixel((x, y))
        assert _hsv(view.image[int(v), int(u)])[0, 1] < 0.1


def test_mountains_map_render():
    cam = get_camera("mountains", "tiny")
    view = cam.render_map(128)
    assert view.image.shape == (128, 128, 3) and view.image.dtype == np.uint8
    assert view.image.std() > 10
    np.testing.assert_allclose(view.world_to_pixel(view.center), [64, 64])
