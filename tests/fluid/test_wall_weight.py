"""Wall weights stand for the wall particles they replace (fluid/wall_weight.py).

The tables must give what the particle walls of :func:`fluid.tank` give a
fluid particle on the lattice's columns — beside a floor, in a channel's
concave edge and corner by inclusion–exclusion, beside a block's convex
edge — at any distance from the planes, and interpolate the exact lattice
sums between their grid points. Off the columns a plane's table follows
the sites as the particle moves along it; a 3D edge's takes the lattice as
aligned on the particle along the edge, an approximation bounded here.
"""

import itertools

import numpy as np
import pytest

import fluid
from fluid.kinds import Kind
from fluid.operators import lattice_constants
from fluid.wall_weight import part, region_sums, wall_table

CASES = [(2, 2.1), (2, 3.1), (3, 2.1)]


@pytest.fixture(scope="module")
def tables():
    return {(d, r, p): wall_table(p, r, d) for d, r in CASES for p in range(1, d + 1)}


def _wall_sums(point, walls, radius, spacing, dimension):
    """Σ w and Σ w r/|r|² (in l0 units) over the wall particles within r_e of ``point``."""
    r = (walls - point) / spacing
    if dimension == 2:
        r = r[:, [0, 2]]
    dist = np.linalg.norm(r, axis=1)
    near = (dist > 0) & (dist < radius)
    w = radius / dist[near] - 1.0
    return w.sum(), (w[:, None] * r[near] / dist[near, None] ** 2).sum(axis=0)


def _tank(dimension, radius, spacing=0.1):
    lattice = fluid.Lattice(spacing, dimension, 2, radius)
    state, _ = fluid.tank((0, 0, 0), (2.0, 2.0, 2.0), 2.0, lattice)
    walls = state.position[np.isin(state.kind, (Kind.WALL, Kind.DUMMY))]
    return walls


@pytest.mark.parametrize("dimension,radius", CASES)
def test_a_floor_gives_what_its_wall_particles_give(tables, dimension, radius):
    spacing = 0.1
    walls = _tank(dimension, radius, spacing)
    table = tables[(dimension, radius, 1)]
    for height in (0.05, 0.0712, 0.1, 0.15, 0.233):   # on the lattice and off it
        point = np.array([1.0 + spacing / 2, 1.0 + spacing / 2, height])
        n, g = _wall_sums(point, walls, radius, spacing, dimension)
        expected = table((height / spacing,))
        assert expected[0] == pytest.approx(n, abs=2e-3 * lattice_constants(radius, dimension)[0])
        # the normal (into the floor: −z) first moment
        assert part(expected, "gradient", dimension)[0] == pytest.approx(-g[-1], abs=5e-3)


@pytest.mark.parametrize("dimension,radius", CASES)
def test_a_concave_edge_is_two_planes_less_their_overlap(tables, dimension, radius):
    spacing = 0.1
    walls = _tank(dimension, radius, spacing)
    one, two = tables[(dimension, radius, 1)], tables[(dimension, radius, 2)]
    n0 = lattice_constants(radius, dimension)[0]
    for x, z in ((0.05, 0.05), (0.05, 0.15), (0.15, 0.25)):
        point = np.array([x, 1.0 + spacing / 2, z])
        n, _ = _wall_sums(point, walls, radius, spacing, dimension)
        s = (x / spacing, z / spacing)
        union = one((s[0],))[0] + one((s[1],))[0] - two(s)[0]
        assert union == pytest.approx(n, abs=3e-3 * n0)


def test_a_channel_corner_by_inclusion_and_exclusion(tables):
    dimension, radius, spacing = 3, 2.1, 0.1
    walls = _tank(dimension, radius, spacing)
    one, two, three = (tables[(3, 2.1, p)] for p in (1, 2, 3))
    n0 = lattice_constants(radius, dimension)[0]
    for point in ((0.05, 0.05, 0.05), (0.05, 0.15, 0.08)):
        n, _ = _wall_sums(np.array(point), walls, radius, spacing, dimension)
        s = [c / spacing for c in point]
        union = (sum(one((a,))[0] for a in s)
                 - sum(two((a, b))[0] for a, b in itertools.combinations(s, 2))
                 + three(tuple(s))[0])
        assert union == pytest.approx(n, abs=2e-2 * n0)   # the octant table's coarser grid


