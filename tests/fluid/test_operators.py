"""Operator identities on a perfect lattice, and the neighbour search."""

import numpy as np
import pytest

import fluid
from fluid import Kind
from fluid.args import make_weight
from fluid.boundaries import default_table
from fluid.kinds import kind_mask
from fluid.neighbors import neighbor_list
from fluid.operators import (NO_WALL, divergence, gradient, laplacian, lattice_constants,
                             local_minimum, number_density)

KINDS = default_table()

SPACING = 0.1
ONLY_FLUID = kind_mask(Kind.FLUID)


def lattice(dimension):
    """A fluid block and the indices of its particles a full r_e inside."""
    cells = 30 if dimension == 2 else 13
    grid = fluid.Settings(spacing=SPACING, dimension=dimension).lattice
    state = fluid.fill_box((0, 0, 0), (cells * SPACING,) * 3, grid)
    axes = list(grid.axes)
    centre = state.position.mean(axis=0)
    margin = cells * SPACING / 2 - 3.2 * SPACING
    inner = np.flatnonzero(np.all(np.abs(state.position - centre)[:, axes] < margin, axis=1))
    return state, inner


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("radius", [2.1, 3.1])
def test_operators_exact_on_lattice(dimension, radius):
    state, inner = lattice(dimension)
    re = radius * SPACING
    nl = neighbor_list(state.position, state.kind, re * 1.05, KINDS)
    weight = make_weight(radius, SPACING, dimension)
    particles = state.particles()

    n = np.zeros(state.size)
    number_density(state.position, nl.rows, weight, n)
    assert np.allclose(n[inner], weight.n0, rtol=1e-9)

    r2 = np.repeat((state.position ** 2).sum(axis=1)[:, None], 3, axis=1)
    lap = np.zeros_like(r2)
    laplacian(particles, nl.rows, ONLY_FLUID, r2, weight, inner, lap)
    assert np.allclose(lap[inner, 0], 2 * dimension, rtol=0.01)

    slope = np.array([1.0, 2.0, 3.0]) if dimension == 3 else np.array([1.0, 0.0, 3.0])
    phi = state.position @ slope
    phi_min = np.empty(state.size)
    local_minimum(particles, nl.rows, ONLY_FLUID, phi, weight, phi_min)
    grad = np.zeros_like(state.position)
    gradient(particles, nl.rows, ONLY_FLUID, phi, phi_min, weight, inner, grad, 0.0, *NO_WALL)
    assert np.allclose(grad[inner], slope, rtol=0.02, atol=0.02)

    u = state.position * slope
    div = np.zeros(state.size)
    divergence(particles, nl.rows, ONLY_FLUID, u, weight, inner, div)
    assert np.allclose(div[inner], slope.sum(), rtol=0.01)


def test_lattice_constants_known_values():
    # 2D r_e = 2.1 l0: 4 points at 1, 4 at √2, 4 at 2 (Koshizuka & Oka's usual n0 = 6.539...)
    n0, lam = lattice_constants(2.1, 2)
    expected = 4 * (2.1 - 1) + 4 * (2.1 / np.sqrt(2) - 1) + 4 * (2.1 / 2 - 1)
    assert n0 == pytest.approx(expected)
    assert lam == pytest.approx((4 * 1.1 + 4 * 2 * (2.1 / np.sqrt(2) - 1) + 4 * 4 * 0.05)
                                / expected)


@pytest.mark.parametrize("dimension", [2, 3])
def test_neighbor_list_matches_brute_force(dimension):
    rng = np.random.default_rng(1)
    n = 600
    pos = rng.uniform(0, 1.0, (n, 3))
    if dimension == 2:
        pos[:, 1] = 0.0
    kind = np.full(n, Kind.FLUID, dtype=np.int8)
    radius = 0.17
    nl = neighbor_list(pos, kind, radius, KINDS)
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    for i in range(n):
        expected = set(np.flatnonzero((dist[i] < radius) & (np.arange(n) != i)))
        assert set(nl.index[nl.start[i]:nl.start[i + 1]]) == expected


@pytest.mark.parametrize("capacity", [0, 8, 200])
def test_one_scan_search_gives_the_two_scan_list(capacity):
    """Rows written into slots of ``capacity`` (8: most rows overflow and the
    search falls back to counting first) are the two-scan list, entry for entry."""
    rng = np.random.default_rng(2)
    pos = rng.uniform(0, 1.0, (800, 3))
    kind = rng.choice([Kind.FLUID, Kind.WALL, Kind.DUMMY], 800).astype(np.int8)
    two_scans = neighbor_list(pos, kind, 0.15, KINDS)
    one_scan = neighbor_list(pos, kind, 0.15, KINDS, capacity=capacity)
    assert np.array_equal(one_scan.start, two_scans.start)
    assert np.array_equal(one_scan.index, two_scans.index)
    counts = np.diff(two_scans.start)
    assert one_scan.capacity == capacity
    assert one_scan.overflow == (np.count_nonzero(counts > capacity) if capacity else 0)
    if capacity == 8:
        assert one_scan.overflow > 0


def test_dummy_particles_get_no_rows():
    pos = np.array([[0.0, 0, 0], [0.05, 0, 0], [0.1, 0, 0]])
    kind = np.array([Kind.FLUID, Kind.DUMMY, Kind.WALL], dtype=np.int8)
    nl = neighbor_list(pos, kind, 0.2, KINDS)
    assert nl.start[2] - nl.start[1] == 0
    assert nl.start[1] - nl.start[0] == 2
    assert nl.start[3] - nl.start[2] == 2
