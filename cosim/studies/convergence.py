"""Convergence of a quantity under refinement: observed order and extrapolation.

For values f₁, f₂, f₃ at spacings h, h/r, h/r² (coarse to fine), the observed
order is p = ln(|f₁ − f₂| / |f₂ − f₃|) / ln r and the Richardson estimate of
the converged value f₃ + (f₃ − f₂) / (r^p − 1). The order means something only
when the differences shrink monotonically (same sign, |f₂ − f₃| < |f₁ − f₂|);
otherwise :func:`observed_order` says so and returns NaN.

A difference between spacings (or models) means something only above the
result's round-off floor: :func:`shift_blocks` makes the members of an
ensemble that measures it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..scene import Scene, override


@dataclass(frozen=True)
class Order:
    """Observed order ``p`` of the three finest levels, the extrapolated value,
    and ``monotone`` (whether the differences shrink with one sign)."""

    p: float
    extrapolated: float
    monotone: bool


def observed_order(coarse: float, middle: float, fine: float, ratio: float = 2.0) -> Order:
    """The observed order of three values at spacings h, h/ratio, h/ratio²."""
    d1, d2 = middle - coarse, fine - middle
    monotone = d1 * d2 > 0 and abs(d2) < abs(d1)
    if not monotone:
        return Order(math.nan, math.nan, False)
    p = math.log(abs(d1) / abs(d2)) / math.log(ratio)
    return Order(p, fine + d2 / (ratio ** p - 1.0), True)


def shift_blocks(scene: Scene, shift: float) -> Scene:
    """``scene`` with every block's start moved ``shift`` (m) downstream (+x).

    A shift of a micrometre is a change no measurement could see; the spread
    of a result over a few such runs is its round-off floor
    (docs/results/convergence.md)."""
    return override(scene, [f"block.{b.name}.center=[{b.center[0] + shift!r}, "
                            f"{b.center[1]!r}, {b.center[2]!r}]" for b in scene.block])
