"""The per-particle formulas of the MPS step, written once and compiled for each target.

Every formula here is a plain Python function of arrays, indices and numbers
that computes one particle's share of a stage: its number density, its
pressure gradient, its PPE row, its neighbours in the cell grid, its collision
impulse. A kernel is then only the loop around a formula: a ``prange`` loop
for the CPU (``fluid.operators``, ``fluid.kernels``, ``fluid.ppe``,
``fluid.neighbors``), one thread per particle for the GPU
(``fluid.gpu.kernels``). No formula is written twice, so that the GPU path
cannot drift from the CPU reference (docs/explanation/gpu.md).

:func:`compiled` compiles the whole set with one Numba decorator and links
the copies to each other: a formula that calls another calls that target's
copy. ``CPU`` is the set compiled by ``njit(inline="always")`` (the
kernels' loops inline them, as they would hand-written code); the GPU set is
made by ``fluid.gpu.kernels`` with ``cuda.jit(device=True)``.

Conventions: ``position`` and ``velocity`` are (N, 3) (m, m/s); ``start``
(N + 1,) and ``index`` are a CSR neighbour list (:class:`fluid.args.Rows`);
radii are in metres; a kind mask such as ``use_kind`` is (K,) bool by
:class:`fluid.Kind`. Formulas allocate nothing (a GPU thread cannot). A CPU
kernel takes the fields of its named tuples out before its ``prange`` loop:
passed to an inlined formula as ``slots.cols`` from inside the loop, the
formula's writes through them were lost (Numba 0.68).
"""

from __future__ import annotations

import math
import types

from numba import njit

from .kinds import P_FREE_SURFACE, P_IMPOSED, P_NONE, ROW_ALWAYS, ROW_NEVER, Kind

#: the FLUID kind: the collision model's equal-mass partner
FLUID_KIND = int(Kind.FLUID)
#: the BODY kind: the particles a body's pressure force is summed over
BODY_KIND = int(Kind.BODY)
#: the INFLOW kind: the buffer that becomes FLUID past the inflow plane
INFLOW_KIND = int(Kind.INFLOW)
#: what :func:`domain_code_at` says of a particle
OK, LEFT, LEAKED, NOT_FINITE = 0, 1, 2, 3


def weight_of(r, re):
    """MPS weight w(r) = r_e/r − 1 inside r_e, 0 outside (r > 0)."""
    if r >= re:
        return 0.0
    return re / r - 1.0


def offset(position, i, j):
    """r_ij = r_j − r_i as (dx, dy, dz) and ‖r_ij‖², for rows i, j of position (N, 3)."""
    dx = position[j, 0] - position[i, 0]
    dy = position[j, 1] - position[i, 1]
    dz = position[j, 2] - position[i, 2]
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


def cell_of(position, i, origin, size, dims):
    """The cell of particle i in the grid ``dims`` (3,) of edge ``size`` (m)
    from ``origin`` (3,), positions outside clamped to the edge cells:
    (cx, cy, cz) and the flat index ``(cx·dims[1] + cy)·dims[2] + cz``."""
    cx = min(max(int((position[i, 0] - origin[0]) / size), 0), dims[0] - 1)
    cy = min(max(int((position[i, 1] - origin[1]) / size), 0), dims[1] - 1)
    cz = min(max(int((position[i, 2] - origin[2]) / size), 0), dims[2] - 1)
    return cx, cy, cz, (cx * dims[1] + cy) * dims[2] + cz


