"""Coupling invariants (docs/explanation/method.md): Archimedes, floating, resting loads with and
without uplift, and the backend swap."""

import numpy as np
import pytest

import rigid
from fluid import Kind
from cosim.scene import scene_from_dict
from cosim.simulation import Simulation
from cosim.studies.validation import tank_with_block, water_level

from ..rigid.engines import backend_param

RHO_G = 1000.0 * 9.81
SIDE = 0.5
VOLUME = SIDE * SIDE  # per metre of width (2D)


def averaged(sim, steps, after, value):
    out = []
    for _ in range(steps):
        sim.step()
        if sim.time > after:
            out.append(value(sim))
    return np.mean(out, axis=0)


def test_fixed_submerged_block_feels_archimedes():
    sim = Simulation(tank_with_block(1.2, 0.5, motion="fixed", fixed_forces=True))
    assert sim.rigid is None
    force = averaged(sim, 400, 0.3, lambda s: s.last_force[0])
    assert force[2] == pytest.approx(RHO_G * VOLUME, rel=0.05)


@pytest.mark.parametrize("uplift,expected", [(True, (2300.0 - 1000.0) * 9.81 * VOLUME),
                                             (False, 2300.0 * 9.81 * VOLUME)])
def test_resting_block_presses_on_the_floor(uplift, expected):
    # water exactly as deep as the block: its top face is dry
    sim = Simulation(tank_with_block(SIDE, SIDE / 2, uplift=uplift))
    load = averaged(sim, 400, 0.3,
                    lambda s: rigid.contact_stack(s.rigid.contacts()).load_on("floor"))
    assert load == pytest.approx(expected, rel=0.05)
    # the uplift's share of the load, kept apart: the bottom face's ρ g h A
    assert sim.last_uplift[0][2] == pytest.approx(RHO_G * VOLUME if uplift else 0.0, rel=0.15)


def test_light_box_settles_half_submerged():
    # 0.6 × 0.3 m at density 500, dropped from a draught of 0.10 m; it settles at
    # 0.15 m (B > √3 H keeps it upright: a square box this light floats tilted)
    sim = Simulation(tank_with_block(1.0, 1.05, density=500.0, size=0.6, height=0.3,
                                     end_time=3.0))
    draught = averaged(sim, 1500, 1.0,
                       lambda s: water_level(s.state, 0.05, [(0.4, 0.9), (2.1, 2.6)])
                       - (s.frames.center[0][2] - 0.15))
    assert draught == pytest.approx(0.15, rel=0.05)
    assert abs(sim.orientation[0][1]) < 0.02


@pytest.mark.parametrize("engine", [backend_param("pybullet"), backend_param("mujoco")])
def test_backends_agree_on_a_resting_block(engine):
    def settle(backend):
        sim = Simulation(tank_with_block(SIDE, SIDE / 2), backend=backend)
        for _ in range(200):
            sim.step()
        return sim.frames.center[0].copy(), sim.last_force[0].copy()

    (p_engine, f_engine), (p_ref, f_ref) = settle(engine), settle("reference")
    assert np.allclose(p_engine, p_ref, atol=1e-3)
    assert np.allclose(f_engine, f_ref, rtol=0.05, atol=0.05 * RHO_G * VOLUME)


def test_one_sided_water_load_gives_force_and_torque():
    """Water 0.4 m deep against one face of a fixed 0.5 × 0.6 m block (2D): the
    face takes ½ρgh² at h/3 above the floor; the wetted strip of the bottom face
    next to the water adds a little uplift."""
    scene = scene_from_dict({
        "scene": {"name": "dam", "dimension": 2, "end_time": 1.0},
        "numerics": {"spacing": 0.025, "dt": 0.001, "fixed_block_forces": True},
        "channel": {"length": 2.0, "width": 1.0, "height": 1.0},
        "water": [{"min": [0, 0, 0], "max": [1.25, 1.0, 0.4]}],
        "block": [{"name": "b0", "size": [0.5, 1.0, 0.6], "center": [1.5, 0.0, 0.3],
                   "motion": "fixed"}]})
    sim = Simulation(scene)
    wrench = averaged(sim, 500, 0.2, lambda s: np.r_[s.last_force[0], s.last_torque[0]])
    fx, fz, ty = wrench[0], wrench[2], wrench[4]
    assert fx == pytest.approx(0.5 * RHO_G * 0.4 ** 2, rel=0.05)
    side = -(0.3 - 0.4 / 3) * fx  # the face load's moment about the centre
    # the bottom strip's uplift acts between the block's centre and its wet edge
    assert side - 0.01 * abs(side) < ty < side + 0.25 * fz


def test_surface_walls_carry_the_blocks_as_particle_walls_do():
    """With numerics.walls = "surfaces": Archimedes on a fixed submerged block
    (of particles, and as a box surface), the resting block's floor load with
    the uplift, and the float's draught, within the same 5 % (the figures side
    by side: docs/results/validation.md)."""
    from cosim.scene import override
    surfaces = ['numerics.walls="surfaces"']
    for fixed in ("particles", "surfaces"):
        sim = Simulation(override(tank_with_block(1.2, 0.5, motion="fixed", fixed_forces=True),
                                  surfaces + [f'numerics.fixed_blocks="{fixed}"']))
        assert (sim.state.kind == Kind.BODY).any() == (fixed == "particles")
        assert averaged(sim, 400, 0.3, lambda s: s.last_force[0])[2] == pytest.approx(
            RHO_G * VOLUME, rel=0.05)
    sim = Simulation(override(tank_with_block(SIDE, SIDE / 2), surfaces))
    load = averaged(sim, 400, 0.3,
                    lambda s: rigid.contact_stack(s.rigid.contacts()).load_on("floor"))
    assert load == pytest.approx((2300.0 - 1000.0) * 9.81 * VOLUME, rel=0.05)
    sim = Simulation(override(tank_with_block(1.0, 1.05, density=500.0, size=0.6, height=0.3,
                                              end_time=3.0), surfaces))
    draught = averaged(sim, 1500, 1.0,
                       lambda s: water_level(s.state, 0.05, [(0.4, 0.9), (2.1, 2.6)])
                       - (s.frames.center[0][2] - 0.15))
    assert draught == pytest.approx(0.15, rel=0.05)
