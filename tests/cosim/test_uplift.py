"""The uplift model on one dry face, against hydrostatics worked by hand."""

import numpy as np
import pytest

from cosim.uplift import face_uplift, linear_fit

RHO, G, L0 = 1000.0, 9.81, 0.05
GRAVITY = np.array([0.0, 0.0, -G])
SIZE = np.array([0.5, 1.5, 0.5])


def _water_around_bottom(depth, tilt=0.0, dimension=3):
    """FLUID particles in a layer around the bottom face of a block standing on
    z = 0, hydrostatic under a surface at ``depth`` + ``tilt`` × x."""
    xs = np.arange(-0.4, 0.4, L0) + 0.5 * L0
    ys = np.arange(-0.9, 0.9, L0) + 0.5 * L0 if dimension == 3 else np.zeros(1)
    zs = np.array([0.5 * L0, -0.5 * L0])  # both sides of the plane
    pos = np.array([(x, y, z) for x in xs for y in ys for z in zs])
    surface = depth + tilt * pos[:, 0]
    return pos, RHO * G * (surface - pos[:, 2])


def test_a_face_under_still_water_carries_the_hydrostatic_force():
    centre = np.array([0.0, 0.0, 0.25])
    pos, p = _water_around_bottom(1.0)
    force, torque = face_uplift(centre, np.eye(3), SIZE, 4, pos, p, GRAVITY, RHO, L0, 3)
    assert force == pytest.approx([0.0, 0.0, RHO * G * 1.0 * 0.75], rel=1e-9)
    assert np.allclose(torque, 0.0, atol=1e-6)


def test_a_pressure_higher_upstream_gives_its_moment():
    centre = np.array([0.0, 0.0, 0.25])
    tilt = -0.2  # the surface falls downstream: more pressure at −x
    pos, p = _water_around_bottom(1.0, tilt)
    force, torque = face_uplift(centre, np.eye(3), SIZE, 4, pos, p, GRAVITY, RHO, L0, 3)
    assert force[2] == pytest.approx(RHO * G * 0.75, rel=1e-9)
    # p = a + b x with b = ρ g tilt; its moment about y is −∫ b x² dA = −b Iyy-face
    moment = -RHO * G * tilt * SIZE[0] ** 3 * SIZE[1] / 12.0
    assert torque[1] == pytest.approx(moment, rel=1e-9)
    assert abs(torque[0]) < 1e-6 and abs(torque[2]) < 1e-6


def test_a_face_without_water_nearby_carries_nothing():
    centre = np.array([5.0, 0.0, 0.25])
    pos, p = _water_around_bottom(1.0)
    force, torque = face_uplift(centre, np.eye(3), SIZE, 4, pos, p, GRAVITY, RHO, L0, 3)
    assert not force.any() and not torque.any()


def test_suction_is_not_pulled_onto_a_face():
    centre = np.array([0.0, 0.0, 0.25])
    pos, _ = _water_around_bottom(1.0)
    force, _ = face_uplift(centre, np.eye(3), SIZE, 4, pos, np.full(len(pos), -5e4),
                           GRAVITY, RHO, L0, 3)
    assert not force.any()


def test_in_2d_the_face_spans_x_only():
    size = np.array([0.5, 1.0, 0.5])
    centre = np.array([0.0, 0.0, 0.25])
    pos, p = _water_around_bottom(0.8, dimension=2)
    force, _ = face_uplift(centre, np.eye(3), size, 4, pos, p, GRAVITY, RHO, L0, 2)
    assert force[2] == pytest.approx(RHO * G * 0.8 * 0.5, rel=1e-9)  # N per metre


def test_the_fit_falls_back_to_the_mean_where_points_do_not_span_an_axis():
    span = np.array([0.1, 0.1])
    mean, slopes = linear_fit(np.array([[-0.3, 0.0], [-0.1, 0.0], [0.1, 0.0], [0.3, 0.0]]),
                              np.array([1.0, 2.0, 3.0, 4.0]), span)
    assert slopes[0] == pytest.approx(5.0) and slopes[1] == 0.0
    assert mean == pytest.approx(2.5)
    mean, slopes = linear_fit(np.zeros((2, 1)), np.array([1.0, 3.0]), span[:1])
    assert mean == 2.0 and not slopes.any()


def test_points_on_one_side_of_the_face_give_no_slope_along_it():
    uv = np.array([[u, v] for u in (-0.35, -0.3, -0.25) for v in (-0.6, 0.0, 0.6)])
    p = 1e4 + 5e5 * uv[:, 0] + 100.0 * uv[:, 1]
    mean, slopes = linear_fit(uv, p, np.array([0.125, 0.375]))
    assert slopes[0] == 0.0  # an extrapolation from one edge across the face
    assert slopes[1] == pytest.approx(100.0)
    assert mean == pytest.approx(np.mean(p))


def test_water_at_the_upstream_edge_of_a_top_face_gives_no_moment():
    """The bore's front reaches the top of a base at its upstream edge only: a
    steep pressure across that band is not spread over the face as a moment."""
    centre = np.array([0.0, 0.0, 0.25])
    xs = np.arange(-0.25 - 2 * L0, -0.25, L0) + 0.5 * L0
    ys = np.arange(-0.75, 0.75, L0) + 0.5 * L0
    pos = np.array([(x, y, z) for x in xs for y in ys for z in (0.5 - 0.5 * L0, 0.5 + 0.5 * L0)])
    p = 2e4 - 4e5 * (pos[:, 0] + 0.25)  # 40 kPa more at the band's outer row
    force, torque = face_uplift(centre, np.eye(3), SIZE, 5, pos, p, GRAVITY, RHO, L0, 3)
    hydro = p + RHO * G * (pos[:, 2] - 0.5)
    assert force[2] == pytest.approx(-hydro.mean() * SIZE[0] * SIZE[1], rel=1e-9)
    assert np.allclose(torque, 0.0, atol=1e-6)
