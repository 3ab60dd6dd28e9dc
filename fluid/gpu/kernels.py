"""The GPU kernels of the MPS step: one thread per particle (or PPE row, or
cell) around the formulas of :mod:`fluid.pointwise`, compiled for the device
by numba-cuda, and the few primitives the step needs besides (an exclusive
scan, reductions, a stable bin sort, gathers).

Every kernel takes plain device arrays and numbers (no named tuples) and
returns nothing; the launch size is the length its first comment names.
Threads that fall past the end return at once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import config, cuda

from .. import pointwise
from ..kinds import Kind

#: whether Numba's CUDA simulator stands in for the GPU (NUMBA_ENABLE_CUDASIM=1)
SIMULATED = bool(config.ENABLE_CUDASIM)

#: the formulas compiled for the device
at = pointwise.compiled(cuda.jit(device=True), "cuda")

#: threads per block; the simulator runs each thread as a Python thread, so
#: it gets small blocks
THREADS = 32 if SIMULATED else 128
#: entries one thread of the scan adds up in turn
SCAN_CHUNK = 64

FLUID = int(Kind.FLUID)
WALL = int(Kind.WALL)


def launch(kernel, n: int):
    """``kernel`` configured for n threads (at least one block)."""
    return kernel[max(1, (n + THREADS - 1) // THREADS), THREADS]


# ---------------------------------------------------------------- primitives
@cuda.jit
def _chunk_sums(values, sums):
    """sums[c] = Σ values over chunk c (SCAN_CHUNK entries). Launch: chunks."""
    c = cuda.grid(1)
    if c < sums.shape[0]:
        total = 0
        for i in range(c * SCAN_CHUNK, min((c + 1) * SCAN_CHUNK, values.shape[0])):
            total += values[i]
        sums[c] = total


@cuda.jit
def _chunk_scan(values, chunk_offsets, out):
    """out[i]: the exclusive prefix sum at i, from its chunk's offset; out[n]
    the total. Launch: chunks."""
    c = cuda.grid(1)
    n = values.shape[0]
    if c >= chunk_offsets.shape[0] - 1:
        return
    running = chunk_offsets[c]
    for i in range(c * SCAN_CHUNK, min((c + 1) * SCAN_CHUNK, n)):
        out[i] = running
        running += values[i]
    if c == chunk_offsets.shape[0] - 2:
        out[n] = running


def exclusive_scan(values) -> tuple:
    """(offsets, total): the exclusive prefix sums of an integer or bool
    device array (n,) as int64 (n + 1,) — ``offsets[n]`` is the total — and
    the total as an int (the one number that comes back to the host).

    Each thread scans a chunk of SCAN_CHUNK entries in turn, after the
    chunks' own sums were scanned the same way (recursively): no shared
    memory and no barriers, which the simulator runs slowly."""
    n = values.shape[0]
    chunks = max(1, (n + SCAN_CHUNK - 1) // SCAN_CHUNK)
    out = cuda.device_array(n + 1, dtype=np.int64)
    sums = cuda.device_array(chunks, dtype=np.int64)
    launch(_chunk_sums, chunks)(values, sums)
    if chunks == 1:
        chunk_offsets = cuda.to_device(np.zeros(2, dtype=np.int64))
        chunk_offsets[1:2].copy_to_device(sums)
    else:
        chunk_offsets, _ = exclusive_scan(sums)
    launch(_chunk_scan, chunks)(values, chunk_offsets, out)
    return out, int(out[n:n + 1].copy_to_host()[0])


@cuda.reduce
def sum_of(a, b):
    """Σ of a device array (a fixed tree: the same sum every run)."""
    return a + b


@cuda.reduce
def max_of(a, b):
    """max of a device array."""
    return max(a, b)


@cuda.reduce
def min_of(a, b):
    """min of a device array."""
    return min(a, b)


@cuda.jit
def zero(out):
    """out[q] = 0 for a 1D array. Launch: len(out)."""
    q = cuda.grid(1)
    if q < out.shape[0]:
        out[q] = 0


@cuda.jit
def gather(source, index, out):
    """out[q] = source[index[q]] for a 1D array. Launch: len(index)."""
    q = cuda.grid(1)
    if q < index.shape[0]:
        out[q] = source[index[q]]


@cuda.jit
def gather_rows(source, index, out):
    """out[q, :] = source[index[q], :] for a 2D array. Launch: len(index)."""
    q = cuda.grid(1)
    if q < index.shape[0]:
        for a in range(source.shape[1]):
            out[q, a] = source[index[q], a]


@cuda.jit
def product(a, b, out):
    """out[q] = a_q b_q (the terms of a dot product). Launch: len(a)."""
    q = cuda.grid(1)
    if q < a.shape[0]:
        out[q] = a[q] * b[q]


@cuda.jit
def component(vectors, a, out):
    """out[i] = vectors[i, a]. Launch: N."""
    i = cuda.grid(1)
    if i < vectors.shape[0]:
        out[i] = vectors[i, a]


# ------------------------------------------------------------------- binning
@cuda.jit
def cells(position, origin, size, dims, cell):
    """cell[i]: the flat cell of particle i. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        cell[i] = at.cell_of(position, i, origin, size, dims)[3]


