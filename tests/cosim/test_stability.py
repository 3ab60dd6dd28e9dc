"""Hard coupled cases stay numerically stable (issue: impacts, stacks, thin
films, light bodies, long runs). Each asserts numbers, not only that it ran."""

import numpy as np
import pytest

import fluid
from cosim.plan import LightBodyWarning
from cosim.scene import override, scene_from_dict
from cosim.simulation import Simulation
from fluid import Kind
from cosim.studies.loads import running_mean
from cosim.studies.validation import (WALL_MODELS, bore_on_block, column_on_block,
                                      drop_light_box, gaps_3d, mechanical_energy)
from tests.conftest import PINNED_THREADS

RHO, G = 1000.0, 9.81
BORE_DEPTH, BORE_SPEED = 1.0, 2.5
#: the bore's 1 m front collapsing onto the 0.1 m film runs at about U + 2√(gh)
FRONT_SPEED = BORE_SPEED + 2 * np.sqrt(G * BORE_DEPTH)


def fluid_speed(sim):
    s = sim.state
    return np.linalg.norm(s.velocity[s.kind == Kind.FLUID], axis=1)


def block_pressure(sim):
    """The highest pressure (Pa) on the blocks: their BODY particles', or the
    face patches' of fixed blocks that are surfaces."""
    s = sim.state
    body = s.kind == Kind.BODY
    peak = float(s.pressure[body].max()) if body.any() else 0.0
    surfaces = sim.solver.surfaces
    if surfaces is not None and surfaces.body_ids.size:
        peak = max(peak, float(surfaces.probes.pressures(s).max()))
    return peak


def run_checked(sim, end_time, every_step=None):
    """Step to ``end_time``; return the worst fluid speed, block pressure and the
    most fluid found inside a block at any step."""
    worst = {"speed": 0.0, "pressure": 0.0, "min_pressure": 0.0, "inside": 0, "force_x": []}
    while sim.time < end_time - 1e-9:
        report = sim.step()
        s = sim.state
        worst["speed"] = max(worst["speed"], fluid_speed(sim).max())
        worst["pressure"] = max(worst["pressure"], block_pressure(sim))
        worst["min_pressure"] = min(worst["min_pressure"], s.pressure.min())
        worst["inside"] = max(worst["inside"], sim.particles_inside_blocks())
        worst["force_x"].append(sim.last_force[0][0])
        if every_step is not None:
            every_step(sim, report)
    worst["force_x"] = np.array(worst["force_x"])
    return worst


#: a measured failure of the experimental, non-default surface walls at l0 =
#: 0.05 m on PINNED_THREADS threads, kept so that it runs, strict so that it
#: reports the day it is mended; on one thread the same case stays under every
#: bound, and runs as a plain test
SURFACES_BORE_XFAIL = pytest.mark.xfail(
    strict=True, raises=AssertionError,
    reason="surface walls (numerics.walls = 'surfaces', experimental, not the default "
    "while a check of docs/results/validation.md is unmet): at l0 = 0.05 m on "
    f"{PINNED_THREADS} Numba threads "
    "the block's highest pressure, 193 kPa on its lee face at 1.72 s, exceeds the 178 kPa "
    "bound, where the particle walls read 169 kPa and the block as a box surface 138 kPa; "
    "every other assertion is met, and the pressure is asserted last "
    "(docs/results/validation.md)")


