"""The uplift model: the water pressure on a block's faces in contact (docs/method.md).

A face in contact with the floor, a wall or another block has no fluid in
front of it, yet on a wet bed the water reaches under its edges. Coastal
engineers take such a face to carry the surrounding water pressure (a block on
a wet bed feels buoyancy: its submerged weight presses on the floor). Here the
pressure is spread linearly across the face, p(u, v) = a + b u + c v, fitted by
least squares to the fluid particles within 1.5 l0 of the face plane and
2 l0 of its outline, each brought hydrostatically to the plane. The mean gives
the force −a A n̂; the slopes give the moment of a pressure that is higher at
one edge (b ∫u² dA …). A slope is fitted only along an axis on which the
water lies beyond a quarter of the face's length on both sides of its
centre: water at one edge only (the bore's
front reaching the top of a base) gives no slope there, since extrapolating
from a band a few l0 wide across the whole face turned one impact's pressure
noise into moments of 12 kN m on a 0.5 m block (docs/f4.md).
"""

from __future__ import annotations

import numpy as np

#: how far from the face plane (in l0) a fluid particle counts
PLANE_REACH = 1.5
#: how far beyond the face's outline (in l0) a fluid particle counts
OUTLINE_REACH = 2.0
#: a slope is fitted along an axis only where the water lies beyond this
#: fraction of the face's length on both sides of its centre
SPAN = 0.25


def face_uplift(centre: np.ndarray, rotation: np.ndarray, size: np.ndarray, face: int,
                fluid_position: np.ndarray, fluid_pressure: np.ndarray,
                gravity: np.ndarray, density: float, spacing: float, dimension: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """The force (N, (3,)) and torque about ``centre`` (N m, (3,)) of the
    surrounding water's pressure on one dry face, world axes; zeros when no
    water is near.

    Args:
        centre: (3,) the block's centre (m).
        rotation: (3, 3) body-to-world rotation.
        size: (3,) edge lengths (m); 1 m across in 2D.
        face: body-frame face −x, +x, −y, +y, −z, +z → 0..5.
        fluid_position: (M, 3) FLUID particle positions (m).
        fluid_pressure: (M,) their pressures (Pa).
        gravity: (3,) m/s².
        density: water density (kg/m³).
        spacing: l0 (m).
        dimension: 2 (the face spans x or z only) or 3.
    """
    offset, normal, area = face_geometry(size, face)
    face_centre = centre + rotation @ offset
    axis = face // 2
    local = (fluid_position - face_centre) @ rotation
    tangents = [a for a in range(3) if a != axis and (a != 1 or dimension == 3)]
    near = np.abs(local[:, axis]) < PLANE_REACH * spacing
    for a in tangents:
        near &= np.abs(local[:, a]) < 0.5 * size[a] + OUTLINE_REACH * spacing
    if not near.any():
        return np.zeros(3), np.zeros(3)
    p = fluid_pressure[near] + density * (face_centre - fluid_position[near]) @ gravity
    mean, slopes = linear_fit(local[near][:, tangents], p, SPAN * size[tangents])
    force = -max(mean, 0.0) * area * (rotation @ normal)
    torque = np.cross(face_centre - centre, force)
    for a, slope in zip(tangents, slopes):
        other = [b for b in range(3) if b not in (a, axis)][0]
        second = size[a] ** 3 * size[other] / 12.0  # ∫ u² dA over the face
        torque -= slope * second * np.cross(rotation[:, a], rotation @ normal)
    return force, torque


def face_geometry(size: np.ndarray, face: int):
    """(centre offset (3,), outward normal (3,), area) of a face in the body frame."""
    axis, positive = divmod(face, 2)
    normal = np.zeros(3)
    normal[axis] = 1.0 if positive else -1.0
    others = [a for a in range(3) if a != axis]
    return 0.5 * size[axis] * normal, normal, float(size[others[0]] * size[others[1]])


def linear_fit(uv: np.ndarray, p: np.ndarray, span: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares p ≈ a + Σ slope_i uv_i over points ``uv`` (M, m) about
    the face centre; slope i is 0 unless the points reach beyond ±``span[i]``
    (m, (m,)) on both sides of the centre, and all are 0 where the points
    left do not determine a plane (fewer than four, or collinear)."""
    slopes = np.zeros(uv.shape[1])
    if p.size < 4:
        return float(np.mean(p)), slopes
    spanned = np.flatnonzero((uv.min(axis=0) < -span) & (uv.max(axis=0) > span))
    if not spanned.size:
        return float(np.mean(p)), slopes
    design = np.column_stack([np.ones(p.size), uv[:, spanned]])
    coef, _, rank, _ = np.linalg.lstsq(design, p, rcond=None)
    if rank < spanned.size + 1:
        return float(np.mean(p)), slopes
    slopes[spanned] = coef[1:]
    return float(coef[0]), slopes