@cuda.jit
def count_cells(cell, count):
    """count[c] += particles in cell c. Launch: N."""
    i = cuda.grid(1)
    if i < cell.shape[0]:
        cuda.atomic.add(count, cell[i], 1)


@cuda.jit
def fill_cells(cell, fill, order):
    """Each particle into a slot of its cell (in no particular order). Launch: N."""
    i = cuda.grid(1)
    if i < cell.shape[0]:
        order[cuda.atomic.add(fill, cell[i], 1)] = i


@cuda.jit
def sort_cells(cell_start, order):
    """Each cell's particles by index (insertion sort of a few entries), so
    that the order is the CPU's stable counting sort. Launch: C."""
    c = cuda.grid(1)
    if c >= cell_start.shape[0] - 1:
        return
    for s in range(cell_start[c] + 1, cell_start[c + 1]):
        v = order[s]
        t = s - 1
        while t >= cell_start[c] and order[t] > v:
            order[t + 1] = order[t]
            t -= 1
        order[t + 1] = v


@cuda.jit
def mark_wet(cell, kind, awake, water, wet):
    """wet[c] = True for the cells holding an awake particle of a water kind. Launch: N."""
    i = cuda.grid(1)
    if i < cell.shape[0] and awake[i] and water[kind[i]]:
        wet[cell[i]] = True


@cuda.jit
def dilate(marked, dims, near):
    """near[c]: cell c or a neighbour of it is marked. Launch: C."""
    c = cuda.grid(1)
    if c < marked.shape[0]:
        near[c] = at.dilated_at(marked, dims, c)


@cuda.jit
def rows_needed(position, kind, awake, row_rule, origin, radius, coarse_dims, water_near, need):
    """need[i]: particle i gets a neighbour row. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        need[i] = at.needs_row_at(position, kind, awake, row_rule, i, origin, radius,
                                  coarse_dims, water_near)


@cuda.jit
def scan_cells(position, need, origin, size, dims, cell_start, order, radius2, reach, out, base,
               limit, count):
    """Row i of the neighbour list (its first ``limit`` entries from
    ``out[base[i]]``), its length into count[i]. Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    count[i] = 0
    if need[i]:
        count[i] = at.scan_cells_at(position, i, origin, size, dims, cell_start, order, radius2,
                                    reach, out, base[i], limit)


@cuda.jit
def cut_rows(position, start, index, radius2, out, base, limit, count):
    """Row i cut to √radius2 (m). Launch: N."""
    i = cuda.grid(1)
    if i < start.shape[0] - 1:
        count[i] = at.cut_row_at(position, start, index, i, radius2, out, base[i], limit)


@cuda.jit
def nan_flags(position, out):
    """out[i] = 1 where row i of position (N, 3) holds a NaN, else 0. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        out[i] = 0
        for a in range(3):
            if math.isnan(position[i, a]):
                out[i] = 1


@cuda.jit
def displacement2(position, reference, out):
    """out[i] = |r_i − reference_i|² (m²). Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        out[i] = at.displacement2_at(position, reference, i)


