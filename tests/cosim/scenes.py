"""Small coupled scenes shared by the cosim tests (2D, l0 = 0.05 m)."""

from cosim.scene import scene_from_dict


def tank_with_block(depth, block_z, density=2300.0, motion="dynamic", uplift=True,
                    backend="pybullet", size=0.5, end_time=1.0, fixed_forces=False,
                    height=None):
    """A 3 m 2D tank, water ``depth`` m, one block ``size`` wide and ``height`` tall
    (default: square) centred at x = 1.5."""
    return scene_from_dict({
        "scene": {"name": "tank", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": 0.05, "dt": 0.002, "uplift": uplift,
                     "fixed_block_forces": fixed_forces},
        "channel": {"length": 3.0, "width": 1.0, "height": 1.5},
        "water": [{"min": [0, 0, 0], "max": [3.0, 1.0, depth]}],
        "block": [{"name": "b0", "size": [size, 1.0, height or size],
                   "center": [1.5, 0.0, block_z],
                   "density": density, "motion": motion}],
        "rigid": {"backend": backend},
    })


def bore_on_block(spacing=0.05, dt=0.002, end_time=2.0, motion="fixed", density=2300.0,
                  substeps=1):
    """The paper's bore in 2D: 1 m deep at 2.5 m/s, fed at x = 0 over a 0.1 m
    layer, hitting a 0.5 m block standing on the floor at x = 4.25–4.75 m of a
    7 m channel whose far end is open."""
    return scene_from_dict({
        "scene": {"name": "bore", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": dt, "fixed_block_forces": True},
        "channel": {"length": 7.0, "width": 1.0, "height": 2.5},
        "water": [{"min": [0, 0, 0], "max": [7.0, 1.0, 0.1]},
                  {"min": [0, 0, 0], "max": [2.0, 1.0, 1.0], "velocity": [2.5, 0, 0]}],
        "inflow": {"x": 0.0, "depth": 1.0, "velocity": 2.5},
        "block": [{"name": "b0", "size": [0.5, 1.0, 0.5], "center": [4.5, 0.0, 0.25],
                   "density": density, "motion": motion}],
        "rigid": {"substeps": substeps},
    })


def column_on_block(spacing=0.05, dt=0.002, end_time=5.0, density=1200.0):
    """A closed 2D tank 2 m long: a water column 0.6 m wide and 1 m high at the
    left wall collapses onto a free 0.3 m block resting on the floor at x = 1.3 m."""
    return scene_from_dict({
        "scene": {"name": "column", "dimension": 2, "end_time": end_time},
        "numerics": {"spacing": spacing, "dt": dt},
        "channel": {"length": 2.0, "width": 1.0, "height": 1.5},
        "water": [{"min": [0, 0, 0], "max": [0.6, 1.0, 1.0]}],
        "block": [{"name": "b0", "size": [0.3, 1.0, 0.3], "center": [1.3, 0.0, 0.15],
                   "density": density}],
    })