@pytest.mark.parametrize("dimension,radius", CASES)
def test_a_convex_block_edge_is_the_quarter(tables, dimension, radius):
    """A fixed block's particles seen from beside its edge: the region beyond both faces."""
    spacing = 0.1
    lattice = fluid.Lattice(spacing, dimension, 2, radius)
    block = fluid.solid_box((1.0, 1.0, 0.5), (0.6, 0.6, 0.6), lattice, body_id=0)
    inside = block.position
    quarter = tables[(dimension, radius, 2)]
    n0 = lattice_constants(radius, dimension)[0]
    # the block spans [0.7, 1.3] in x and [0.2, 0.8] in z
    for dx, dz in ((0.05, 0.05), (0.15, -0.05), (-0.15, 0.05), (0.08, 0.13)):
        point = np.array([1.3 + dx, 1.05, 0.8 + dz])   # on the block's y columns
        n, _ = _wall_sums(point, inside, radius, spacing, dimension)
        assert quarter((dx / spacing, dz / spacing))[0] == pytest.approx(n, abs=3e-3 * n0)


@pytest.mark.parametrize("dimension,radius", CASES)
def test_the_tables_interpolate_the_lattice_sums(tables, dimension, radius):
    rng = np.random.default_rng(7)
    for planes in range(1, dimension + 1):
        table = tables[(dimension, radius, planes)]
        scale = np.abs(table.values[..., 0]).max()
        for _ in range(20):
            s = tuple(rng.uniform(-radius, radius, planes))
            o = tuple(rng.uniform(0.0, 1.0, table.lateral))
            exact = region_sums(s, radius, dimension, o)
            assert np.abs(table(s, o) - exact).max() < 0.03 * scale * table.step / 0.1


@pytest.mark.parametrize("dimension,radius", CASES)
def test_limits_and_symmetry(tables, dimension, radius):
    one, two = tables[(dimension, radius, 1)], tables[(dimension, radius, 2)]
    assert np.all(one((radius,)) == 0) and np.all(one((radius + 0.3,)) == 0)
    grid = one.low + one.step * np.arange(one.values.shape[0])
    n = one.values[..., 0][grid >= 0]
    assert np.all(np.diff(n, axis=0) <= 1e-12)   # less wall within reach the farther it is
    # the offsets are periodic: a whole spacing along the plane is the same site
    assert np.allclose(one.values[:, 0], one.values[:, -1], rtol=0, atol=1e-12)
    assert one((0.3,), (0.2,) * one.lateral) == pytest.approx(one((0.3,), (1.2,) * one.lateral))
    for a, b in ((0.3, -0.7), (1.3, 0.4)):   # on every table's grid
        assert two((a, b))[0] == pytest.approx(two((b, a))[0], rel=1e-9)
        # a plane far behind the particle (on the lattice) leaves the other's half-space,
        # and whole spacings farther change nothing
        assert two((-10.5, a))[0] == pytest.approx(one((a,))[0], rel=1e-9)
        assert two((-10.3, a))[0] == pytest.approx(two((-20.3, a))[0], rel=1e-9)
        assert two((-10.3, a))[0] == pytest.approx(region_sums((-10.3, a), radius, dimension)[0],
                                                   rel=1e-9)


@pytest.mark.parametrize("dimension,radius", CASES)
def test_along_a_floor_the_table_follows_the_sites(tables, dimension, radius):
    """A particle moved along the floor by a fraction of a spacing sees its wall
    particles shift, and so does the table (a table that took the lattice as
    aligned on the particle was off by up to 0.7 % / 0.4 % / 1.6 % of n0 in the
    three cases)."""
    spacing = 0.1
    walls = _tank(dimension, radius, spacing)
    table = tables[(dimension, radius, 1)]
    n0 = lattice_constants(radius, dimension)[0]
    for height in (0.05, 0.08, 0.12):
        for shift in np.linspace(0.0, 0.5, 6):
            point = np.array([1.05 + shift * spacing, 1.05 + 0.7 * shift * spacing, height])
            n, g = _wall_sums(point, walls, radius, spacing, dimension)
            offsets = (shift, 0.7 * shift)[:dimension - 1]
            value = table((height / spacing,), offsets)
            assert abs(value[0] - n) < 2e-4 * n0
            assert part(value, "gradient", dimension)[0] == pytest.approx(-g[-1], abs=5e-3)


