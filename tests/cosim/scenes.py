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
