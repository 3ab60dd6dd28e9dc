"""What a stack did: Case 4's finding F4 (the upper blocks fall), read from a run.

:func:`outcome` reads a run file and says, for every block that started on
another block: whether it fell, when (after the bore reached the blocks),
where it landed, and how close each of its constraints came to failing while
it was still on its base — the smallest tipping margin (and edge), the
smallest lift-off margin and the largest friction utilisation of the
interface, each with its time (cosim.margins). docs/f4.md uses it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .build import block_size
from .margins import EDGES
from .output import Run

#: a block has fallen once its centre is this share of its height below its start
DROP = 0.25
#: the bore has arrived once a block's fluid force exceeds this share of its weight
ARRIVAL = 0.05


@dataclass(frozen=True)
class UpperOutcome:
    """One upper block over a run; times in s after the bore's arrival."""

    name: str
    base: str
    fell: bool
    fall_time: float | None
    landing_x: float        # m, its final centre x minus its start
    min_tipping: float
    tipping_edge: str
    tipping_time: float
    min_lift_off: float
    lift_off_time: float
    max_utilisation: float
    utilisation_time: float


def _stacked(run: Run) -> list[tuple[str, str]]:
    """(upper, base) of every block resting on another block at the first step."""
    t0 = run.step_time(float(run.body(run.body_names[0]).time[0]))
    blocks = set(run.body_names)
    out = []
    for c in run.contacts(t0):
        if c.body_a in blocks and c.body_b in blocks and abs(c.normal[2]) > 0.5:
            out.append((c.body_a, c.body_b) if c.normal[2] > 0 else (c.body_b, c.body_a))
    return sorted(out)


def arrival_time(run: Run) -> float:
    """s: the first step at which some block's fluid force exceeds ARRIVAL of its
    weight; 0 when none ever does (a dry scene)."""
    g = float(np.linalg.norm(run.scene.fluid.gravity))
    first = np.inf
    for spec in run.scene.block:
        body = run.body(spec.name)
        weight = spec.density * float(np.prod(block_size(run.scene, spec))) * g
        hit = np.flatnonzero(np.linalg.norm(body.force, axis=1) > ARRIVAL * weight)
        if hit.size:
            first = min(first, float(body.time[hit[0]]))
    return first if np.isfinite(first) else 0.0


def outcome(run: Run) -> dict:
    """{"arrival": s, "uppers": [UpperOutcome as dict, …]} of a run."""
    arrival = arrival_time(run)
    pairs = run.pairs()
    uppers = []
    for upper, base in _stacked(run):
        body = run.body(upper)
        spec = next(b for b in run.scene.block if b.name == upper)
        height = block_size(run.scene, spec)[2]
        drop = body.position[0, 2] - body.position[:, 2]
        down = np.flatnonzero(drop > DROP * height)
        on_base = slice(None, down[0] if down.size else None)
        t = body.time[on_base]
        tipping = body.tipping[on_base]
        k_tip = np.unravel_index(np.argmin(tipping), tipping.shape)
        k_lift = int(np.argmin(body.lift_off[on_base]))
        pair = pairs.get((upper, base)) or pairs.get((base, upper))
        held = pair.time <= (t[-1] if t.size else -np.inf)
        k_use = int(np.argmax(pair.utilisation[held])) if held.any() else None
        uppers.append(UpperOutcome(
            upper, base, bool(down.size),
            float(body.time[down[0]] - arrival) if down.size else None,
            float(body.position[-1, 0] - body.position[0, 0]),
            float(tipping[k_tip]), EDGES[k_tip[1]], float(t[k_tip[0]] - arrival),
            float(body.lift_off[on_base][k_lift]), float(t[k_lift] - arrival),
            float(pair.utilisation[held][k_use]) if k_use is not None else 0.0,
            float(pair.time[held][k_use] - arrival) if k_use is not None else float("nan")))
    return {"arrival": arrival, "uppers": [asdict(u) for u in uppers]}
