"""The exact shallow-water bore that the free-bore validation compares with."""

import numpy as np
import pytest

from cosim.studies.fluid_problems import G, shallow_water_bore


@pytest.mark.parametrize("depth, velocity, film", [(1.0, 2.5, 0.1), (1.0, 0.0, 0.1),
                                                   (0.6, 1.0, 0.05)])
def test_the_bore_conserves_mass_and_momentum_and_the_rarefaction_its_invariant(
        depth, velocity, film):
    s = shallow_water_bore(depth, velocity, film)
    h, u, c = s["depth"], s["velocity"], s["bore_speed"]
    assert film < h < depth
    # Rankine–Hugoniot across the bore running into still water
    assert c * (h - film) == pytest.approx(h * u, rel=1e-9)
    assert c * h * u == pytest.approx(h * u ** 2 + 0.5 * G * (h ** 2 - film ** 2), rel=1e-9)
    # the Riemann invariant u + 2√(gh) is carried through the rarefaction
    assert u + 2 * np.sqrt(G * h) == pytest.approx(velocity + 2 * np.sqrt(G * depth), rel=1e-9)
    assert s["head_speed"] < s["tail_speed"] < c


def test_stokers_dam_break_on_a_wet_bed():
    # Stoker (1957), depth ratio 0.1 from rest: h*/h0 = 0.396
    assert shallow_water_bore(1.0, 0.0, 0.1)["depth"] == pytest.approx(0.396, abs=1e-3)


def test_the_cases_bore():
    s = shallow_water_bore(1.0, 2.5, 0.1)  # docs/explanation/cases.md
    assert (s["depth"], s["velocity"], s["bore_speed"]) == pytest.approx((0.612, 3.865, 4.621),
                                                                          abs=1e-3)


@pytest.mark.parametrize("depth, velocity, film, message", [
    (1.0, 2.5, 0.0, "depth > film > 0"), (0.1, 2.5, 0.2, "depth > film > 0"),
    (1.0, 9.0, 0.1, "shocked")])
def test_states_outside_the_solution_are_refused(depth, velocity, film, message):
    with pytest.raises(ValueError, match=message):
        shallow_water_bore(depth, velocity, film)