@pytest.mark.parametrize("spacing,dt,walls", [
    (0.1, 0.004, "particles"),
    (0.1, 0.004, "surfaces"),
    (0.1, 0.004, "boxes"),
    pytest.param(0.05, 0.002, "particles", marks=pytest.mark.slow),
    pytest.param(0.05, 0.002, "surfaces", marks=pytest.mark.slow),
    pytest.param(0.05, 0.002, "boxes", marks=pytest.mark.slow),
])
def test_bore_into_a_fixed_block(spacing, dt, walls, pinned_threads, request,
                                 record_property):
    if (spacing, walls) == (0.05, "surfaces") and pinned_threads == PINNED_THREADS:
        request.applymarker(SURFACES_BORE_XFAIL)
    sim = Simulation(override(bore_on_block(spacing, dt, end_time=2.5, length=7.0),  # its end wall too
                              WALL_MODELS[walls]))
    worst = run_checked(sim, 2.5)
    late = worst["force_x"][int(0.3 * worst["force_x"].size):]
    # the load's peak as the loads pages read it, a 10 ms mean: a single step's
    # can be one particle's impact on the face (docs/results/stability.md)
    steps = dt * np.arange(1, worst["force_x"].size + 1)
    peak = running_mean(steps, worst["force_x"], 0.01).max()
    for name, value in (("fastest fluid m/s", worst["speed"]),
                        ("peak block pressure kPa", worst["pressure"] / 1e3),
                        ("mean load after impact kN/m", late.mean() / 1e3),
                        ("peak load kN/m", worst["force_x"].max() / 1e3),
                        ("peak load, 10 ms mean, kN/m", peak / 1e3)):
        record_property(name, round(float(value), 3))
    assert worst["inside"] == 0
    assert worst["min_pressure"] >= 0.0
    # no particle far beyond the front speed (the figures: docs/results/stability.md)
    assert worst["speed"] < 1.25 * FRONT_SPEED
    # the block is pushed downstream; the peak stays under the surge force of FEMA P-646,
    # 4.5 ρgh² = 44 kN/m for a 1 m bore
    flux = RHO * BORE_SPEED ** 2 * BORE_DEPTH + 0.5 * RHO * G * BORE_DEPTH ** 2
    assert late.mean() > 0.1 * flux
    assert peak < 4.5 * RHO * G * BORE_DEPTH ** 2
    # the peak pressure below twice the front's stagnation pressure ρu²
    # plus hydrostatic over the whole wall height (178 kPa); last, as the
    # surface walls' expected failure at 0.05 m is of it alone
    assert worst["pressure"] < 2 * RHO * FRONT_SPEED ** 2 + RHO * G * 2.5


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_a_step_beyond_the_courant_limit_is_split_not_crashed(walls, record_property):
    """dt = 0.02 s at l0 = 0.1 m is Courant ≈ 1.3 at the front: every step is
    split, and the flow matches a run with five times smaller steps."""
    def run(dt):
        sim = Simulation(override(bore_on_block(0.1, dt, end_time=1.0, length=7.0),
                                  WALL_MODELS[walls]))
        substeps = []
        worst = run_checked(sim, 1.0, lambda s, r: substeps.append(r.substeps))
        s = sim.state
        wet = (s.kind == Kind.FLUID) & (s.number_density > 0.5 * sim.solver.weight_n.n0)
        front = s.position[wet & (s.position[:, 2] > 0.15), 0].max()
        return np.array(substeps), worst, front

    long_steps, worst, front = run(0.02)
    short_steps, reference, reference_front = run(0.004)
    late, reference_late = (w["force_x"][w["force_x"].size // 2:].mean()
                            for w in (worst, reference))
    for name, value in (("substeps min", long_steps.min()), ("substeps max", long_steps.max()),
                        ("front m", front), ("reference front m", reference_front),
                        ("late load kN/m", late / 1e3),
                        ("reference late load kN/m", reference_late / 1e3)):
        record_property(name, round(float(value), 3))
    assert long_steps.min() >= 2 and long_steps.max() >= 6
    assert worst["inside"] == 0 and worst["speed"] < 1.25 * FRONT_SPEED
    assert abs(front - reference_front) < 0.3
    assert late == pytest.approx(reference_late, rel=0.15)


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_gaps_of_one_particle_between_blocks_and_walls(walls, record_property):
    """Two 0.5 m blocks 0.1 m (= l0) from each other and from the side walls,
    sliding in a 0.6 m bore: no fluid gets into a block, nothing leaks through
    a wall, the blocks do not wander sideways, and water passes the gaps —
    with either wall model."""
    sim = Simulation(override(gaps_3d(end_time=1.0), [f'numerics.walls="{walls}"']))
    worst = run_checked(sim, 1.0)
    assert worst["inside"] == 0
    assert worst["speed"] < 1.25 * (2.5 + 2 * np.sqrt(G * 0.6))
    assert np.allclose(sim.frames.center[:, 1], [0.35, 0.95], atol=0.01)
    assert np.all(sim.frames.center[:, 0] > 3.25 + 0.1)  # they slid downstream
    s = sim.state
    wet = s.kind == Kind.FLUID
    behind = wet & (s.position[:, 0] > sim.frames.center[:, 0].max() + 0.25)
    y = s.position[:, 1]
    record_property("fastest fluid m/s", round(worst["speed"], 2))
    for lo, hi in ((0.0, 0.1), (0.6, 0.7), (1.2, 1.3)):
        passed = np.count_nonzero(behind & (y > lo) & (y < hi))
        record_property(f"fluid behind the gap at y = {lo:g}-{hi:g} m", passed)
        assert passed > 0


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_light_box_is_stable_at_the_documented_step(walls, record_property):
    """Density 300 dropped 0.2 m into water at numerics.dt = 0.002 s, one rigid
    substep (docs/results/stability.md: stable up to dt = 0.004 s with one substep, 0.008 s
    with four)."""
    out = drop_light_box(300.0, dt=0.002, substeps=1, walls=walls)
    for name, key in (("draught m", "draught"), ("heave m", "heave"),
                      ("peak speed m/s", "peak_speed")):
        record_property(name, round(out[key], 4))
    assert out["status"] == "stable"
    assert out["draught"] == pytest.approx(out["expected"], rel=0.1)
    assert out["heave"] < 0.04  # 2–3 s after the drop
    assert out["peak_speed"] < 1.05 * out["impact_speed"]  # never faster than it fell


@pytest.mark.parametrize("walls", ["particles", "surfaces"])
def test_light_box_coupling_blow_up_is_an_error_not_a_flight(walls, record_property):
    """A box of density 100 at dt = 0.016 s is unstable (docs/results/stability.md):
    it is warned about when built, and the run ends with a
    SimulationError that says where."""
    with pytest.warns(LightBodyWarning, match="measured stable for it is 0.002 s"):
        out = drop_light_box(100.0, dt=0.016, substeps=1, walls=walls)
    record_property("status", out["status"])
    assert out["status"] != "stable"
    assert "at step" in out["status"] and ("left the channel" in out["status"]
                                           or "leaked" in out["status"])
    assert out["time"] < 3.0  # before the run's end


@pytest.mark.parametrize("spacing,dt,walls", [
    (0.05, 0.002, "particles"),
    (0.05, 0.002, "surfaces"),
    pytest.param(0.025, 0.001, "particles", marks=pytest.mark.slow),
])
def test_column_collapsing_onto_a_free_block_never_gains_energy(spacing, dt, walls,
                                                                  record_property):
    sim = Simulation(override(column_on_block(spacing, dt, end_time=5.0),
                              [f'numerics.walls="{walls}"']))
    energy = [mechanical_energy(sim)["total"]]
    furthest = 0.0
    while sim.time < 5.0 - 1e-9:
        sim.step()
        energy.append(mechanical_energy(sim)["total"])
        furthest = max(furthest, sim.frames.center[0][0])
    energy = np.array(energy)
    # never more than 1 % above the start, nor above any earlier minimum
    # (the figures: docs/results/stability.md)
    rise = energy - np.minimum.accumulate(energy)
    for name, value in (("max E/E0", energy.max() / energy[0]),
                        ("largest rise / E0", rise.max() / energy[0]),
                        ("E(end)/E0", energy[-1] / energy[0])):
        record_property(name, round(float(value), 5))
    assert energy.max() <= 1.01 * energy[0]
    assert rise.max() <= 0.01 * energy[0]
    assert furthest > 1.3 + 0.3  # the block was really hit (measured: to the end wall)
    assert energy[-1] < 0.8 * energy[0]  # and the flow dissipated


def test_a_block_thrown_out_of_the_channel_stops_the_run():
    """A rigid blow-up (here: a block given 60 m/s upwards in a dry scene) is a
    SimulationError naming the block, the step and the remedy."""
    sim = Simulation(scene_from_dict({
        "scene": {"dimension": 3, "end_time": 1.0},
        "block": [{"name": "b0", "size": [0.5, 1.5, 0.5], "center": [10.25, 2.45, 0.25]}]}))
    sim.rigid.set_velocity(sim.handles["b0"], (0.0, 0.0, 60.0), (0.0, 0.0, 0.0))
    with pytest.raises(fluid.SimulationError, match="block 'b0' left the channel") as err:
        for _ in range(100):
            sim.step()
    assert "numerics.dt" in str(err.value)
    # 2 × 2 m walls + 0.5 m at 60 m/s (less gravity): about 0.08 s, step 16
    assert 10 <= err.value.step <= 25
