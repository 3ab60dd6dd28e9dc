"""The uplift model: the water pressure on a block's faces in contact (docs/explanation/method.md).

A face in contact with the floor, a wall or another block has no fluid in
front of it, yet on a wet bed the water reaches under its edges. Coastal
engineers take such a face to carry the surrounding water pressure (a block on
a wet bed feels buoyancy: its submerged weight presses on the floor). Here the
pressure is known on the face's outline and spread linearly across it:

- the outline is sampled every l0 (in 2D its two ends); a sample is wet where
  fluid particles lie within 2 l0 of it (and 1.5 l0 of the face plane), and
  takes their mean pressure, each brought hydrostatically to the plane; a dry
  sample is at atmospheric pressure (0), since air, not water, reaches the
  face there; suction is not passed on (a sample's pressure is at least 0);
- p(u, v) = a + b u + c v is fitted to the samples by least squares; the mean
  gives the force −a A n̂, the slopes the moment of a pressure higher at one
  edge (b ∫u² dA …).

Fitted to the outline, the plane interpolates between edges and never
extrapolates: water at one edge only (the bore's front reaching the top of a
base) gives a pressure falling from that edge to the dry one, not the
band's pressure over the whole face nor a slope extrapolated from the band
(which once turned one impact's pressure noise into moments of 12 kN m on a
0.5 m block, docs/results/f4.md).
"""

from __future__ import annotations

import math

import numpy as np

#: how far from the face plane (in l0) a fluid particle counts
PLANE_REACH = 1.5
#: how far from an outline sample (in l0, in the face plane) a fluid particle counts
OUTLINE_REACH = 2.0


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
    samples = outline_samples(0.5 * size[tangents], spacing)
    mean, slopes = linear_fit(samples, outline_pressure(samples, local[near][:, tangents], p,
                                                         OUTLINE_REACH * spacing))
    force = -mean * area * (rotation @ normal)
    torque = np.cross(face_centre - centre, force)
    for a, slope in zip(tangents, slopes):
        other = [b for b in range(3) if b not in (a, axis)][0]
        second = size[a] ** 3 * size[other] / 12.0  # ∫ u² dA over the face
        torque -= slope * second * np.cross(rotation[:, a], rotation @ normal)
    return force, torque


def block_reach(size: np.ndarray, spacing: float) -> float:
    """The distance (m) from a block's centre beyond which no fluid particle
    counts for any of its faces: half its diagonal (``size`` (3,) m) and the
    farthest a counted particle lies past a face's outline (PLANE_REACH across
    the face, OUTLINE_REACH along both its edges)."""
    beyond = math.sqrt(PLANE_REACH ** 2 + 2 * OUTLINE_REACH ** 2)
    return 0.5 * float(np.linalg.norm(size)) + beyond * spacing


def face_geometry(size: np.ndarray, face: int):
    """(centre offset (3,), outward normal (3,), area) of a face in the body frame."""
    axis, positive = divmod(face, 2)
    normal = np.zeros(3)
    normal[axis] = 1.0 if positive else -1.0
    others = [a for a in range(3) if a != axis]
    return 0.5 * size[axis] * normal, normal, float(size[others[0]] * size[others[1]])


def outline_samples(half: np.ndarray, spacing: float) -> np.ndarray:
    """Points (K, m) on the outline of a face of half-lengths ``half`` (m, (m,)),
    about its centre: its two ends for m = 1; for m = 2 its perimeter, corners
    included, every ``spacing`` (m) or closer."""
    if half.size == 1:
        return np.array([[-half[0]], [half[0]]])
    hu, hv = half
    u = np.linspace(-hu, hu, int(np.ceil(2 * hu / spacing)) + 1)
    v = np.linspace(-hv, hv, int(np.ceil(2 * hv / spacing)) + 1)[1:-1]
    return np.concatenate([np.column_stack([u, np.full_like(u, -hv)]),
                           np.column_stack([u, np.full_like(u, hv)]),
                           np.column_stack([np.full_like(v, -hu), v]),
                           np.column_stack([np.full_like(v, hu), v])])


def outline_pressure(samples: np.ndarray, uv: np.ndarray, p: np.ndarray,
                     reach: float) -> np.ndarray:
    """Pa (K,): at each outline sample (K, m), the mean of the pressures ``p``
    (M,) of the points ``uv`` (M, m) within ``reach`` (m) of it, at least 0;
    0 (atmospheric) where no point is that near."""
    close = np.linalg.norm(samples[:, None, :] - uv[None, :, :], axis=2) < reach
    count = close.sum(axis=1)
    total = close.astype(float) @ p
    return np.maximum(np.divide(total, count, out=np.zeros(len(samples)), where=count > 0), 0.0)


def linear_fit(uv: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares p ≈ a + Σ slope_i uv_i over points ``uv`` (K, m) about
    the face centre: (a, slopes (m,)); the points are a face's outline, which
    always determines the plane."""
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(p)), uv]), p, rcond=None)
    return float(coef[0]), coef[1:]