# ------------------------------------------------------------------ the step
@cuda.jit
def number_density(position, start, index, re, awake, keep_asleep, out):
    """out[i] = n_i; with ``keep_asleep`` a dormant particle keeps its own
    (the frozen n* of :meth:`fluid.Solver.free_surface`). Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and (awake[i] or not keep_asleep):
        out[i] = at.number_density_at(position, start, index, i, re)


@cuda.jit
def viscous_laplacian(position, kind, awake, start, index, use_kind, velocity, re, scale, out):
    """out[i] = ∇²u at the awake FLUID (zero elsewhere). Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    ax = ay = az = 0.0
    if kind[i] == FLUID and awake[i]:
        ax, ay, az = at.laplacian_at(position, kind, start, index, use_kind, velocity, i, re)
    out[i, 0] = scale * ax
    out[i, 1] = scale * ay
    out[i, 2] = scale * az


@cuda.jit
def accelerate(velocity, laplacian_u, kind, awake, nu, gravity, dt, viscous):
    """u* = u + Δt (ν ∇²u + g) at the awake FLUID. Launch: N."""
    i = cuda.grid(1)
    if i < velocity.shape[0] and kind[i] == FLUID and awake[i]:
        at.accelerate_at(velocity, laplacian_u, i, nu, gravity, dt, viscous)


@cuda.jit
def move(position, velocity, kind, awake, moves, dt):
    """r += Δt u for the awake particles of the kinds that move. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and awake[i] and moves[kind[i]]:
        at.move_at(position, velocity, i, dt)


@cuda.jit
def collide(position, velocity, kind, awake, start, index, d2, restitution, new_v):
    """The awake FLUID's velocities after the collision model into new_v. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and kind[i] == FLUID and awake[i]:
        new_v[i, 0], new_v[i, 1], new_v[i, 2] = at.collide_at(position, velocity, kind, start,
                                                             index, i, d2, restitution)


@cuda.jit
def shift_velocity(position, velocity, kind, awake, new_v, dt):
    """The awake FLUID takes new_v and moves by Δt times the change. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and kind[i] == FLUID and awake[i]:
        at.shift_velocity_at(position, velocity, i, new_v[i, 0], new_v[i, 1], new_v[i, 2], dt)


@cuda.jit
def classify(position, kind, awake, start, index, n_star, pressure_role, water, beta_n0, re_n,
             re_lap, asymmetry_n0, wall_asymmetry, unknown, surface, imposed):
    """Each particle's role in the PPE (:func:`fluid.pointwise.classify_at`);
    ``wall_asymmetry`` (N, 3) the surface walls' Σ w r/‖r‖, or (0, 3) for
    none. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        sx = sy = sz = 0.0
        if wall_asymmetry.shape[0] > 0:
            sx, sy, sz = wall_asymmetry[i, 0], wall_asymmetry[i, 1], wall_asymmetry[i, 2]
        unknown[i], surface[i], imposed[i] = at.classify_at(
            position, kind, awake, start, index, n_star, pressure_role, water, i, surface[i],
            beta_n0, re_n, re_lap, asymmetry_n0, sx, sy, sz)


@cuda.jit
def standard_source(n_star, n0, factor, out):
    """out[i] = factor (n*_i − n0)/n0, factor = γρ/Δt². Launch: N."""
    i = cuda.grid(1)
    if i < n_star.shape[0]:
        out[i] = factor * (n_star[i] - n0) / n0


