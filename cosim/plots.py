"""Paper-style figures of a run (matplotlib, the ``plot`` extra).

- :func:`plan_view`: the free surface seen from above, coloured by speed on the
  paper's 0–5 m/s scale, x from 0 to 20 m, blocks drawn at their pose;
- :func:`side_view`: every fluid particle in the x–z plane, coloured by speed;
- :func:`body_history`: each block's displacement and rotation against time;
- :func:`margins_history`: how close each contact and block came to failing
  (cosim.margins): friction utilisation of the supports, tipping and lift-off
  margins against time.
"""

from __future__ import annotations

import numpy as np

from fluid import Kind

from .world import block_size
from .output import Run

SPEED_RANGE = (0.0, 5.0)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _footprint(run: Run, name: str, t: float) -> np.ndarray:
    """The block's plan-view outline (5, 2) at the step nearest ``t``."""
    from rigid.rotation import matrix
    body = run.body(name)
    k = int(np.argmin(np.abs(body.time - t))) if body.time.size else None
    spec = next(b for b in run.scene.block if b.name == name)
    half = 0.5 * block_size(run.scene, spec)
    corners = np.array([[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1], [-1, -1, 1]]) * half
    if k is None:
        return (np.array(spec.center) + corners)[:, :2]
    return (body.position[k] + corners @ matrix(body.orientation[k]).T)[:, :2]


def surface_particles(frame, spacing: float) -> np.ndarray:
    """Indices of the highest FLUID particle in each plan-view cell of ``spacing``."""
    fluid_rows = np.flatnonzero(frame.kind == Kind.FLUID)
    cells = np.floor(frame.position[fluid_rows, :2] / spacing).astype(np.int64)
    key = cells[:, 0] * 1_000_003 + cells[:, 1]
    order = np.lexsort((-frame.position[fluid_rows, 2], key))
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return fluid_rows[order[first]]


def frame_label(asked: float, frame_time: float) -> str:
    """"t = 1.00 s", saying which frame stands for a time between frames."""
    label = f"t = {frame_time:.2f} s"
    if abs(asked - frame_time) > 1e-9:
        label += f" (the frame nearest {asked:g} s)"
    return label


def plan_view(run: Run, t: float, path: str, x_range=(0.0, 20.0)) -> str:
    """The free surface from above at the frame nearest ``t``, saved to ``path``."""
    plt = _pyplot()
    frame = run.frame(t)
    top = surface_particles(frame, run.scene.settings.spacing)
    speed = np.linalg.norm(frame.velocity[top], axis=1)
    fig, ax = plt.subplots(figsize=(12, 4))
    art = ax.scatter(frame.position[top, 0], frame.position[top, 1], c=speed, s=4,
                     cmap="jet", vmin=SPEED_RANGE[0], vmax=SPEED_RANGE[1])
    for b in run.scene.block:
        outline = _footprint(run, b.name, frame.time)
        ax.fill(outline[:, 0], outline[:, 1], color="0.4", zorder=3)
    ax.set(xlim=x_range, ylim=(0, run.scene.channel.width), aspect="equal", xlabel="x (m)",
           ylabel="y (m)",
           title=f"{run.scene.info.name}: free surface at {frame_label(t, frame.time)}")
    fig.colorbar(art, ax=ax, label="speed (m/s)")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def side_view(run: Run, t: float, path: str, x_range=(0.0, 20.0)) -> str:
    """Every fluid particle in the x–z plane at the frame nearest ``t``."""
    plt = _pyplot()
    frame = run.frame(t)
    f = frame.kind == Kind.FLUID
    speed = np.linalg.norm(frame.velocity[f], axis=1)
    fig, ax = plt.subplots(figsize=(12, 3))
    art = ax.scatter(frame.position[f, 0], frame.position[f, 2], c=speed, s=2, cmap="jet",
                     vmin=SPEED_RANGE[0], vmax=SPEED_RANGE[1])
    body = frame.kind == Kind.BODY
    ax.scatter(frame.position[body, 0], frame.position[body, 2], s=2, color="0.3")
    ax.set(xlim=x_range, ylim=(0, run.scene.channel.height), xlabel="x (m)", ylabel="z (m)",
           title=f"{run.scene.info.name}: side view at {frame_label(t, frame.time)}")
    fig.colorbar(art, ax=ax, label="speed (m/s)")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def body_history(run: Run, path: str) -> str:
    """Displacement (m) and rotation angle (degrees) of every block against time."""
    plt = _pyplot()
    fig, (ax_d, ax_r) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name in run.body_names:
        b = run.body(name)
        if b.time.size == 0:
            continue
        displacement = np.linalg.norm(b.position - b.position[0], axis=1)
        angle = 2 * np.degrees(np.arccos(np.clip(np.abs(b.orientation[:, 3]), 0, 1)))
        ax_d.plot(b.time, displacement, label=name)
        ax_r.plot(b.time, angle, label=name)
    ax_d.set(ylabel="displacement (m)", title=f"{run.scene.info.name}: blocks")
    ax_r.set(xlabel="t (s)", ylabel="rotation (°)")
    ax_d.legend(loc="upper left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


#: where the margin plots are cut (a margin beyond holds with room to spare)
MARGIN_RANGE = (0.1, 100.0)


def _shown(values: np.ndarray) -> np.ndarray:
    """Margins for a log axis: inf (nothing breaks) drawn at the top of the range."""
    return np.clip(np.where(np.isfinite(values), values, MARGIN_RANGE[1]), 0.0,
                   MARGIN_RANGE[1])


def margins_history(run: Run, path: str) -> str:
    """Friction utilisation ``|F_t| / (μs N)`` of every support of a block (block on
    block, block on floor), and each block's smallest tipping margin and its
    lift-off margin, against time; 1 is where each fails."""
    plt = _pyplot()
    blocks = set(run.body_names)
    fig, (ax_u, ax_t, ax_l) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for (a, b), pair in sorted(run.pairs().items()):
        if not ({a, b} & blocks) or not ({a, b} <= blocks | {"floor"}):
            continue
        ax_u.plot(pair.time, pair.utilisation, ".", ms=2, label=f"{a}–{b}")
    for name in run.body_names:
        body = run.body(name)
        ax_t.plot(body.time, _shown(np.min(body.tipping, axis=1)), label=name)
        ax_l.plot(body.time, _shown(body.lift_off), label=name)
    ax_u.axhline(1.0, color="k", lw=0.8)
    ax_u.set(ylabel="|F_t| / (μs N)", ylim=(0, 1.1),
             title=f"{run.scene.info.name}: how close each constraint came to failing")
    for ax, label in ((ax_t, "tipping margin\n(smallest edge)"), (ax_l, "lift-off margin")):
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set(yscale="log", ylim=MARGIN_RANGE, ylabel=label)
    ax_l.set(xlabel="t (s)")
    for ax in (ax_u, ax_t):
        ax.legend(loc="upper left", fontsize=7, ncol=3, markerscale=4)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
