"""Loads on a fixed column against an experiment: Yeh & Petroff's bore (docs/results/loads.md).

A dam-break bore over a thin film hits a square column (the experiment of Yeh
& Petroff as digitised by Raad & Bidoae 2005, Fig. 18; the data ship in
``cosim/studies/data/yeh_petroff_force.txt`` with their source line). Flume 1.60 ×
0.61 m, gate at x = 0.4 m, water 0.30 m deep behind it and a 0.01 m film
downstream; column x 0.90–1.02 m, y 0.25–0.37 m (0.75 m high in the
experiment; 0.5 m here, with walls 0.5 m high, above any run-up of a 0.3 m
column).

The experiment's clock does not start at the gate's opening, so the two
force histories are compared with one fixed shift: the one that puts the
simulated force onset (the first time F_x exceeds :data:`ONSET_FORCE`) on the
experiment's. After it: the peak force (of a :data:`SMOOTHING` running mean,
MPS pressure being noisy step to step) and the quasi-steady force, the mean
over :data:`STEADY` s after the onset.
"""

from __future__ import annotations

import pathlib

import numpy as np

from ..scene import Scene, scene_from_dict

DATA = pathlib.Path(__file__).resolve().parent / "data"
#: N: the force that marks the onset, a small share of the experiment's peak (docs/results/loads.md)
ONSET_FORCE = 2.0
#: s after the onset over which the force is quasi-steady
STEADY = (0.6, 1.0)
#: s: the running mean the simulated force is read through
SMOOTHING = 0.01
#: s after the onset within which the peak is sought
PEAK_WINDOW = 0.3


def experiment() -> np.ndarray:
    """(K, 2): time (s, the experiment's clock), streamwise force (N)."""
    return np.loadtxt(DATA / "yeh_petroff_force.txt", comments="#")


def yeh_petroff(spacing: float = 0.02, end_time: float = 1.5) -> Scene:
    """The flume as a scene: closed, no inflow, the column fixed. The film is
    0.01 m or one particle layer where the spacing is coarser (more water)."""
    film = max(0.01, spacing)
    return scene_from_dict({
        "scene": {"name": "yeh_petroff", "dimension": 3, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": 0.001, "fixed_block_forces": True,
                     "dormancy": True},
        "channel": {"length": 1.6, "width": 0.61, "height": 0.5},
        "water": [{"min": [0.0, 0.0, 0.0], "max": [0.4, 0.61, 0.3]},
                  {"min": [0.4, 0.0, 0.0], "max": [1.6, 0.61, film]}],
        "block": [{"name": "column", "size": [0.12, 0.12, 0.5], "center": [0.96, 0.31, 0.25],
                   "motion": "fixed"}],
        "output": {"every": 0.1},
    })


def onset(time: np.ndarray, force: np.ndarray) -> float:
    """s: the first time ``force`` exceeds ONSET_FORCE."""
    above = np.flatnonzero(force > ONSET_FORCE)
    if not above.size:
        raise ValueError(f"the force never exceeds {ONSET_FORCE} N")
    return float(time[above[0]])


def running_mean(time: np.ndarray, values: np.ndarray, width: float) -> np.ndarray:
    """``values`` averaged over a centred window of ``width`` s (uniform steps)."""
    n = max(1, int(round(width / float(np.median(np.diff(time))))))
    kernel = np.ones(n) / n
    return np.convolve(values, kernel, mode="same")


def compare(time: np.ndarray, force: np.ndarray) -> dict:
    """The simulated F_x(t) (s, N) against the experiment: the clock shift
    (s, added to the simulation's), the peak and the quasi-steady force and
    the impulse over the first second after the onset (N s) of both, and
    their relative errors."""
    ref = experiment()
    smooth = running_mean(time, force, SMOOTHING)
    shift = onset(ref[:, 0], ref[:, 1]) - onset(time, smooth)
    t = time + shift
    start = onset(ref[:, 0], ref[:, 1])

    def window(x, lo, hi):
        return (x >= start + lo) & (x <= start + hi)

    peak_sim = float(smooth[window(t, 0.0, PEAK_WINDOW)].max())
    peak_exp = float(ref[window(ref[:, 0], 0.0, PEAK_WINDOW), 1].max())
    steady_sim = float(force[window(t, *STEADY)].mean())
    steady_exp = float(ref[window(ref[:, 0], *STEADY), 1].mean())
    first = window(t, 0.0, STEADY[1])
    first_exp = window(ref[:, 0], 0.0, STEADY[1])
    impulse_sim = float(np.trapezoid(force[first], t[first]))
    impulse_exp = float(np.trapezoid(ref[first_exp, 1], ref[first_exp, 0]))
    return {"shift": shift, "peak": peak_sim, "peak_experiment": peak_exp,
            "peak_error": peak_sim / peak_exp - 1.0, "steady": steady_sim,
            "steady_experiment": steady_exp, "steady_error": steady_sim / steady_exp - 1.0,
            "impulse": impulse_sim, "impulse_experiment": impulse_exp,
            "impulse_error": impulse_sim / impulse_exp - 1.0}
