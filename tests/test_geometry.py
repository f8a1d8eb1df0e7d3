"""vpf_data.geometry: angle wrapping, bearings, point/segment distances, segment intersection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpf_data.geometry import (bearing, heading_vector, point_segment_distance, points_segment_distance,
                               segment_segment_distance, segments_intersect, wrap_to_pi)

PI = math.pi


# ---------------------------------------------------------------- wrap_to_pi

@pytest.mark.parametrize("angle, expected", [
    (0.0, 0.0),
    (PI, -PI),            # the half-open range: +pi maps to -pi
    (-PI, -PI),
    (3 * PI, -PI),
    (-3 * PI, -PI),
    (2 * PI, 0.0),
    (-2 * PI, 0.0),
    (PI / 2 + 2 * PI, PI / 2),
    (-PI / 2 - 4 * PI, -PI / 2),
    (3 * PI / 2, -PI / 2),
    (-3 * PI / 2, PI / 2),
])
def test_wrap_to_pi_known_values(angle, expected):
    assert wrap_to_pi(angle) == pytest.approx(expected, abs=1e-12)


def test_wrap_to_pi_scalar_returns_python_float_and_array_returns_array():
    assert type(wrap_to_pi(1.0)) is float
    out = wrap_to_pi([0.0, PI, 7.0])
    assert isinstance(out, np.ndarray) and out.shape == (3,)
    np.testing.assert_allclose(out, [0.0, -PI, 7.0 - 2 * PI], atol=1e-12)


def test_wrap_to_pi_range_is_half_open_on_random_and_boundary_values():
    rng = np.random.default_rng(0)
    random = rng.uniform(-1000.0, 1000.0, 200_000)
    # The floats right next to every odd multiple of pi are where rounding could give +pi.
    odd = np.arange(-41, 42, 2) * PI
    boundary = np.concatenate([odd, np.nextafter(odd, -np.inf), np.nextafter(odd, np.inf)])
    for values in (random, boundary):
        w = wrap_to_pi(values)
        assert (w >= -PI).all() and (w < PI).all(), values[(w < -PI) | (w >= PI)]
        # Same angle: the difference is a multiple of 2 pi.
        k = (values - w) / (2 * PI)
        np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert wrap_to_pi(float(np.nextafter(-PI, -np.inf))) < PI


def test_wrap_to_pi_keeps_in_range_values():
    x = np.linspace(-PI, PI, 1001)[:-1]
    np.testing.assert_allclose(wrap_to_pi(x), x, atol=1e-12)


# ---------------------------------------------------------------- bearing, heading

@pytest.mark.parametrize("dst, expected", [
    ((1, 0), 0.0), ((0, 1), PI / 2), ((-1, 0), PI), ((0, -1), -PI / 2), ((1, 1), PI / 4), ((-1, -1), -3 * PI / 4),
])
def test_bearing_from_plus_x_towards_plus_y(dst, expected):
    assert bearing((0.0, 0.0), dst) == pytest.approx(expected)
    # translation invariant
    assert bearing((5.0, -3.0), (5.0 + dst[0], -3.0 + dst[1])) == pytest.approx(expected)


def test_heading_vector_is_unit_along_yaw():
    np.testing.assert_allclose(heading_vector(0.0), [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(heading_vector(PI / 2), [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(heading_vector(-3 * PI / 4), [-math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-15)


# ---------------------------------------------------------------- distances

@pytest.mark.parametrize("p, a, b, expected", [
    ((5, 3), (0, 0), (10, 0), 3.0),          # perpendicular foot inside the segment
    ((-3, 4), (0, 0), (10, 0), 5.0),         # beyond a: distance to a (3-4-5)
    ((13, -4), (0, 0), (10, 0), 5.0),        # beyond b: distance to b
    ((7, 0), (0, 0), (10, 0), 0.0),          # on the segment
    ((0, 0), (1, 1), (3, 3), math.sqrt(2)),  # on the line but outside the segment
    ((0, 2), (-1, 1), (1, 1), 1.0),
    ((1, 0), (0, 0), (2, 2), math.sqrt(0.5)),  # diagonal segment
    ((4, 5), (1, 1), (1, 1), 5.0),           # degenerate segment: a point
])
def test_point_segment_distance_closed_form(p, a, b, expected):
    assert point_segment_distance(p, a, b) == pytest.approx(expected, abs=1e-12)
    assert point_segment_distance(p, b, a) == pytest.approx(expected, abs=1e-12)


def test_points_segment_distance_matches_scalar_version():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-20, 20, size=(500, 2))
    for a, b in (((0, 0), (10, 0)), ((-3, 2), (4, -7)), ((1, 1), (1, 1))):
        vec = points_segment_distance(pts, a, b)
        ref = np.array([point_segment_distance(p, a, b) for p in pts])
        np.testing.assert_allclose(vec, ref, atol=1e-12)


def test_segment_segment_distance_closed_form():
    assert segment_segment_distance((0, 0), (10, 0), (0, 2), (10, 2)) == pytest.approx(2.0)   # parallel
    assert segment_segment_distance((0, 0), (10, 0), (5, -1), (5, 1)) == 0.0                   # crossing
    assert segment_segment_distance((0, 0), (1, 0), (4, 4), (5, 4)) == pytest.approx(5.0)      # (1,0)-(4,4)
    assert segment_segment_distance((0, 0), (10, 0), (3, 1), (3, 5)) == pytest.approx(1.0)     # T, not touching


# ---------------------------------------------------------------- intersection

@pytest.mark.parametrize("a, b, c, d, expected", [
    ((0, 0), (2, 2), (0, 2), (2, 0), True),     # X crossing
    ((0, 0), (2, 0), (1, 0), (1, 5), True),     # T: an endpoint on the other segment
    ((0, 0), (2, 0), (2, 0), (3, 1), True),     # shared endpoint
    ((0, 0), (4, 0), (2, 0), (6, 0), True),     # collinear overlap
    ((0, 0), (1, 0), (2, 0), (3, 0), False),    # collinear, disjoint
    ((0, 0), (2, 0), (0, 1), (2, 1), False),    # parallel
    ((0, 0), (2, 2), (3, 0), (2, 1), False),    # would cross only if extended
    ((0, 0), (2, 0), (1, 0.001), (1, 5), False),  # T stopping just short
])
def test_segments_intersect(a, b, c, d, expected):
    assert segments_intersect(a, b, c, d) is expected
    assert segments_intersect(c, d, a, b) is expected
    assert segments_intersect(b, a, d, c) is expected
