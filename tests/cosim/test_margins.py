"""The interface margins (cosim.margins, docs/reference/run-file.md) against statics done by hand."""

import math

import numpy as np
import pytest

import rigid
from cosim.margins import EDGES, block_margins, utilisation
from cosim.simulation import Simulation
from cosim.studies.validation import tank_with_block

G = np.array([0.0, 0.0, -9.81])
SIZE = np.array([0.5, 1.5, 0.5])
MASS = 0.5 * 1.5 * 0.5 * 2300.0
W = MASS * 9.81
ON_FLOOR = np.array([10.25, 2.45, 0.25])


def margins(force=(0, 0, 0), torque=(0, 0, 0), contacts=(), rotation=np.eye(3),
            name="b0", center=ON_FLOOR):
    m = block_margins(name, center, rotation, SIZE, MASS, G, np.array(force, float),
                      np.array(torque, float), list(contacts))
    return dict(zip(EDGES, m.tipping)), m.lift_off


def test_a_push_through_the_centre_tips_about_the_downstream_edge_only():
    # restoring W a/2 against overturning F c/2
    tipping, lift_off = margins(force=(0.3 * W, 0, 0))
    assert tipping["x+"] == pytest.approx(1 / 0.3)
    assert tipping["x-"] == math.inf and tipping["y+"] == math.inf
    assert lift_off == math.inf


def test_uplift_lowers_the_apparent_weight_and_the_lift_off_margin():
    tipping, lift_off = margins(force=(0.3 * W, 0, 0.4 * W))
    assert lift_off == pytest.approx(1 / 0.4)
    assert tipping["x+"] == pytest.approx(0.6 / 0.3)
    floating, lifted = margins(force=(0.0, 0.0, 1.2 * W))
    assert lifted < 1 and floating["x+"] == 0.0


def test_a_torque_equal_to_the_restoring_moment_is_the_balance():
    tipping, _ = margins(torque=(0, 0.25 * W, 0))
    assert tipping["x+"] == pytest.approx(1.0)
    assert tipping["x-"] == math.inf
    side, _ = margins(torque=(-0.75 * W, 0, 0))  # about −x: turns over the y+ edge
    assert side["y+"] == pytest.approx(1.0)


def test_edges_are_named_in_world_axes_when_the_block_has_turned():
    yaw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z
    tipping, _ = margins(force=(0.3 * W, 0, 0), rotation=yaw)
    # the 1.5 m edge now lies along x: arm 0.75 m against a 0.25 m lever
    assert tipping["x+"] == pytest.approx(0.75 / (0.3 * 0.25))


def test_the_load_of_a_block_above_counts_with_its_point_of_action():
    """A base under an upper block pushed by 0.6 W: the interface passes 0.6 W
    downstream and W down at its centre, 0.5 m above the base's bottom."""
    interface = rigid.Contact("b3", "b0", np.array([10.25, 2.45, 0.5]), np.array([0.0, 0.0, 1.0]),
                        W, np.array([-0.6 * W, 0.0, 0.0]), 0.0)
    floor = rigid.Contact("b0", "floor", np.array([10.25, 2.45, 0.0]), np.array([0.0, 0.0, 1.0]),
                    2 * W, np.array([-0.6 * W, 0.0, 0.0]), 0.0)
    base, base_lift = margins(contacts=[interface, floor])
    assert base["x+"] == pytest.approx((0.25 * W) / (0.6 * W * 0.5 - 0.25 * W))
    assert base_lift == math.inf
    upper, _ = margins(force=(0.6 * W, 0, 0), contacts=[interface], name="b3",
                       center=ON_FLOOR + [0, 0, 0.5])
    assert upper["x+"] == pytest.approx(1 / 0.6)  # its support is not a load on it
    assert utilisation(W, [-0.6 * W, 0, 0], 0.4) == pytest.approx(1.5)
    assert utilisation(0.0, [0, 0, 0], 0.4) == 0.0