@cuda.jit
def mixed_source(position, kind, unknown, start, index, use_kind, velocity, re, scale, n_k, n0,
                 div_factor, density_factor, walls, wall_factor, out):
    """out[i] = −(1−γ)ρ/Δt ∇·u* + γρ/Δt² (n^k − n0)/n0 (the divergence only
    at the unknowns, as on the CPU; with the surface walls' share
    ``wall_factor`` × :func:`fluid.pointwise.wall_divergence_at` where
    ``walls`` (N, 19) has rows). Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    div = 0.0
    if unknown[i]:
        div = scale * at.divergence_at(position, kind, start, index, use_kind, velocity, i, re)
        if walls.shape[0] > 0:
            div += wall_factor * at.wall_divergence_at(walls, i, velocity)
    out[i] = div_factor * div + density_factor * (n_k[i] - n0) / n0


@cuda.jit
def number_rows(unknown, offsets, row, particle):
    """row[i]: the PPE row of an unknown (−1 elsewhere); particle[row] = i. Launch: N."""
    i = cuda.grid(1)
    if i >= unknown.shape[0]:
        return
    row[i] = -1
    if unknown[i]:
        row[i] = offsets[i]
        particle[offsets[i]] = i


@cuda.jit
def row_room(start, particle, source, room, rhs_source):
    """room[q]: slots of row q (its list row and the diagonal); its source. Launch: M."""
    q = cuda.grid(1)
    if q < particle.shape[0]:
        i = particle[q]
        room[q] = start[i + 1] - start[i] + 1
        rhs_source[q] = source[i]


@cuda.jit
def fill_rows(position, start, index, row, imposed, known_pressure, particle, re, coef, shift,
              source, cols, vals, base, length, diag, rhs):
    """Each PPE row into its slot (:func:`fluid.pointwise.fill_row_at`). Launch: M."""
    q = cuda.grid(1)
    if q < particle.shape[0]:
        length[q], diag[q], rhs[q] = at.fill_row_at(position, start, index, row, imposed,
                                                    known_pressure, particle[q], q, re, coef,
                                                    shift, source[q], cols, vals, base[q])


@cuda.jit
def compact(buf, base, start, out):
    """Row i from ``buf[base[i]:]`` to ``out[start[i]:start[i + 1]]``. Launch: rows."""
    i = cuda.grid(1)
    if i < start.shape[0] - 1:
        for k in range(start[i + 1] - start[i]):
            out[start[i] + k] = buf[base[i] + k]


@cuda.jit
def spmv(indptr, cols, vals, x, y, xy):
    """y = A x; xy[q] = x_q y_q (for x·A x). Launch: M."""
    q = cuda.grid(1)
    if q < x.shape[0]:
        acc = at.row_product_at(indptr, cols, vals, x, q)
        y[q] = acc
        xy[q] = acc * x[q]


@cuda.jit
def residual(b, ax, inv_diag, r, z, p, rz, rr):
    """r = b − A x, z = p = M⁻¹ r, and the terms of r·z and r·r. Launch: M."""
    q = cuda.grid(1)
    if q < b.shape[0]:
        r[q] = b[q] - ax[q]
        z[q] = inv_diag[q] * r[q]
        p[q] = z[q]
        rz[q] = r[q] * z[q]
        rr[q] = r[q] * r[q]


@cuda.jit
def cg_update(x, r, z, p, aq, alpha, inv_diag, rz, rr):
    """x += αp; r −= α A p; z = M⁻¹ r; the terms of r·z and r·r. Launch: M."""
    k = cuda.grid(1)
    if k < x.shape[0]:
        x[k] += alpha * p[k]
        r[k] -= alpha * aq[k]
        z[k] = inv_diag[k] * r[k]
        rz[k] = r[k] * z[k]
        rr[k] = r[k] * r[k]


@cuda.jit
def cg_direction(p, z, beta):
    """p = z + β p. Launch: M."""
    k = cuda.grid(1)
    if k < p.shape[0]:
        p[k] = z[k] + beta * p[k]


# ----------------------------------------------------------------- deflation
@cuda.jit
def first_row(cell, first):
    """first[c] = the lowest row in cell c (``first`` starts above every row). Launch: M."""
    q = cuda.grid(1)
    if q < cell.shape[0]:
        cuda.atomic.min(first, cell[q], q)


@cuda.jit
def opens_cell(cell, first, out):
    """out[q]: row q is the first of its cell. Launch: M."""
    q = cuda.grid(1)
    if q < cell.shape[0]:
        out[q] = first[cell[q]] == q


@cuda.jit
def number_subdomains(cell, first, offsets, agg):
    """agg[q]: the subdomain of row q, cells numbered in order of their first
    row (:func:`fluid.ppe.aggregate_rows`). Launch: M."""
    q = cuda.grid(1)
    if q < cell.shape[0]:
        agg[q] = offsets[first[cell[q]]]


@cuda.jit
def coarse_rows(indptr, cols, vals, agg, w_cols, w_vals, w_len):
    """W = A Z padded to A's pattern (:func:`fluid.pointwise.sum_by_subdomain_at`).
    Launch: M."""
    q = cuda.grid(1)
    if q < w_len.shape[0]:
        w_len[q] = at.sum_by_subdomain_at(indptr[q], indptr[q + 1], cols, vals, agg, w_cols,
                                          w_vals, indptr[q])


@cuda.jit
def slot_subdomains(indptr, w_cols, w_len, none, bucket, slot_row):
    """For each slot of A's pattern: the subdomain of its W entry (``none``
    past the row's entries) and its row. Launch: M."""
    q = cuda.grid(1)
    if q < w_len.shape[0]:
        for k in range(indptr[q], indptr[q + 1]):
            bucket[k] = w_cols[k] if k - indptr[q] < w_len[q] else none
            slot_row[k] = q


