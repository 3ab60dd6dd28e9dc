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
    mean, slopes = linear_fit(np.array([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0], [0.4, 0.0]]),
                              np.array([1.0, 2.0, 3.0, 4.0]))
    assert mean == 2.5 and not slopes.any()
    mean, slopes = linear_fit(np.zeros((2, 1)), np.array([1.0, 3.0]))
    assert mean == 2.0 and not slopes.any()
