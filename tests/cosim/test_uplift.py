"""The uplift model on one dry face, against hydrostatics worked by hand."""

import numpy as np
import pytest

from cosim.uplift import face_uplift, outline_pressure, outline_samples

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


def test_the_outline_is_sampled_every_spacing_corners_included():
    assert np.array_equal(outline_samples(np.array([0.25]), L0), [[-0.25], [0.25]])
    samples = outline_samples(np.array([0.25, 0.75]), L0)
    assert len(samples) == 2 * 11 + 2 * 29 == len(np.unique(samples, axis=0))
    on_edge = np.isclose(np.abs(samples[:, 0]), 0.25) | np.isclose(np.abs(samples[:, 1]), 0.75)
    assert on_edge.all() and {(-0.25, -0.75), (0.25, 0.75)} <= set(map(tuple, samples))
    gaps = np.diff(np.sort(samples[np.isclose(samples[:, 1], -0.75), 0]))
    assert gaps.max() <= L0 + 1e-12


def test_a_dry_outline_sample_is_atmospheric_and_suction_is_not_passed_on():
    samples = np.array([[-0.25], [0.0], [0.25]])
    uv = np.array([[-0.3], [-0.27], [0.27]])
    p = outline_pressure(samples, uv, np.array([3e4, 1e4, -5e3]), 2 * L0)
    assert np.allclose(p, [2e4, 0.0, 0.0])


def _band_at_the_upstream_edge(pressure, dimension):
    """Water two l0 wide along the −x edge of a top face at z = 0.5 (both sides
    of its plane), at ``pressure`` (Pa) on the plane."""
    xs = np.arange(-0.25 - 2 * L0, -0.25, L0) + 0.5 * L0
    ys = np.arange(-0.75, 0.75, L0) + 0.5 * L0 if dimension == 3 else np.zeros(1)
    pos = np.array([(x, y, z) for x in xs for y in ys for z in (0.5 - 0.5 * L0, 0.5 + 0.5 * L0)])
    return pos, pressure - RHO * G * (pos[:, 2] - 0.5)


def _seepage(pressure, a, b, cells=200):
    """The pressure in a thin uniform gap over [−a/2, a/2] × [−b/2, b/2] (m)
    at ``pressure`` (Pa) along its −x edge and 0 along the others: harmonic
    (Reynolds' lubrication equation), by its Fourier series. Returns the mean
    (Pa) and the moment ∫ x p dA (N m) about the centre."""
    n = np.arange(1, 400, 2)[:, None, None]
    x = (np.arange(cells) + 0.5) / cells * a
    y = (np.arange(3 * cells) + 0.5) / (3 * cells) * b
    X, Y = np.meshgrid(x, y, indexing="ij")
    p = (4 * pressure / (n * np.pi) * np.sin(n * np.pi * Y / b)
         * np.sinh(n * np.pi * (a - X) / b) / np.sinh(n * np.pi * a / b)).sum(axis=0)
    return p.mean(), ((X - a / 2) * p).mean() * a * b


@pytest.mark.parametrize("dimension", [2, 3])
def test_water_at_one_edge_gives_a_pressure_falling_to_the_dry_edges(dimension):
    """The bore's front reaches the top of a base along its upstream edge only:
    the face carries a pressure falling from that edge to the dry ones'
    atmospheric, as water seeping into a thin gap would (in 2D linearly), not
    the band's pressure over the whole face."""
    size = SIZE if dimension == 3 else np.array([0.5, 1.0, 0.5])
    pressure, centre = 3e4, np.array([0.0, 0.0, 0.25])
    pos, p = _band_at_the_upstream_edge(pressure, dimension)
    force, torque = face_uplift(centre, np.eye(3), size, 5, pos, p, GRAVITY, RHO, L0, dimension)
    moment = torque[1] - np.cross(centre, force)[1]  # about the face's centre
    area = size[0] * size[1]
    if dimension == 2:
        assert force[2] == pytest.approx(-0.5 * pressure * area, rel=1e-9)
        assert moment == pytest.approx(-pressure / size[0] * size[0] ** 3 / 12.0, rel=1e-9)
    else:
        mean, first = _seepage(pressure, size[0], size[1])
        assert force[2] == pytest.approx(-mean * area, rel=0.02)
        assert moment == pytest.approx(first, rel=0.10)
    assert abs(torque[0]) < 1e-6 and abs(torque[2]) < 1e-6


def test_the_fluid_past_the_block_reach_counts_for_no_face():
    """Fluid filling a cube around a turned block: every face's uplift from
    the fluid within ``block_reach`` of its centre is the uplift from all of
    it, bit for bit (the coupling reads only that fluid)."""
    from fluid import Kind
    from fluid.solver import Solver
    from fluid.state import make_state

    from cosim.uplift import block_reach

    rng = np.random.default_rng(3)
    centre = np.array([0.2, -0.1, 0.6])
    pos = centre + rng.uniform(-2.5, 2.5, size=(60000, 3))
    p = rng.uniform(0.0, 2e4, size=len(pos))
    kind = np.full(len(pos), Kind.FLUID, dtype=np.int8)
    kind[::7] = Kind.WALL
    state = make_state(pos, kind)
    state.pressure[:] = p
    fluid = state.kind == Kind.FLUID
    a, b = 0.4, 0.3
    yaw = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    roll = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), -np.sin(b)], [0.0, np.sin(b), np.cos(b)]])
    turn = yaw @ roll
    reach = block_reach(SIZE, 4 * L0)
    near_pos, near_p = Solver.fluid_in_box(state, centre - reach, centre + reach)
    assert 0 < len(near_p) < fluid.sum()
    for face in range(6):
        every = face_uplift(centre, turn, SIZE, face, pos[fluid], p[fluid], GRAVITY, RHO,
                            4 * L0, 3)
        near = face_uplift(centre, turn, SIZE, face, near_pos, near_p, GRAVITY, RHO, 4 * L0, 3)
        assert np.any(every[0]) and all(np.array_equal(a, b) for a, b in zip(every, near))