@cuda.jit
def transpose_entries(order, slot_row, w_vals, t_cols, t_vals):
    """Wᵀ's entries from the slots sorted by subdomain (then by row). Launch: slots."""
    s = cuda.grid(1)
    if s < order.shape[0]:
        t_cols[s] = slot_row[order[s]]
        t_vals[s] = w_vals[order[s]]


@cuda.jit
def coarse_entries(t_ptr, t_cols, t_vals, agg, cols, vals, count):
    """Row c of E = Wᵀ Z into the slots of Wᵀ's row c
    (:func:`fluid.pointwise.sum_by_subdomain_at`); count[c] how many. Launch: k."""
    c = cuda.grid(1)
    if c < count.shape[0]:
        count[c] = at.sum_by_subdomain_at(t_ptr[c], t_ptr[c + 1], t_cols, t_vals, agg, cols,
                                          vals, t_ptr[c])


@cuda.jit
def gather_coarse(t_ptr, cols, vals, count, offsets, out_rows, out_cols, out_vals):
    """E's entries row by row, compacted. Launch: k."""
    c = cuda.grid(1)
    if c < count.shape[0]:
        for e in range(count[c]):
            out_rows[offsets[c] + e] = c
            out_cols[offsets[c] + e] = cols[t_ptr[c] + e]
            out_vals[offsets[c] + e] = vals[t_ptr[c] + e]


@cuda.jit
def csr_apply(indptr, cols, vals, x, y):
    """y = A x for a CSR matrix of any shape. Launch: its rows."""
    q = cuda.grid(1)
    if q < y.shape[0]:
        y[q] = at.row_product_at(indptr, cols, vals, x, q)


@cuda.jit
def restrict(z_start, z_order, r, g):
    """g[c] = Σ r over subdomain c's rows, in row order (Zᵀ r). Launch: k."""
    c = cuda.grid(1)
    if c < g.shape[0]:
        total = 0.0
        for s in range(z_start[c], z_start[c + 1]):
            total += r[z_order[s]]
        g[c] = total


@cuda.jit
def prolong_add(x, e, agg, scale):
    """x += scale · Z e (:func:`fluid.pointwise.prolong_add_at`). Launch: M."""
    q = cuda.grid(1)
    if q < x.shape[0]:
        at.prolong_add_at(x, e, agg, scale, q)


@cuda.jit
def deflated_direction(p, z, beta, e, agg):
    """p = β p + z − Z e (:func:`fluid.pointwise.deflated_direction_at`). Launch: M."""
    q = cuda.grid(1)
    if q < p.shape[0]:
        at.deflated_direction_at(p, z, beta, e, agg, q)


@cuda.jit
def inverse_or_one(diag, jacobi, out):
    """out = 1/diag (Jacobi) or 1 (plain CG). Launch: M."""
    q = cuda.grid(1)
    if q < diag.shape[0]:
        out[q] = 1.0 / diag[q] if jacobi else 1.0


