"""How close a block's contacts are to failing (docs/reference/run-file.md, docs/results/f4.md).

Three constraints hold a block that rests on a support (the floor or another
block), each measured as a ratio that is > 1 while it holds and falls through
1 where it fails:

- **friction utilisation** of every contact pair, ``|F_t| / (μs N)``: the
  friction the engine needs over the most static friction can give (1 where
  the pair starts to slip; μd/μs while it slides);
- **tipping margin** about each of the four edges of the block's bottom face
  (of the part of it that rests on the blocks below, once it has slid):
  the restoring moment of its apparent weight (its weight less the vertical
  fluid force, taken through the centre of mass) over the overturning moment
  of everything else that acts on it — the rest of the fluid wrench and the
  contact forces of the bodies it does not rest on (blocks above, walls,
  neighbours) — about that edge. Less than 1: the block turns over it;
- **lift-off margin**: the weight over the upward force of the fluid and of
  those contacts. Less than 1: the block leaves its support.

A margin is ``inf`` where nothing acts to break the constraint, and 0 where
nothing holds it (the apparent weight has become an uplift). The edges are
named by the world direction of their side face's outward normal
(:data:`EDGES`), so "x+" is the downstream edge of a block that has not
turned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the bottom edges, by the world direction their side face looks to
EDGES = ("x+", "x-", "y+", "y-")
#: ``|normal · up|`` above this makes a contact a support (as rigid.stack)
VERTICAL = 0.5


@dataclass(frozen=True)
class Margins:
    """One block's margins at one step: ``tipping`` (4,) about the edges of
    :data:`EDGES`, ``lift_off``."""

    tipping: np.ndarray
    lift_off: float


def utilisation(normal_force: float, friction_force, static_friction: float) -> float:
    """``|F_t| / (μs N)`` of one contact pair; 0 without a normal load."""
    load = static_friction * normal_force
    if load <= 0.0:
        return 0.0
    return float(np.linalg.norm(friction_force)) / load


def ratio(holding: float, breaking: float) -> float:
    """``holding / breaking``: inf when nothing breaks, 0 when nothing holds."""
    if holding <= 0.0:
        return 0.0
    if breaking <= 0.0:
        return float("inf")
    return holding / breaking


def bottom_edges(center, rotation, size, up,
                 support=None) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, point on the edge, tipping axis) for the four edges the block can
    turn over: those of the face that looks most downward, or of the part of it
    that rests on its support (``support``: (lo, hi) (3,) each, body
    coordinates, from :func:`support_box`). The axis ``d`` is oriented so that
    a positive moment about it turns the block over that edge (side normal ×
    bottom normal).

    Args:
        center: the block's centre, (3,) m.
        rotation: body to world, (3, 3).
        size: its edge lengths, (3,) m.
        up: the unit vector against gravity, (3,).
    """
    rotation = np.asarray(rotation, dtype=np.float64)
    size = np.asarray(size, dtype=np.float64)
    lo, hi = (-0.5 * size, 0.5 * size) if support is None else support
    down = rotation.T @ -np.asarray(up)
    k = int(np.argmax(np.abs(down)))
    bottom = np.sign(down[k]) * rotation[:, k]
    sides = [a for a in range(3) if a != k]
    # the side axis that looks most along world x names the x edges (a bijection)
    horizontal = np.abs(rotation[:2, sides])
    x_axis = sides[0] if horizontal[0, 0] >= horizontal[0, 1] else sides[1]
    y_axis = sides[1] if x_axis == sides[0] else sides[0]
    base = np.asarray(center) + 0.5 * size[k] * bottom
    edges = []
    for label, axis, other, world in (("x", x_axis, y_axis, 0), ("y", y_axis, x_axis, 1)):
        flip = 1.0 if rotation[world, axis] >= 0 else -1.0
        across = rotation[:, other] * 0.5 * (lo[other] + hi[other])
        for sign, name in ((1.0, f"{label}+"), (-1.0, f"{label}-")):
            at = hi[axis] if sign * flip > 0 else lo[axis]
            n = sign * flip * rotation[:, axis]
            edges.append((name, base + rotation[:, axis] * at + across, np.cross(n, bottom)))
    order = {name: j for j, name in enumerate(EDGES)}
    return sorted(edges, key=lambda e: order[e[0]])


def support_box(size, rotation, center, supports) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (3,) each, in the block's body coordinates (m): the box of its
    own extent cut to the footprints of the blocks it rests on, each given as
    (center (3,), rotation (3, 3), size (3,)). An empty ``supports`` (the
    floor) leaves the whole block."""
    half = 0.5 * np.asarray(size, dtype=np.float64)
    if not supports:
        return -half, half
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    rotation = np.asarray(rotation, dtype=np.float64)
    local = np.concatenate([(np.asarray(c) + (signs * 0.5 * np.asarray(s)) @ np.asarray(r).T
                             - center) @ rotation for c, r, s in supports])
    return np.maximum(-half, local.min(axis=0)), np.minimum(half, local.max(axis=0))


def _split(name: str, contacts):
    """(other body, point (3,), force on ``name`` (3,), whether it supports
    ``name``) for every contact of block ``name``."""
    for c in contacts:
        if name not in (c.body_a, c.body_b):
            continue
        on_a = c.normal_force * np.asarray(c.normal) + np.asarray(c.friction_force)
        if c.body_a == name:
            yield c.body_b, np.asarray(c.point), on_a, c.normal[2] > VERTICAL
        else:
            yield c.body_a, np.asarray(c.point), -on_a, -c.normal[2] > VERTICAL


def supporters(name: str, contacts) -> list[str]:
    """The bodies block ``name`` rests on."""
    return [other for other, _, _, below in _split(name, contacts) if below]


def applied_contact_loads(name: str, contacts) -> list:
    """The contact forces on block ``name`` of the bodies it does not rest on
    (blocks above, walls, neighbours): (point (3,), force (3,)) each."""
    return [(point, force) for _, point, force, below in _split(name, contacts) if not below]


def block_margins(name: str, center, rotation, size, mass: float, gravity, force, torque,
                  contacts, support=None) -> Margins:
    """The tipping and lift-off margins of one block.

    Args:
        name: the block's name in ``contacts``.
        center: (3,) m; rotation: (3, 3) body to world; size: (3,) m.
        mass: kg; gravity: (3,) m/s².
        force, torque: the fluid's force (N) and torque about the centre of
            mass (N m), world axes, (3,) each.
        contacts: the rigid world's contacts (rigid.Contact) of this step.
        support: (lo, hi) the part of the bottom face that rests on blocks
            (:func:`support_box`); the whole face by default.
    """
    center = np.asarray(center, dtype=np.float64)
    gravity = np.asarray(gravity, dtype=np.float64)
    force = np.asarray(force, dtype=np.float64)
    up = -gravity / np.linalg.norm(gravity)
    weight = mass * gravity
    lift = force @ up
    apparent = weight + lift * up
    others = applied_contact_loads(name, contacts)
    tipping = np.empty(len(EDGES))
    for j, (_, point, axis) in enumerate(bottom_edges(center, rotation, size, up, support)):
        arm = center - point
        holding = -axis @ np.cross(arm, apparent)
        breaking = axis @ (np.cross(arm, force - lift * up) + np.asarray(torque))
        breaking += sum(axis @ np.cross(p - point, f) for p, f in others)
        tipping[j] = ratio(holding, breaking)
    lifting = lift + sum(f @ up for _, f in others)
    return Margins(tipping, ratio(-(weight @ up), lifting))