def test_a_block_resting_in_still_water_holds_by_its_density_ratio():
    """Water as deep as the block, uplift on: lift-off margin ρ_block / ρ_water."""
    sim = Simulation(tank_with_block(0.5, 0.25))
    lift, use = [], []
    for _ in range(400):
        report = sim.step()
        if sim.time > 0.3:
            lift.append(report.blocks["b0"].lift_off)
            use += [u for c, u in zip(report.contacts, report.utilisation)
                    if "floor" in (c.body_a, c.body_b)]
    assert np.median(lift) == pytest.approx(2.3, rel=0.05)
    assert max(use) < 0.05


def test_a_block_that_has_slid_on_its_base_turns_over_the_base_edge():
    """Slid 0.2 m downstream on a same-size base: the pivot is the base's front
    edge, 0.05 m ahead of the centre of mass."""
    from cosim.margins import support_box
    center = ON_FLOOR + [0.2, 0.0, 0.5]
    support = support_box(SIZE, np.eye(3), center, [(ON_FLOOR, np.eye(3), SIZE)])
    assert np.allclose(support[0][:2], [-0.25, -0.75])
    assert np.allclose(support[1][:2], [0.05, 0.75])
    m = block_margins("b3", center, np.eye(3), SIZE, MASS, G, np.array([0.1 * W, 0, 0]),
                      np.zeros(3), [], support)
    tipping = dict(zip(EDGES, m.tipping))
    assert tipping["x+"] == pytest.approx((0.05 * W) / (0.1 * W * 0.25))
    assert tipping["x-"] == math.inf


def stack_scene(overhang):
    from cosim.scene import scene_from_dict
    block = {"size": [0.5, 1.5, 0.5]}
    return scene_from_dict({"scene": {"dimension": 3, "end_time": 1.5},
                            "block": [dict(block, name="b0", center=[10.25, 2.45, 0.25]),
                                      dict(block, name="b3", center=[10.25 + overhang, 2.45,
                                                                     0.75])]})


@pytest.mark.parametrize("overhang,falls", [(0.1, False), (0.3, True)])
def test_the_stack_outcome_says_whether_and_where_an_upper_block_fell(tmp_path, overhang,
                                                                      falls):
    """Dry: an upper block with its centre beyond its base's edge (0.3 m over
    a 0.5 m base) falls off downstream; at 0.1 m it stays."""
    import cosim
    from cosim.studies.findings import stack_outcome
    summary = cosim.run(stack_scene(overhang), out=str(tmp_path / "s.h5"), progress=False)
    result = stack_outcome(cosim.open_run(summary.path))
    assert result["arrival"] == 0.0
    (upper,) = result["uppers"]
    assert (upper["name"], upper["base"], upper["fell"]) == ("b3", "b0", falls)
    if falls:
        assert upper["landing_x"] > 0.1 and upper["min_tipping"] < 1.0
        assert upper["tipping_edge"] == "x+" and upper["fall_time"] < 1.0
        run = cosim.open_run(summary.path)
        before = upper["fall_time"] - 0.05  # read only up to just before it fell
        (early,) = stack_outcome(run, until=before)["uppers"]
        body = run.body("b3")
        k = np.flatnonzero(body.time <= before + 1e-9)[-1]
        assert not early["fell"] and early["fall_time"] is None
        assert early["landing_x"] == pytest.approx(body.position[k, 0] - body.position[0, 0])
        assert early["min_tipping"] >= upper["min_tipping"]
    else:
        assert upper["fall_time"] is None and abs(upper["landing_x"] - 0.0) < 1e-3
        assert upper["min_tipping"] == math.inf and upper["max_utilisation"] < 0.01


def test_yaw_capacity_of_a_uniformly_pressed_footprint():
    """A square of side a: ∫ r dA / A = a (√2 + ln(1 + √2)) / 6 ≈ 0.3826 a."""
    from cosim.studies.findings import yaw_capacity
    a = 0.5
    exact = a * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
    assert yaw_capacity((a, a), 1000.0, 0.4) == pytest.approx(0.4 * 1000 * exact, rel=1e-4)
    assert yaw_capacity((0.5, 1.5), 1000.0, 0.4) > yaw_capacity((0.5, 0.5), 1000.0, 0.4)