@cuda.jit
def set_pressure(x, particle, clamp, pressure):
    """The solved unknowns into pressure (its other entries hold the known
    pressures), negatives clamped at 0. Launch: M."""
    q = cuda.grid(1)
    if q < particle.shape[0]:
        value = x[q]
        if clamp and value < 0.0:
            # not max(): a NaN must reach the domain check
            value = 0.0
        pressure[particle[q]] = value


@cuda.jit
def local_minimum(position, kind, start, index, use_kind, phi, re, out):
    """out[i] = φ̂_i. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        out[i] = at.local_minimum_at(position, kind, start, index, use_kind, phi, i, re)


@cuda.jit
def pressure_gradient(position, kind, awake, start, index, use_kind, pressure, p_min, re, scale,
                      dim, correction, wall_sum, wall_moment, out):
    """out[i] = ∇p at the awake FLUID (zero elsewhere), from the surface walls'
    shares ``wall_sum`` (N, 3) and ``wall_moment`` (N, 3, 3) where they have
    rows. Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    gx = gy = gz = 0.0
    if kind[i] == FLUID and awake[i]:
        sums = at.gradient_sums_at(position, kind, start, index, use_kind, pressure, p_min[i], i,
                                   re, wall_sum, wall_moment)
        gx, gy, gz = at.scaled_gradient(sums[0], sums[1], sums[2], sums[3], sums[4], sums[5],
                                        sums[6], sums[7], sums[8], scale, dim, correction)
    out[i, 0] = gx
    out[i, 1] = gy
    out[i, 2] = gz


# ------------------------------------------------------ walls without particles
#: scratch sizes of :func:`fluid.pointwise.wall_sums_at` (a table's width in
#: 3D; the channel's faces, at most six)
WALL_WIDTH, WALL_FACES = 19, 6


@cuda.jit
def wall_sums(position, faces, boxes, spacing, radius, world, v1, v2, v3, grid, out):
    """out (N, 19): each particle's surface-wall sums
    (:func:`fluid.pointwise.wall_sums_at`). Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    table = cuda.local.array(WALL_WIDTH, np.float64)
    s = cuda.local.array(3, np.float64)
    normal = cuda.local.array(3, np.int64)
    signs = cuda.local.array(3, np.float64)
    axes = cuda.local.array(3, np.int64)
    near = cuda.local.array(WALL_FACES, np.int64)
    thin = cuda.local.array(3, np.float64)
    shifted = cuda.local.array(3, np.float64)
    slot = cuda.local.array(3, np.int64)
    lateral = cuda.local.array(3, np.float64)
    at.wall_sums_at(i, position, faces, boxes, spacing, radius, world, v1, v2, v3, grid, out,
                    table, s, normal, signs, axes, near, thin, shifted, slot, lateral)


@cuda.jit
def of_kind(kind, value, out):
    """out[i]: particle i is of kind ``value``. Launch: N."""
    i = cuda.grid(1)
    if i < kind.shape[0]:
        out[i] = kind[i] == value


@cuda.jit
def add_wall_density(walls, awake, keep_asleep, out):
    """out[i] += the surface walls' Σ w (with ``keep_asleep``, not at a
    dormant particle, whose n* stays frozen). Launch: N."""
    i = cuda.grid(1)
    if i < out.shape[0] and (awake[i] or not keep_asleep):
        out[i] += walls[i, 0]


@cuda.jit
def add_wall_viscous(walls, velocity, kind, awake, scale, lap_u):
    """:func:`fluid.pointwise.add_wall_viscous_at` at the awake FLUID. Launch: N."""
    i = cuda.grid(1)
    if i < velocity.shape[0] and kind[i] == FLUID and awake[i]:
        at.add_wall_viscous_at(walls, i, velocity, scale, lap_u)


@cuda.jit
def add_wall_lever(walls, particle, spacing, gravity, factor, rhs):
    """rhs[q] += factor · :func:`fluid.pointwise.wall_lever_at` of particle[q]. Launch: M."""
    q = cuda.grid(1)
    if q < particle.shape[0]:
        rhs[q] += factor * at.wall_lever_at(walls, particle[q], spacing, gravity)


@cuda.jit
def wall_pressure(position, kind, start, index, use_kind, pressure, walls, re, spacing, density,
                  gravity, out):
    """out[i]: the pressure particle i's walls hold
    (:func:`fluid.pointwise.wall_pressure_at`). Launch: N."""
    i = cuda.grid(1)
    if i < out.shape[0]:
        out[i] = at.wall_pressure_at(position, kind, start, index, use_kind, pressure, walls, i,
                                     re, spacing, density, gravity)


@cuda.jit
def wall_gradient(walls, pressure, p_min, spacing, density, gravity, wall_sum, wall_moment):
    """wall_sum (N, 3): :func:`fluid.pointwise.wall_gradient_at`; wall_moment
    (N, 3, 3): the walls' Σ w r ⊗ r/‖r‖². Launch: N."""
    i = cuda.grid(1)
    if i >= pressure.shape[0]:
        return
    wall_sum[i, 0], wall_sum[i, 1], wall_sum[i, 2] = at.wall_gradient_at(
        walls, i, pressure[i], p_min[i], spacing, density, gravity)
    for a in range(3):
        for b in range(3):
            wall_moment[i, a, b] = walls[i, 7 + 3 * a + b]


