"""The paper's findings F2–F4 measured from a run file (docs/results/f4.md).

- :func:`stack_outcome` (F4): for every block that started on another block,
  whether it fell, when (after the bore reached the blocks), where it landed,
  and how close each of its constraints came to failing while it was still on
  its base — the smallest tipping margin (and edge), the smallest lift-off
  margin and the largest friction utilisation of the interface, each with
  its time (cosim.margins);
- :func:`flow_speeds` (F2): the mean water speed in the side gaps beside a
  block and in its wake, in boxes that move with it;
- :func:`approach_flow`: the current that meets the blocks — its depth,
  depth-mean velocity, momentum flux and velocity over height — in a box
  across the channel just upstream of them;
- :func:`yaw_capacity` and :func:`yaw_history` (F3): the yaw moment the
  fluid applies to a block against the largest moment the floor's static
  friction can resist.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from fluid import Kind

from ..world import block_size
from ..margins import EDGES
from ..output import Run

#: Block–block friction 0.16 / 0.12 (``--set`` assignments on a Case), every
#: other pair kept at 0.4 / 0.3: a sensitivity run, not the Cases' friction
#: (docs/results/f4.md). Under it Case 4's upper blocks fall (F4).
LOW_INTERFACE_FRICTION = ["friction.0.static=0.16", "friction.0.dynamic=0.12"]
#: a block has fallen once its centre is this share of its height below its start
DROP = 0.25
#: the bore has arrived once a block's horizontal fluid force exceeds this share
#: of its weight (the still film's uplift alone is a tenth of it in Case 4, docs/results/f4.md)
ARRIVAL = 0.05


@dataclass(frozen=True)
class UpperOutcome:
    """One upper block over a run; times in s after the bore's arrival."""

    name: str
    base: str
    fell: bool
    fall_time: float | None
    landing_x: float        # m, its final centre x minus its start
    ahead: float            # m, how far its centre ends ahead of its base's
    max_ahead: float        # m, the most it was ahead of its base while on it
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
    """s: the first step at which some block's horizontal fluid force exceeds
    ARRIVAL of its weight; 0 when none ever does (a dry scene)."""
    g = float(np.linalg.norm(run.scene.fluid.gravity))
    first = np.inf
    for spec in run.scene.block:
        body = run.body(spec.name)
        weight = spec.density * float(np.prod(block_size(run.scene, spec))) * g
        hit = np.flatnonzero(np.linalg.norm(body.force[:, :2], axis=1) > ARRIVAL * weight)
        if hit.size:
            first = min(first, float(body.time[hit[0]]))
    return first if np.isfinite(first) else 0.0


def stack_outcome(run: Run, until: float | None = None) -> dict:
    """{"arrival": s, "uppers": [UpperOutcome as dict, …]} of a run, read up to
    ``until`` (s on the run's clock; None: to its end) — so that runs of
    different lengths are compared over the same time."""
    arrival = arrival_time(run)
    pairs = run.pairs()
    uppers = []
    for upper, base in _stacked(run):
        body, lower = run.body(upper), run.body(base)
        end = body.time.size if until is None else \
            int(np.searchsorted(body.time, until + 1e-9, side="right"))
        position, lower_position = body.position[:end], lower.position[:end]
        spec = next(b for b in run.scene.block if b.name == upper)
        height = block_size(run.scene, spec)[2]
        drop = position[0, 2] - position[:, 2]
        down = np.flatnonzero(drop > DROP * height)
        on_base = slice(None, down[0] if down.size else end)
        t = body.time[on_base]
        tipping = body.tipping[on_base]
        k_tip = np.unravel_index(np.argmin(tipping), tipping.shape)
        k_lift = int(np.argmin(body.lift_off[on_base]))
        ahead = (position[:, 0] - position[0, 0]) - \
            (lower_position[:, 0] - lower_position[0, 0])
        pair = pairs.get((upper, base)) or pairs.get((base, upper))
        held = pair.time <= (t[-1] if t.size else -np.inf)
        k_use = int(np.argmax(pair.utilisation[held])) if held.any() else None
        uppers.append(UpperOutcome(
            upper, base, bool(down.size),
            float(body.time[down[0]] - arrival) if down.size else None,
            float(position[-1, 0] - position[0, 0]), float(ahead[-1]),
            float(ahead[on_base].max()) if t.size else 0.0,
            float(tipping[k_tip]), EDGES[k_tip[1]], float(t[k_tip[0]] - arrival),
            float(body.lift_off[on_base][k_lift]), float(t[k_lift] - arrival),
            float(pair.utilisation[held][k_use]) if k_use is not None else 0.0,
            float(pair.time[held][k_use] - arrival) if k_use is not None else float("nan")))
    return {"arrival": arrival, "uppers": [asdict(u) for u in uppers]}