def dilated_at(marked, dims, c):
    """Whether cell c of the grid ``dims`` (3,) or one of its 26 neighbours is
    ``marked`` ((C,) bool)."""
    cz = c % dims[2]
    cy = (c // dims[2]) % dims[1]
    cx = c // (dims[1] * dims[2])
    for ax in range(max(cx - 1, 0), min(cx + 2, dims[0])):
        for ay in range(max(cy - 1, 0), min(cy + 2, dims[1])):
            for az in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                if marked[(ax * dims[1] + ay) * dims[2] + az]:
                    return True
    return False


def needs_row_at(position, kind, awake, row_rule, i, origin, radius, coarse_dims, water_near):
    """Whether particle i gets its own neighbour row (``fluid.neighbors``):
    by its kind's ``row_rule`` ((K,) int8), FLUID always, DUMMY and INFLOW
    never, WALL/BODY where ``water_near`` ((C,) bool) marks its coarse cell of
    edge ``radius`` (m); a dormant particle never."""
    rule = row_rule[kind[i]]
    if rule == ROW_NEVER or not awake[i]:
        return False
    if rule == ROW_ALWAYS:
        return True
    return water_near[cell_of(position, i, origin, radius, coarse_dims)[3]]


def scan_cells_at(position, i, origin, size, dims, cell_start, order, radius2, reach, out, base,
                  limit):
    """The neighbours of i closer than √radius2 (m) in the cells within
    ``reach`` cells of its own (``cell_start`` (C + 1,), ``order`` (N,): the
    particles sorted by cell): the first ``limit`` into ``out[base:]``;
    returns how many there are."""
    cx, cy, cz, _ = cell_of(position, i, origin, size, dims)
    xi = position[i, 0]
    yi = position[i, 1]
    zi = position[i, 2]
    m = 0
    for ax in range(max(cx - reach, 0), min(cx + reach + 1, dims[0])):
        for ay in range(max(cy - reach, 0), min(cy + reach + 1, dims[1])):
            row = (ax * dims[1] + ay) * dims[2]
            c0 = row + max(cz - reach, 0)
            c1 = row + min(cz + reach + 1, dims[2])
            for s in range(cell_start[c0], cell_start[c1]):
                j = order[s]
                if j == i:
                    continue
                dx = position[j, 0] - xi
                dy = position[j, 1] - yi
                dz = position[j, 2] - zi
                if dx * dx + dy * dy + dz * dz < radius2:
                    if m < limit:
                        out[base + m] = j
                    m += 1
    return m


def cut_row_at(position, start, index, i, radius2, out, base, limit):
    """The entries of row i closer than √radius2 (m), in order: the first
    ``limit`` into ``out[base:]``; returns how many there are."""
    m = 0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        dx = position[j, 0] - position[i, 0]
        dy = position[j, 1] - position[i, 1]
        dz = position[j, 2] - position[i, 2]
        if dx * dx + dy * dy + dz * dz < radius2:
            if m < limit:
                out[base + m] = j
            m += 1
    return m


def displacement2_at(position, reference, i):
    """‖position_i − reference_i‖² (m²)."""
    dx = position[i, 0] - reference[i, 0]
    dy = position[i, 1] - reference[i, 1]
    dz = position[i, 2] - reference[i, 2]
    return dx * dx + dy * dy + dz * dz


def number_density_at(position, start, index, i, re):
    """n_i = Σ_j w(‖r_ij‖) over the listed neighbours of i."""
    s = 0.0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        dx, dy, dz, r2 = offset(position, i, j)
        r = math.sqrt(r2)
        if 0.0 < r < re:
            s += weight_of(r, re)
    return s


def local_minimum_at(position, kind, start, index, use_kind, phi, i, re):
    """φ̂_i = min of φ (N,) over i and its used neighbours within r_e."""
    phi_min = phi[i]
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if not use_kind[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re * re and phi[j] < phi_min:
            phi_min = phi[j]
    return phi_min


def gradient_sums_at(position, kind, start, index, use_kind, phi, phi_min_i, i, re, wall_sum,
                     wall_moment):
    """The unscaled sums of the MPS gradient at i: Σ (φ_j − φ̂_i) r_ij w_ij/‖r_ij‖²
    (3 values, φ/m) and the moment matrix's Σ w_ij r_ij ⊗ r_ij/‖r_ij‖² (xx, xy,
    xz, yy, yz, zz), over the used neighbours within r_e, starting from the
    surface walls' shares ``wall_sum`` (N, 3) and ``wall_moment`` (N, 3, 3)
    where they have rows."""
    gx = gy = gz = 0.0
    cxx = cxy = cxz = cyy = cyz = czz = 0.0
    if wall_sum.shape[0] > 0:
        gx, gy, gz = wall_sum[i, 0], wall_sum[i, 1], wall_sum[i, 2]
        cxx, cxy, cxz = wall_moment[i, 0, 0], wall_moment[i, 0, 1], wall_moment[i, 0, 2]
        cyy, cyz, czz = wall_moment[i, 1, 1], wall_moment[i, 1, 2], wall_moment[i, 2, 2]
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if not use_kind[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re * re:
            w = weight_of(math.sqrt(r2), re) / r2
            c = (phi[j] - phi_min_i) * w
            gx += c * dx
            gy += c * dy
            gz += c * dz
            cxx += w * dx * dx
            cxy += w * dx * dy
            cxz += w * dx * dz
            cyy += w * dy * dy
            cyz += w * dy * dz
            czz += w * dz * dz
    return gx, gy, gz, cxx, cxy, cxz, cyy, cyz, czz


def scaled_gradient(gx, gy, gz, cxx, cxy, cxz, cyy, cyz, czz, scale, dim, correction):
    """The gradient (3 values) from the sums of :func:`gradient_sums_at`:
    times ``scale`` = d/n0, and with ``correction`` > 0 times the inverse
    moment matrix where its determinant exceeds ``correction`` (see
    ``fluid.operators.gradient``)."""
    gx *= scale
    gy *= scale
    gz *= scale
    if correction > 0.0:
        cxx *= scale
        cxz *= scale
        czz *= scale
        if dim == 2:
            det = cxx * czz - cxz * cxz
            if det > correction:
                gx, gz = (czz * gx - cxz * gz) / det, (cxx * gz - cxz * gx) / det
        else:
            cxy *= scale
            cyy *= scale
            cyz *= scale
            m00 = cyy * czz - cyz * cyz
            m01 = cxz * cyz - cxy * czz
            m02 = cxy * cyz - cxz * cyy
            det = cxx * m00 + cxy * m01 + cxz * m02
            if det > correction:
                m11 = cxx * czz - cxz * cxz
                m12 = cxy * cxz - cxx * cyz
                m22 = cxx * cyy - cxy * cxy
                gx, gy, gz = ((m00 * gx + m01 * gy + m02 * gz) / det,
                              (m01 * gx + m11 * gy + m12 * gz) / det,
                              (m02 * gx + m12 * gy + m22 * gz) / det)
    return gx, gy, gz


def laplacian_at(position, kind, start, index, use_kind, phi, i, re):
    """The unscaled MPS Laplacian of a vector field φ (N, 3) at i:
    Σ (φ_j − φ_i) w_ij over the used neighbours within r_e (3 values)."""
    ax = ay = az = 0.0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if not use_kind[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        r = math.sqrt(r2)
        if 0.0 < r < re:
            w = weight_of(r, re)
            ax += (phi[j, 0] - phi[i, 0]) * w
            ay += (phi[j, 1] - phi[i, 1]) * w
            az += (phi[j, 2] - phi[i, 2]) * w
    return ax, ay, az


def divergence_at(position, kind, start, index, use_kind, u, i, re):
    """The unscaled MPS divergence of u (N, 3) at i: Σ (u_j − u_i)·r_ij w_ij/‖r_ij‖²."""
    s = 0.0
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if not use_kind[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re * re:
            du = ((u[j, 0] - u[i, 0]) * dx + (u[j, 1] - u[i, 1]) * dy
                  + (u[j, 2] - u[i, 2]) * dz)
            s += du * weight_of(math.sqrt(r2), re) / r2
    return s


def accelerate_at(velocity, laplacian_u, i, nu, gravity, dt, viscous):
    """u_i += Δt (ν ∇²u_i + g); ``laplacian_u`` (N, 3) is read only when ``viscous``."""
    for a in range(3):
        acc = gravity[a]
        if viscous:
            acc += nu * laplacian_u[i, a]
        velocity[i, a] += dt * acc


def move_at(position, velocity, i, dt):
    """r_i += Δt u_i."""
    for a in range(3):
        position[i, a] += dt * velocity[i, a]


def collide_at(position, velocity, kind, start, index, i, d2, restitution):
    """The velocity of i after the collision model (MPS-Basic, see
    ``fluid.kernels.collide``) with its listed neighbours closer than √d2 (m):
    (vx, vy, vz)."""
    vx = velocity[i, 0]
    vy = velocity[i, 1]
    vz = velocity[i, 2]
    for k in range(start[i], start[i + 1]):
        j = index[k]
        dx, dy, dz, r2 = offset(position, i, j)
        if not 0.0 < r2 < d2:
            continue
        approach = ((velocity[i, 0] - velocity[j, 0]) * dx
                    + (velocity[i, 1] - velocity[j, 1]) * dy
                    + (velocity[i, 2] - velocity[j, 2]) * dz)
        if approach <= 0.0:
            continue
        share = 0.5 if kind[j] == FLUID_KIND else 1.0
        c = (1.0 + restitution) * share * approach / r2
        vx -= c * dx
        vy -= c * dy
        vz -= c * dz
    return vx, vy, vz


def shift_velocity_at(position, velocity, i, vx, vy, vz, dt):
    """u_i becomes (vx, vy, vz) and r_i moves by Δt times the change."""
    position[i, 0] += dt * (vx - velocity[i, 0])
    position[i, 1] += dt * (vy - velocity[i, 1])
    position[i, 2] += dt * (vz - velocity[i, 2])
    velocity[i, 0] = vx
    velocity[i, 1] = vy
    velocity[i, 2] = vz


def asymmetry_at(position, start, index, i, re_n, sx, sy, sz):
    """``|Σ_j w_ij r_ij/|r_ij||`` over every neighbour of i within re_n
    (unnormalised), starting from the wall's share (sx, sy, sz)."""
    for m in range(start[i], start[i + 1]):
        j = index[m]
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re_n * re_n:
            r = math.sqrt(r2)
            c = (re_n / r - 1.0) / r
            sx += c * dx
            sy += c * dy
            sz += c * dz
    return math.sqrt(sx * sx + sy * sy + sz * sz)


def feels_water_at(position, start, index, kind, water, i, re_lap):
    """Whether some particle of a ``water`` kind ((K,) bool) lies within re_lap of i."""
    for m in range(start[i], start[i + 1]):
        j = index[m]
        if not water[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if r2 < re_lap * re_lap:
            return True
    return False


#: the share of β n0 below which no neighbourhood surrounds a FLUID particle,
#: whatever its asymmetry: the asymmetry never exceeds n*, so below the
#: threshold (times n0) every particle would pass the test, and spray so
#: admitted is a pressure unknown whose row has almost no weight
#: (docs/results/validation.md)
SURROUNDED = 0.5


def classify_at(position, kind, awake, start, index, n_star, pressure_role, water, i, surface_i,
                beta_n0, re_n, re_lap, asymmetry_n0, sx, sy, sz):
    """Particle i's role in the PPE (see ``fluid.kernels.classify``):
    (unknown, on the free surface, imposes its known pressure). ``surface_i``
    is its surface flag of the last step (a dormant particle keeps it);
    (sx, sy, sz) the surface walls' share of the asymmetry sum."""
    role = pressure_role[kind[i]]
    if not awake[i] and role != P_NONE:
        return False, surface_i, True
    if role == P_NONE or role == P_IMPOSED:
        return False, False, role == P_IMPOSED
    if start[i + 1] == start[i]:
        # no water near enough to give it a list: n* = 0, a dry boundary
        # particle at p = 0 (the hull of a floating body above the water)
        return False, False, role != P_FREE_SURFACE
    dense = n_star[i] >= beta_n0
    if role == P_FREE_SURFACE:
        if not dense and asymmetry_n0 > 0.0 and n_star[i] >= SURROUNDED * beta_n0:
            dense = asymmetry_at(position, start, index, i, re_n, sx, sy, sz) < asymmetry_n0
        return dense, not dense, not dense
    if dense:
        return feels_water_at(position, start, index, kind, water, i, re_lap), False, False
    return False, False, True


def fill_row_at(position, start, index, row, imposed, known_pressure, i, q, re, coef, shift,
                source_q, cols, vals, base):
    """PPE row q (particle i) into ``cols``/``vals`` from ``base``, the diagonal
    first: a = coef·w_ij per neighbour within r_e that is an unknown
    (``row`` (N,) its row, −1 if none) or ``imposed`` (its ``known_pressure``
    moves to the right-hand side). Returns (entries, diagonal, right-hand side)."""
    m = base + 1
    d = shift
    b = source_q
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if row[j] < 0 and not imposed[j]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if not 0.0 < r2 < re * re:
            continue
        a = coef * weight_of(math.sqrt(r2), re)
        d += a
        if row[j] >= 0:
            cols[m] = row[j]
            vals[m] = -a
            m += 1
        else:
            b += a * known_pressure[j]
    cols[base] = q
    vals[base] = d
    return m - base, d, b


def row_product_at(indptr, cols, vals, x, q):
    """(A x)_q for A in CSR (``indptr``, ``cols``, ``vals``)."""
    acc = 0.0
    for k in range(indptr[q], indptr[q + 1]):
        acc += vals[k] * x[cols[k]]
    return acc


def sum_by_subdomain_at(lo, hi, cols, vals, agg, out_cols, out_vals, first):
    """The entries lo:hi of a CSR row (``cols``, ``vals``) summed by the
    subdomain ``agg`` of their column, in order of first touch, into
    ``out_cols``/``out_vals`` from slot ``first``; returns how many. Row q
    of W = A Z (Z the subdomains' indicator) from A's row, padded to A's
    pattern, and row c of E = Zᵀ A Z = Wᵀ Z from Wᵀ's (deflated PCG,
    ``fluid.ppe``)."""
    n = first
    for k in range(lo, hi):
        c = agg[cols[k]]
        s = first
        while s < n and out_cols[s] != c:
            s += 1
        if s == n:
            out_cols[n] = c
            out_vals[n] = 0.0
            n += 1
        out_vals[s] += vals[k]
    return n - first


def prolong_add_at(x, e, agg, scale, q):
    """x_q += scale · (Z e)_q = scale · e[agg[q]]."""
    x[q] += scale * e[agg[q]]


def deflated_direction_at(p, z, beta, e, agg, q):
    """p_q = β p_q + z_q − (Z e)_q."""
    p[q] = beta * p[q] + z[q] - e[agg[q]]


def correct_at(position, velocity, grad_p, i, dt, density):
    """u' = −(Δt/ρ)∇p_i; u_i += u'; r_i += Δt u'."""
    for a in range(3):
        du = -dt / density * grad_p[i, a]
        velocity[i, a] += du
        position[i, a] += dt * du


def domain_code_at(position, velocity, pressure, i, lo, hi, wall_top, closed, tolerance,
                   dimension):
    """Where particle i is against the domain (:mod:`fluid.boundaries.domain`):
    OK, LEFT (an open face or over a wall top), LEAKED (beyond a closed face
    by more than ``tolerance``, m) or NOT_FINITE. ``lo``, ``hi`` (3,) the
    fluid region (m); ``closed`` (5,) bool: x_lo, x_hi, y_lo, y_hi, floor."""
    finite = math.isfinite(pressure[i])
    for a in range(3):
        finite = finite and math.isfinite(position[i, a]) and math.isfinite(velocity[i, a])
    if not finite:
        return NOT_FINITE
    z = position[i, 2]
    if z < lo[2] - tolerance:
        return LEAKED
    code = OK
    for a in range(2):
        if a == 1 and dimension == 2:
            continue
        for side in range(2):
            beyond = (lo[a] - position[i, a]) if side == 0 else (position[i, a] - hi[a])
            if beyond <= 0.0:
                continue
            if z > wall_top or not closed[2 * a + side]:
                code = LEFT
            elif beyond > tolerance and code == OK:
                code = LEAKED
    return code


def place_at(body_id, body_local, center, rotation, velocity, omega, i, position,
             out_velocity):
    """Body particle i (body ``body_id[i]`` ≥ 0) rigidly at its body's pose:
    r = c + R r_local, u = v + ω × (r − c); ``center``, ``velocity``,
    ``omega`` (B, 3), ``rotation`` (B, 3, 3)."""
    b = body_id[i]
    for a in range(3):
        arm = 0.0
        for c in range(3):
            arm += rotation[b, a, c] * body_local[i, c]
        position[i, a] = center[b, a] + arm
    rx = position[i, 0] - center[b, 0]
    ry = position[i, 1] - center[b, 1]
    rz = position[i, 2] - center[b, 2]
    out_velocity[i, 0] = velocity[b, 0] + omega[b, 1] * rz - omega[b, 2] * ry
    out_velocity[i, 1] = velocity[b, 1] + omega[b, 2] * rx - omega[b, 0] * rz
    out_velocity[i, 2] = velocity[b, 2] + omega[b, 0] * ry - omega[b, 1] * rx


def solve3(g00, g01, g02, g10, g11, g12, g20, g21, g22, s0, s1, s2):
    """x of G x = s for a 3 × 3 G by its adjugate (0 where ``|det G| ≤ 1e-300``)."""
    c00 = g11 * g22 - g12 * g21
    c01 = g12 * g20 - g10 * g22
    c02 = g10 * g21 - g11 * g20
    det = g00 * c00 + g01 * c01 + g02 * c02
    if not abs(det) > 1e-300:
        return 0.0, 0.0, 0.0
    c10 = g02 * g21 - g01 * g22
    c11 = g00 * g22 - g02 * g20
    c12 = g01 * g20 - g00 * g21
    c20 = g01 * g12 - g02 * g11
    c21 = g02 * g10 - g00 * g12
    c22 = g00 * g11 - g01 * g10
    return ((c00 * s0 + c10 * s1 + c20 * s2) / det,
            (c01 * s0 + c11 * s1 + c21 * s2) / det,
            (c02 * s0 + c12 * s1 + c22 * s2) / det)


def face_force_at(position, kind, pressure, start, index, use_kind, body_id, body_area, rotation,
                  dry, i, re, half_pitch, dim, wall_sum, wall_moment):
    """The pressure force on body surface particle i, world axes (3 values):
    f = −p_face a in the body frame, face by face, with p_face = p_i + ½ pitch
    ∂p/∂n from the matrix-corrected gradient of its ``use_kind`` neighbours
    within r_e (:func:`gradient_sums_at` about p_i, with the surface walls'
    shares ``wall_sum``, ``wall_moment`` where they have rows; see
    :mod:`fluid.boundaries.bodies`); a face that is ``dry`` ((B, 6) bool) is
    left out. ``body_area`` (N, 3) body-frame area vectors."""
    s0, s1, s2, gxx, gxy, gxz, gyy, gyz, gzz = gradient_sums_at(
        position, kind, start, index, use_kind, pressure, pressure[i], i, re, wall_sum,
        wall_moment)
    if dim == 2:
        gyy += 1.0
    gx, gy, gz = solve3(gxx, gxy, gxz, gxy, gyy, gyz, gxz, gyz, gzz, s0, s1, s2)
    b = body_id[i]
    fx = fy = fz = 0.0
    for a in range(3):
        area = body_area[i, a]
        if area == 0.0 or dry[b, 2 * a + (1 if area > 0 else 0)]:
            continue
        # the gradient's component along the face normal, in the body frame (Rᵀ ∇p)
        normal = rotation[b, 0, a] * gx + rotation[b, 1, a] * gy + rotation[b, 2, a] * gz
        f = -pressure[i] * area - half_pitch * abs(area) * normal
        fx += rotation[b, 0, a] * f
        fy += rotation[b, 1, a] * f
        fz += rotation[b, 2, a] * f
    return fx, fy, fz


def feels_force_at(kind, body_id, body_area, needs_force, i):
    """Whether particle i is a BODY particle on a face (a non-zero area
    vector) of a body whose force is wanted (``needs_force`` (B,) bool)."""
    if kind[i] != BODY_KIND or body_id[i] < 0:
        return False
    if body_area[i, 0] == 0.0 and body_area[i, 1] == 0.0 and body_area[i, 2] == 0.0:
        return False
    return needs_force[body_id[i]]


def fluid_in_box_at(position, kind, i, lo, hi):
    """Whether particle i is FLUID inside the axis-aligned box ``lo`` … ``hi``
    ((3,) each, m, faces included)."""
    if kind[i] != FLUID_KIND:
        return False
    for a in range(3):
        if position[i, a] < lo[a] or position[i, a] > hi[a]:
            return False
    return True


def hydrostatic_at(position, i, density, gravity, top):
    """ρ g (top − z_i), at least 0 (Pa): the pressure at particle i of water
    whose surface is at ``top`` (m); ``gravity`` is ``|g_z|`` (m/s²)."""
    return max(density * gravity * (top - position[i, 2]), 0.0)


def crossed_at(kind, position, i, x):
    """Whether particle i is an INFLOW particle at or past the plane x (m)."""
    return kind[i] == INFLOW_KIND and position[i, 0] >= x


def disturbs_at(velocity, kind, awake, disturbs, i, speed2):
    """Whether particle i disturbs dormant water: an awake FLUID particle
    faster than √speed2 (m/s), or of a kind that always ``disturbs``."""
    k = kind[i]
    if disturbs[k]:
        return True
    return k == FLUID_KIND and awake[i] and (velocity[i, 0] ** 2 + velocity[i, 1] ** 2
                                             + velocity[i, 2] ** 2) > speed2


def settle_at(velocity, kind, awake, sleeps, wake, first, i):
    """Particle i of a kind that ``sleeps`` wakes where ``wake`` (a disturbance
    is near its cell); on the ``first`` call it otherwise falls asleep, at
    rest. Returns whether it changed."""
    k = kind[i]
    if not sleeps[k] or (awake[i] and not first):
        return False
    if wake == awake[i]:
        return False
    awake[i] = wake
    if not wake:
        for a in range(3):
            velocity[i, a] = 0.0
    return True


def torque_at(position, center, b, i, fx, fy, fz):
    """(r_i − c_b) × f, the torque of force f at particle i about body b's centre."""
    ax = position[i, 0] - center[b, 0]
    ay = position[i, 1] - center[b, 1]
    az = position[i, 2] - center[b, 2]
    return ay * fz - az * fy, az * fx - ax * fz, ax * fy - ay * fx


# ------------------------------------------------------ walls without particles
# The surface walls' sums at a particle (fluid.boundaries.surfaces) from the
# tables of fluid.wall_weight, and what they add to each stage. WORLD slots of
# a particle's sums row: Σ w (0); Σ w r/‖r‖ (1–3); Σ w r/‖r‖² (4–6, 1/l0);
# Σ w r ⊗ r/‖r‖² (7–15, row-major); Σ w r (16–18, l0).
def wall_cell(s, low, step, n):
    """Grid cell and fraction of a signed distance (whole spacings nearer when
    it lies behind the grid's start)."""
    if s < low:
        s += math.ceil(low - s)
    x = (s - low) / step
    if x > n - 1.0 - 1e-9:
        x = n - 1.0 - 1e-9
    if x < 0.0:
        x = 0.0
    k = int(math.floor(x))
    return k, x - k


def wall_lookup(planes, s, lateral, v1, v2, v3, grid, radius, out):
    """Multilinear table value at signed distances s[:planes] (and, beside one
    plane, the offsets ``lateral`` along it: v1 is (n, m, m or 1, K)) into
    out[:K] (K the tables' width); zero when any plane is out of reach.
    ``grid``: the distances' start, each table's step, the offsets' step."""
    width = v1.shape[3]
    for c in range(width):
        out[c] = 0.0
    for p in range(planes):
        if s[p] >= radius:
            return
    low = grid[0]
    if planes == 1:
        i, f = wall_cell(s[0], low, grid[1], v1.shape[0])
        j, fj = wall_cell(lateral[0], 0.0, grid[4], v1.shape[1])
        k, fk = 0, 0.0
        if v1.shape[2] > 1:
            k, fk = wall_cell(lateral[1], 0.0, grid[4], v1.shape[2])
        for a in range(2):
            wa = f if a else 1.0 - f
            for b in range(2):
                wb = fj if b else 1.0 - fj
                for e in range(2 if v1.shape[2] > 1 else 1):
                    share = wa * wb * (fk if e else 1.0 - fk)
                    for c in range(width):
                        out[c] += share * v1[i + a, j + b, k + e, c]
    elif planes == 2:
        n = v2.shape[0]
        i, fi = wall_cell(s[0], low, grid[2], n)
        j, fj = wall_cell(s[1], low, grid[2], n)
        for c in range(width):
            out[c] = ((1 - fi) * (1 - fj) * v2[i, j, c] + fi * (1 - fj) * v2[i + 1, j, c]
                      + (1 - fi) * fj * v2[i, j + 1, c] + fi * fj * v2[i + 1, j + 1, c])
    else:
        n = v3.shape[0]
        i, fi = wall_cell(s[0], low, grid[3], n)
        j, fj = wall_cell(s[1], low, grid[3], n)
        k, fk = wall_cell(s[2], low, grid[3], n)
        for a in range(2):
            wa = fi if a else 1.0 - fi
            for b in range(2):
                wb = fj if b else 1.0 - fj
                for e in range(2):
                    share = wa * wb * (fk if e else 1.0 - fk)
                    for c in range(width):
                        out[c] += share * v3[i + a, j + b, k + e, c]


def wall_add_world(table, sign, axes, signs, world, d, out, i):
    """Add ``sign`` × a table value (table axes: the planes' normals, then the
    world axes along them) to row i of the world sums ``out`` (N, 19)."""
    out[i, 0] += sign * table[0]
    for k in range(d):
        a = world[axes[k]]
        out[i, 1 + a] += sign * signs[k] * table[1 + k]
        out[i, 4 + a] += sign * signs[k] * table[1 + d + k]
        out[i, 16 + a] += sign * signs[k] * table[1 + 2 * d + d * d + k]
        for m in range(d):
            b = world[axes[m]]
            out[i, 7 + 3 * a + b] += sign * signs[k] * signs[m] * table[1 + 2 * d + k * d + m]


def wall_axis_order(normal_axes, count, d, axes):
    """Table axes → world axis slots: the normals first, then the rest in order."""
    for k in range(count):
        axes[k] = normal_axes[k]
    k = count
    for a in range(d):
        normal = False
        for q in range(count):
            if normal_axes[q] == a:
                normal = True
        if not normal:
            axes[k] = a
            k += 1


def wall_offsets_at(position, i, axes, planes, world, spacing, lateral):
    """lateral[q] = particle i's offset in [0, 1) from the lattice's sites,
    (k + ½)·l0, along the table axis planes + q (slots ``axes``)."""
    for q in range(world.shape[0] - planes):
        o = position[i, world[axes[planes + q]]] / spacing - 0.5
        lateral[q] = o - math.floor(o)


def wall_sums_at(i, position, faces, boxes, spacing, radius, world, v1, v2, v3, grid, out,
                 table, s, normal, signs, axes, near, thin, shifted, slot, lateral):
    """Particle i's sums from the channel's faces (their union, by
    inclusion–exclusion over the faces within reach) and the boxes (each an
    intersection of half-spaces) into row i of ``out`` (N, 19), which it
    zeroes first; world slot a of a d-dimensional table is world axis
    ``world[a]``. The rest are scratch arrays: ``table`` (≥ the tables'
    width), ``near`` (≥ the faces), the others (3,)."""
    d = world.shape[0]
    nf = faces.shape[0]
    for c in range(out.shape[1]):
        out[i, c] = 0.0
    for a in range(3):
        slot[a] = -1
    for a in range(d):
        slot[world[a]] = a
    count = 0
    for f in range(nf):
        axis = int(faces[f, 0])
        if slot[axis] < 0:
            continue
        dist = faces[f, 2] * (faces[f, 1] - position[i, axis]) / spacing
        if dist < radius:
            near[count] = f
            count += 1
    for subset in range(1, 1 << count):
        planes = 0
        clash = False
        for b in range(count):
            if subset >> b & 1:
                f = near[b]
                axis = int(faces[f, 0])
                for q in range(planes):
                    if normal[q] == slot[axis]:
                        clash = True
                s[planes] = faces[f, 2] * (faces[f, 1] - position[i, axis]) / spacing
                normal[planes] = slot[axis]
                signs[planes] = faces[f, 2]
                planes += 1
        if clash:
            continue
        for q in range(planes, d):
            signs[q] = 1.0
        wall_axis_order(normal, planes, d, axes)
        wall_offsets_at(position, i, axes, planes, world, spacing, lateral)
        wall_lookup(planes, s, lateral, v1, v2, v3, grid, radius, table)
        wall_add_world(table, 1.0 if planes % 2 else -1.0, axes, signs, world, d, out, i)
    for b in range(boxes.shape[0]):
        planes = 0
        for q in range(3):
            thin[q] = 0.0
        reach = True
        for a in range(d):
            axis = world[a]
            lo = (boxes[b, axis] - 0.5 * boxes[b, 3 + axis] - position[i, axis]) / spacing
            hi = (position[i, axis] - boxes[b, axis] - 0.5 * boxes[b, 3 + axis]) / spacing
            if lo >= radius or hi >= radius:
                reach = False
                break
            cut_lo = lo > -(radius + 0.5)
            cut_hi = hi > -(radius + 0.5)
            if cut_lo or cut_hi:
                normal[planes] = a
                if cut_lo:
                    s[planes] = lo
                    signs[planes] = 1.0
                    thin[planes] = math.floor(boxes[b, 3 + axis] / spacing + 0.5) if cut_hi \
                        else 0.0
                else:
                    s[planes] = hi
                    signs[planes] = -1.0
                planes += 1
        if not reach or planes == 0:
            continue
        for q in range(planes, d):
            signs[q] = 1.0
        wall_axis_order(normal, planes, d, axes)
        wall_offsets_at(position, i, axes, planes, world, spacing, lateral)
        for combo in range(1 << planes):
            sign = 1.0
            skip = False
            for q in range(planes):
                shifted[q] = s[q]
                if combo >> q & 1:
                    if thin[q] == 0.0:
                        skip = True
                    shifted[q] = s[q] + thin[q]
                    sign = -sign
            if skip:
                continue
            wall_lookup(planes, shifted, lateral, v1, v2, v3, grid, radius, table)
            wall_add_world(table, sign, axes, signs, world, d, out, i)


def wall_pressure_at(position, kind, start, index, use_kind, pressure, sums, i, re, spacing,
                     density, gravity):
    """The pressure particle i's surface walls hold at i (Pa), which their
    sites extend hydrostatically in the gradient: the Shepard average of the
    pressures of its used neighbours within r_e, each carried hydrostatically
    to it (p_j − ρ g·r_ij), weights w(r_ij), and i's own at the weight of a
    neighbour one spacing away. A wall of particles holds the pressure of the
    water around it; a wall that held the particle's own would hand its noise
    back to it whole (docs/results/stability.md). With no wall within reach
    (its row of ``sums`` (N, 19) zero) nothing uses it: p_i, unaveraged."""
    if sums[i, 0] == 0.0:
        return pressure[i]
    own = weight_of(spacing, re)
    total = own * pressure[i]
    weight = own
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for k in range(start[i], start[i + 1]):
        j = index[k]
        if not use_kind[kind[j]]:
            continue
        dx, dy, dz, r2 = offset(position, i, j)
        if 0.0 < r2 < re * re:
            w = weight_of(math.sqrt(r2), re)
            total += w * (pressure[j] - density * (g0 * dx + g1 * dy + g2 * dz))
            weight += w
    return total / weight


def wall_gradient_at(sums, i, p_i, p_min_i, spacing, density, gravity):
    """The surface walls' share of particle i's gradient sums, Σ_w (p_w − p̂_i)
    r w/‖r‖² (Pa/m, 3 values), from its row of ``sums`` (N, 19): the wall's
    sites at p_w = p_i + ρ g·r_iw (p_i the pressure the walls hold at i,
    :func:`wall_pressure_at`, extended hydrostatically), so
    Σ_w (p_i − p̂_i) r w/‖r‖² + ρ (Σ_w w r ⊗ r/‖r‖²) g."""
    lift = p_i - p_min_i
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    x = lift * sums[i, 4] / spacing + (density * sums[i, 7] * g0 + density * sums[i, 8] * g1
                                       + density * sums[i, 9] * g2)
    y = lift * sums[i, 5] / spacing + (density * sums[i, 10] * g0 + density * sums[i, 11] * g1
                                       + density * sums[i, 12] * g2)
    z = lift * sums[i, 6] / spacing + (density * sums[i, 13] * g0 + density * sums[i, 14] * g1
                                       + density * sums[i, 15] * g2)
    return x, y, z


def wall_divergence_at(sums, i, velocity):
    """Σ_w (0 − u_i)·r w/‖r‖² of a wall at rest, from particle i's row of
    ``sums`` (N, 19): −u_i·(Σ_w w r/‖r‖²) (1/l0 times m/s)."""
    # x + z first, as the CPU's vectorised sum added them before this was a
    # formula: the documented runs with surface walls stay bit for bit
    return -((velocity[i, 0] * sums[i, 4] + velocity[i, 2] * sums[i, 6])
             + velocity[i, 1] * sums[i, 5])


def add_wall_viscous_at(sums, i, velocity, scale, lap_u):
    """Add the share of a wall at rest, Σ_w (0 − u_i) w (times ``scale``, the
    Laplacian's 2d/(λ n0)), from particle i's row of ``sums`` (N, 19) at the
    Laplacian's radius, to its row of ``lap_u`` (N, 3) — non-slip, as wall
    particles are."""
    factor = scale * sums[i, 0]
    for a in range(3):
        lap_u[i, a] -= factor * velocity[i, a]


def wall_lever_at(sums, i, spacing, gravity):
    """g·Σ_w w r_iw (m³/s² per l0's weight) from particle i's row of ``sums``
    (N, 19): times ρ, what the wall's hydrostatic sites, p_w − p_i = ρ g·r_iw,
    add to Σ_w (p_w − p_i) w of its Laplacian."""
    return (sums[i, 16] * spacing * gravity[0] + sums[i, 17] * spacing * gravity[1]
            + sums[i, 18] * spacing * gravity[2])


def guard_faces_at(position, velocity, i, faces, guard, restitution):
    """Reverse (times the restitution) particle i's velocity into a face
    (``faces`` (F, 3): axis, position, side) where it is within ``guard`` (m)."""
    for f in range(faces.shape[0]):
        axis = int(faces[f, 0])
        side = faces[f, 2]
        gap = side * (faces[f, 1] - position[i, axis])
        into = side * velocity[i, axis]
        if gap < guard and into > 0.0:
            velocity[i, axis] -= (1.0 + restitution) * into * side


def guard_boxes_at(position, velocity, i, boxes, axes, guard, restitution):
    """Reverse (times the restitution) particle i's velocity into a box
    (``boxes`` (B, 6): centre, size), across its nearest face, where it is
    within ``guard`` (m) of it or inside it."""
    for b in range(boxes.shape[0]):
        best = -1
        gap = -1e300
        for a in axes:
            outside = abs(position[i, a] - boxes[b, a]) - 0.5 * boxes[b, 3 + a]
            if outside > gap:
                gap = outside
                best = a
        if gap >= guard:
            continue
        side = 1.0 if position[i, best] >= boxes[b, best] else -1.0
        into = -side * velocity[i, best]
        if into > 0.0:
            velocity[i, best] += (1.0 + restitution) * into * side


#: every formula, as :func:`compiled` compiles them
FORMULAS = (weight_of, offset, cell_of, dilated_at, needs_row_at, scan_cells_at, cut_row_at,
            displacement2_at, number_density_at, local_minimum_at, gradient_sums_at,
            scaled_gradient, laplacian_at, divergence_at, accelerate_at, move_at, collide_at,
            shift_velocity_at, asymmetry_at, feels_water_at, classify_at, fill_row_at,
            row_product_at, correct_at, domain_code_at, place_at, solve3, face_force_at,
            feels_force_at, torque_at, fluid_in_box_at, hydrostatic_at, crossed_at, disturbs_at,
            settle_at, wall_cell, wall_lookup, wall_add_world, wall_axis_order, wall_offsets_at,
            wall_sums_at, wall_pressure_at, wall_gradient_at, wall_divergence_at,
            add_wall_viscous_at, wall_lever_at, guard_faces_at, guard_boxes_at,
            sum_by_subdomain_at, prolong_add_at, deflated_direction_at)


def compiled(jit, name: str):
    """The formulas compiled by ``jit`` (a Numba decorator), as the attributes
    of a new module ``fluid.pointwise.<name>`` that kernels of that target call.

    Each formula is re-bound to a namespace in which the other formulas'
    names are their compiled copies, so that a formula calling another calls
    the same target's copy (Numba resolves a jitted function's globals when it
    compiles it).
    """
    target = types.ModuleType(f"{__name__}.{name}")
    namespace = dict(globals())
    for formula in FORMULAS:
        clone = types.FunctionType(formula.__code__, namespace, formula.__name__,
                                   formula.__defaults__)
        clone.__qualname__ = formula.__qualname__
        clone.__doc__ = formula.__doc__
        clone.__module__ = __name__
        namespace[formula.__name__] = jit(clone)
        setattr(target, formula.__name__, namespace[formula.__name__])
    return target


#: the formulas for the CPU kernels
CPU = compiled(njit(cache=True, inline="always"), "cpu")