@cuda.jit
def guard(position, velocity, kind, awake, faces, boxes, axes, distance, restitution):
    """The awake FLUID turned back off the faces and boxes it comes within
    ``distance`` (m) of (:func:`fluid.pointwise.guard_faces_at`, then
    :func:`fluid.pointwise.guard_boxes_at`). Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and kind[i] == FLUID and awake[i]:
        at.guard_faces_at(position, velocity, i, faces, distance, restitution)
        at.guard_boxes_at(position, velocity, i, boxes, axes, distance, restitution)


@cuda.jit
def correct(position, velocity, kind, awake, grad_p, dt, density, flat):
    """u' = −(Δt/ρ)∇p, u += u', r += Δt u' at the awake FLUID; in 2D (``flat``)
    its y set to 0, as the CPU does. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0] and kind[i] == FLUID and awake[i]:
        at.correct_at(position, velocity, grad_p, i, dt, density)
        if flat:
            position[i, 1] = 0.0
            velocity[i, 1] = 0.0


@cuda.jit
def place(body_id, body_local, center, rotation, velocity, omega, position, out_velocity):
    """Every body particle at its body's pose and rigid velocity. Launch: N."""
    i = cuda.grid(1)
    if i < body_id.shape[0] and body_id[i] >= 0:
        at.place_at(body_id, body_local, center, rotation, velocity, omega, i, position,
                    out_velocity)


@cuda.jit
def feels_force(kind, body_id, body_area, needs_force, out):
    """out[i]: particle i is on a face of a body whose force is wanted. Launch: N."""
    i = cuda.grid(1)
    if i < kind.shape[0]:
        out[i] = at.feels_force_at(kind, body_id, body_area, needs_force, i)


@cuda.jit
def surface_forces(position, kind, pressure, start, index, use_kind, body_id, body_area,
                   rotation, dry, center, targets, re, half_pitch, dim, no_wall, no_moment, force,
                   torque):
    """The force on each surface particle and its torque about its body's
    centre, each (S, 3). Launch: S."""
    q = cuda.grid(1)
    if q >= targets.shape[0]:
        return
    i = targets[q]
    fx, fy, fz = at.face_force_at(position, kind, pressure, start, index, use_kind, body_id,
                                  body_area, rotation, dry, i, re, half_pitch, dim, no_wall,
                                  no_moment)
    force[q, 0], force[q, 1], force[q, 2] = fx, fy, fz
    torque[q, 0], torque[q, 1], torque[q, 2] = at.torque_at(position, center, body_id[i], i,
                                                            fx, fy, fz)