#: m: the side-gap boxes reach this far from the block's side faces, the wake
#: box this far behind its downstream face; both stand up to the block's height
GAP_REACH = 0.5
WAKE_LENGTH = 1.0


def flow_speeds(run: Run, name: str, t: float) -> dict:
    """Mean FLUID speed (m/s) at the frame nearest ``t`` in boxes that move with
    block ``name`` (its pose from that step; an unturned block assumed):
    ``gap`` — beside its two side faces, over its length, GAP_REACH wide;
    ``wake`` — behind its downstream face, WAKE_LENGTH long, its width;
    with the particle counts, and ``block_speed`` (m/s)."""
    frame = run.frame(t)
    body = run.body(name)
    k = int(np.argmin(np.abs(body.time - frame.time))) if body.time.size else None
    spec = next(b for b in run.scene.block if b.name == name)
    half = 0.5 * block_size(run.scene, spec)
    center = body.position[k] if k is not None else np.array(spec.center)
    water = frame.kind == Kind.FLUID
    rel = frame.position[water] - center
    speed = np.linalg.norm(frame.velocity[water], axis=1)
    low = (rel[:, 2] > -half[2]) & (rel[:, 2] < half[2])
    along = np.abs(rel[:, 0]) < half[0]
    side = (np.abs(rel[:, 1]) > half[1]) & (np.abs(rel[:, 1]) < half[1] + GAP_REACH)
    behind = (rel[:, 0] > half[0]) & (rel[:, 0] < half[0] + WAKE_LENGTH) & \
        (np.abs(rel[:, 1]) < half[1])
    gap, wake = low & along & side, low & behind

    def mean(mask):
        return float(speed[mask].mean()) if mask.any() else float("nan")

    return {"time": frame.time, "gap": mean(gap), "gap_particles": int(gap.sum()),
            "wake": mean(wake), "wake_particles": int(wake.sum()),
            "block_speed": float(np.linalg.norm(body.velocity[k])) if k is not None else 0.0}


#: m: the approach box ends this far upstream of the blocks' upstream face and
#: is this long (it moves with them); its velocity profile is read in bands
#: this thick from the floor
APPROACH_GAP = 0.5
APPROACH_LENGTH = 1.5
APPROACH_BAND = 0.1


