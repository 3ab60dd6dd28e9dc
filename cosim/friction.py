"""Which friction each pair of surfaces has (docs/reference/scene.md, [[friction]]).

A pair of surfaces takes the geometric mean √(μ_A μ_B) of their own
coefficients (a block's ``static_friction``/``dynamic_friction``, the
channel's for the floor and walls) unless a ``[[friction]]`` entry names it:
by kind (``block``, ``floor``, ``wall``) or by block name. The entry that
names more of the pair by name wins (``["b3", "b0"]`` over ``["b3", "block"]``
over ``["block", "block"]``); two entries that tie on a pair are refused.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import rigid

from .schema import Scene, SceneError
from .world import block_spec, channel_bodies

KINDS = ("block", "floor", "wall")


@dataclass(frozen=True)
class PairFriction:
    """The (μs, μd) of bodies ``a`` and ``b``; ``source`` "default" (the
    geometric mean) or the entry that set it, "friction[K]"."""

    a: str
    b: str
    static: float
    dynamic: float
    source: str


def channel_body_names(scene: Scene) -> list[str]:
    """Names of the rigid world's fixed channel bodies (floor, walls)."""
    return [spec.name for spec in channel_bodies(scene)]


def _surfaces(scene: Scene) -> list[tuple[rigid.BoxSpec, str]]:
    """(box, kind) of every body of the rigid world, channel first."""
    out = [(spec, "floor" if spec.name == "floor" else "wall") for spec in channel_bodies(scene)]
    return out + [(block_spec(scene, b), "block") for b in scene.block]


def _entry_for(scene: Scene, a: tuple, b: tuple) -> int | None:
    """Index of the [[friction]] entry that sets the pair of (box, kind) ``a``
    and ``b``, or None; SceneError when two tie."""
    best, best_rank, tied = None, -1, None
    for k, f in enumerate(scene.friction):
        for x, y in ((a, b), (b, a)):
            if all(side in (box.name, kind) for side, (box, kind) in zip(f.pair, (x, y))):
                rank = sum(side == box.name for side, (box, _) in zip(f.pair, (x, y)))
                if rank > best_rank:
                    best, best_rank, tied = k, rank, None
                elif rank == best_rank and k != best:
                    tied = k
                break
    if tied is not None:
        raise SceneError(f"friction[{tied}].pair: sets {a[0].name}–{b[0].name} as "
                         f"friction[{best}] does; name the pair itself to choose")
    return best


def friction_table(scene: Scene) -> dict[frozenset, PairFriction]:
    """Every pair of bodies that can touch (not both fixed), by the frozenset of
    their names; SceneError when two [[friction]] entries tie on a pair.

    Made once per scene and kept on it, as its :attr:`cosim.schema.Scene.settings` are
    (a frozen dataclass keeps derived values in its ``__dict__``, the way
    ``functools.cached_property`` does): validation, the plan, the rigid world
    and the coupling all read this one table. Treat it as read-only.
    """
    table = scene.__dict__.get("_friction_table")
    if table is None:
        table = scene.__dict__["_friction_table"] = _pair_table(scene)
    return table


def _pair_table(scene: Scene) -> dict[frozenset, PairFriction]:
    """:func:`friction_table`, computed."""
    out = {}
    for a, b in itertools.combinations(_surfaces(scene), 2):
        if a[0].fixed and b[0].fixed:
            continue
        k = _entry_for(scene, a, b)
        if k is None:
            mu_s, mu_d = rigid.pair_friction(a[0], b[0])
            source = "default"
        else:
            mu_s, mu_d = scene.friction[k].static, scene.friction[k].dynamic
            source = f"friction[{k}]"
        out[frozenset((a[0].name, b[0].name))] = PairFriction(a[0].name, b[0].name, mu_s, mu_d,
                                                              source)
    return out