@cuda.jit
def fluid_in_box(position, kind, lo, hi, out):
    """out[i]: particle i is FLUID inside the box lo … hi. Launch: N."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        out[i] = at.fluid_in_box_at(position, kind, i, lo, hi)


@cuda.jit
def body_sums(targets, body_id, force, torque, out):
    """out[b, c]: Σ over body b's surface particles of force (c < 3) or
    torque (c ≥ 3), in target order (the sums np.bincount makes on the CPU).
    Launch: 6 B."""
    t = cuda.grid(1)
    if t >= out.shape[0] * 6:
        return
    b = t // 6
    c = t % 6
    acc = 0.0
    for q in range(targets.shape[0]):
        if body_id[targets[q]] == b:
            acc += force[q, c] if c < 3 else torque[q, c - 3]
    out[b, c] = acc


@cuda.jit
def mark_disturbed(cell, velocity, kind, awake, disturbs, speed2, source):
    """source[c] = True for the cells holding a disturbance. Launch: N."""
    i = cuda.grid(1)
    if i < cell.shape[0] and at.disturbs_at(velocity, kind, awake, disturbs, i, speed2):
        source[cell[i]] = True


@cuda.jit
def settle(cell, velocity, kind, awake, sleeps, near, first, changed):
    """Wake (or on the ``first`` call put to sleep) each particle by its
    cell's ``near``; changed[i] says whether it did. Launch: N."""
    i = cuda.grid(1)
    if i < cell.shape[0]:
        changed[i] = 1 if at.settle_at(velocity, kind, awake, sleeps, near[cell[i]], first,
                                       i) else 0


@cuda.jit
def frozen_pressure(awake, pressure, known):
    """known[i] = pressure[i] at each dormant particle. Launch: N."""
    i = cuda.grid(1)
    if i < awake.shape[0] and not awake[i]:
        known[i] = pressure[i]


@cuda.jit
def buffer_pressure(kind, position, density, gravity, top, known):
    """known[i]: the hydrostatic pressure at every INFLOW particle. Launch: N."""
    i = cuda.grid(1)
    if i < kind.shape[0] and kind[i] == pointwise.INFLOW_KIND:
        known[i] = at.hydrostatic_at(position, i, density, gravity, top)


@cuda.jit
def cross_plane(kind, position, x, crossed):
    """INFLOW particles at or past the plane x (m) become FLUID; crossed[i]
    says which. Launch: N."""
    i = cuda.grid(1)
    if i >= kind.shape[0]:
        return
    crossed[i] = 0
    if at.crossed_at(kind, position, i, x):
        kind[i] = FLUID
        crossed[i] = 1


@cuda.jit
def domain_codes(position, velocity, pressure, kind, contained, lo, hi, wall_top, closed,
                 tolerance, dimension, status):
    """status[i]: OK, LEFT, LEAKED or NOT_FINITE
    (:func:`fluid.pointwise.domain_code_at`). Launch: N."""
    i = cuda.grid(1)
    if i >= position.shape[0]:
        return
    status[i] = pointwise.OK
    if contained[kind[i]]:
        status[i] = at.domain_code_at(position, velocity, pressure, i, lo, hi, wall_top, closed,
                                      tolerance, dimension)


@cuda.jit
def moving_speed2(velocity, kind, out):
    """out[i] = |u_i|² for every particle but WALL (the Courant number's speed). Launch: N."""
    i = cuda.grid(1)
    if i < velocity.shape[0]:
        out[i] = 0.0
        if kind[i] != WALL:
            out[i] = velocity[i, 0] ** 2 + velocity[i, 1] ** 2 + velocity[i, 2] ** 2


@cuda.jit
def keep_flags(status, left, keep):
    """keep[i] = 1 unless status[i] is ``left``. Launch: N."""
    i = cuda.grid(1)
    if i < status.shape[0]:
        keep[i] = 0 if status[i] == left else 1


@cuda.jit
def kept_index(keep, offsets, index):
    """index[offsets[i]] = i for the kept particles. Launch: N."""
    i = cuda.grid(1)
    if i < keep.shape[0] and keep[i]:
        index[offsets[i]] = i