def _all_sums(point, sites, radius, spacing, dimension):
    """The world sums of fluid.boundaries.surfaces.WORLD over particle sites, by brute force."""
    r = (sites - point) / spacing
    if dimension == 2:
        r[:, 1] = 0.0
    dist = np.linalg.norm(r, axis=1)
    near = (dist > 0) & (dist < radius)
    r, dist = r[near], dist[near]
    w = radius / dist - 1.0
    return np.concatenate([[w.sum()], (w[:, None] * r / dist[:, None]).sum(0),
                           (w[:, None] * r / dist[:, None] ** 2).sum(0),
                           (w[:, None, None] * r[:, :, None] * r[:, None, :]
                            / dist[:, None, None] ** 2).sum(0).ravel(),
                           (w[:, None] * r).sum(0)])


@pytest.mark.parametrize("dimension,radius", CASES)
def test_surface_walls_give_what_the_particle_walls_give(dimension, radius):
    """A tank and a fixed block, as particles and as surfaces: every sum, at
    particles on the lattice beside faces, in edges and corners, and around
    the block's faces, edges and corners (a block 4 spacings across: thinner
    than the reach from beside it)."""
    from fluid.boundaries.surfaces import Box, SurfaceWalls, channel_faces
    spacing = 0.1
    lattice = fluid.Lattice(spacing, dimension, 2, radius)
    tank, domain = fluid.tank((0, 0, 0), (2.0, 1.0, 2.0), 2.0, lattice)
    center, size = (1.0, 0.5, 0.2), (0.4, 0.4, 0.4)
    block = fluid.solid_box(center, size, lattice, body_id=0)
    sites = np.concatenate([tank.position[np.isin(tank.kind, (Kind.WALL, Kind.DUMMY))],
                            block.position])
    walls = SurfaceWalls(channel_faces(domain), [Box(center, size)], spacing, radius, dimension)
    points = [(x, y, z) for x in (0.05, 0.15, 0.35, 0.75, 1.25, 1.35, 1.95)
              for y in (0.05, 0.25, 0.55, 0.95) for z in (0.05, 0.15, 0.45, 0.65)]
    points = np.array([p for p in points
                       if not (0.8 < p[0] < 1.2 and 0.3 < p[1] < 0.7 and p[2] < 0.4)])
    if dimension == 2:
        points = points[np.isclose(points[:, 1], 0.55)]
        points[:, 1] = 0.5
    n0 = lattice_constants(radius, dimension)[0]
    # on the lattice: the tables' grid points, exact
    for point, row in zip(points, walls.sums(points)):
        expected = _all_sums(point, sites, radius, spacing, dimension)
        assert np.abs(row - expected).max() < 1e-9 * n0, (point, row - expected)
    # off it across the floor and the block's top: interpolated between grid points
    lifted = points + np.array([0.0, 0.0, 0.037])
    for point, row in zip(lifted, walls.sums(lifted)):
        expected = _all_sums(point, sites, radius, spacing, dimension)
        assert np.abs(row - expected).max() < 0.03 * n0, (point, row - expected)
    # anywhere in the tank and around the block: the planes follow the sites,
    # a 3D edge takes them as aligned (what a smooth plane left: 8.0 / 4.6 / 6.1 % of n0)
    rng = np.random.default_rng(3)
    anywhere = rng.uniform([0.02, 0.02, 0.02], [1.98, 0.98, 0.7], (300, 3))
    if dimension == 2:
        anywhere[:, 1] = 0.5
    clear = np.abs(anywhere - center) - 0.5 * np.array(size) > 0.02
    anywhere = anywhere[clear[:, [0, 2]].any(axis=1) if dimension == 2 else clear.any(axis=1)]
    bound = 1e-3 if dimension == 2 else 6e-3
    for point, row in zip(anywhere, walls.sums(anywhere)):
        expected = _all_sums(point, sites, radius, spacing, dimension)
        assert np.abs(row - expected).max() < bound * n0, (point, row - expected)