def approach_flow(run: Run, start: float, end: float) -> dict:
    """The current that meets the blocks, over the frames in [``start``, ``end``]
    (s): FLUID across the whole channel in a box APPROACH_LENGTH long ending
    APPROACH_GAP upstream of the most upstream block's upstream face at each
    frame (unturned blocks assumed; cut at the channel's start). Means over
    the frames of

    - ``depth`` (m): the water's volume over the box's floor, each particle
      l0³ (l0² per metre of width in 2D) — spray counts, air does not;
    - ``velocity`` (m/s): the mean streamwise velocity of those particles
      (the depth average);
    - ``flux`` (m³/s², per metre of width): the momentum flux h ū² + g h²/2
      with ū² the mean of the particles' u², what a block downstream meets;

    and ``heights`` (K,) (m, the bands' lower edges, APPROACH_BAND apart) with
    ``profile`` (K,) (m/s, the mean streamwise velocity in each band over all
    the frames; NaN where no water was), ``frames`` the number of frames used.
    """
    scene = run.scene
    l0 = scene.settings.spacing
    two_d = scene.settings.dimension == 2
    width = 1.0 if two_d else scene.channel.width
    g = float(np.linalg.norm(scene.fluid.gravity))
    bodies = [(run.body(spec.name), 0.5 * block_size(scene, spec)[0]) for spec in scene.block]
    bands = np.arange(0.0, scene.channel.height + 1e-9, APPROACH_BAND)
    speed_sum, count = np.zeros(bands.size), np.zeros(bands.size)
    rows = []
    for t in run.times:
        if not start - 1e-9 <= t <= end + 1e-9:
            continue
        front = min(float(np.interp(t, body.time, body.position[:, 0])) - half
                    for body, half in bodies)
        # the channel starts at x = 0: a box that would reach behind it is cut there
        lo, hi = max(front - APPROACH_GAP - APPROACH_LENGTH, 0.0), front - APPROACH_GAP
        if hi <= lo:
            continue
        frame = run.frame(t)
        x = frame.position[:, 0]
        box = (frame.kind == Kind.FLUID) & (x > lo) & (x < hi)
        u = frame.velocity[box, 0]
        depth = box.sum() * l0 ** (2 if two_d else 3) / ((hi - lo) * width)
        mean_u = float(u.mean()) if u.size else 0.0
        square = float((u * u).mean()) if u.size else 0.0
        rows.append((depth, mean_u, depth * square + 0.5 * g * depth * depth))
        band = np.clip(np.searchsorted(bands, frame.position[box, 2], side="right") - 1,
                       0, bands.size - 1)
        speed_sum += np.bincount(band, weights=u, minlength=bands.size)
        count += np.bincount(band, minlength=bands.size)
    if not rows:
        raise ValueError(f"no frame between {start:g} and {end:g} s in {run.path}")
    depth, velocity, flux = np.mean(rows, axis=0)
    with np.errstate(invalid="ignore"):
        profile = speed_sum / count
    return {"depth": float(depth), "velocity": float(velocity), "flux": float(flux),
            "heights": bands, "profile": profile, "frames": len(rows)}


def yaw_capacity(size, normal_force: float, static_friction: float, cells: int = 200) -> float:
    """N m: the largest yaw moment static friction can resist under a block of
    footprint ``size`` (x, y; m) pressed with ``normal_force`` (N) spread
    uniformly: μs (N/A) ∫ r dA about the centre (a midpoint sum of ``cells``²)."""
    a, b = float(size[0]), float(size[1])
    u = (np.arange(cells) + 0.5) / cells - 0.5
    x, y = np.meshgrid(a * u, b * u)
    return static_friction * normal_force * float(np.mean(np.hypot(x, y)))


def yaw_history(run: Run, name: str) -> dict:
    """Block ``name`` over the run: time (S,), the fluid's yaw moment T_z (N m,
    (S,)), the floor's normal force on it (N, (S,)) and the yaw moment its
    static friction could resist (N m, (S,)), and its yaw angle (degrees, (S,))."""
    from ..friction import friction_table
    body = run.body(name)
    spec = next(b for b in run.scene.block if b.name == name)
    size = block_size(run.scene, spec)
    mu = friction_table(run.scene)[frozenset((name, "floor"))].static
    pairs = run.pairs()
    floor = pairs.get((name, "floor")) or pairs.get(("floor", name))
    normal = np.zeros(body.time.size)
    if floor is not None:
        normal[np.searchsorted(body.time, floor.time)] = floor.normal_force
    q = body.orientation
    yaw = np.degrees(np.arctan2(2 * (q[:, 3] * q[:, 2] + q[:, 0] * q[:, 1]),
                                1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)))
    return {"time": body.time, "torque_z": body.torque[:, 2], "normal": normal,
            "capacity": yaw_capacity(size, 1.0, mu) * normal, "yaw": yaw}
