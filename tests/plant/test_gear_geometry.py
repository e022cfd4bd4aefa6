"""`VehicleInfo.hull_clearance_m` and `tip_over_rad` against the vehicles' geometry written out
(assets/peregrine/README.md, assets/peregrine/peregrine.xml)."""

from __future__ import annotations

import math

import pytest

from mjlander import scenario
from mjlander.plant.config import PlantConfig
from mjlander.plant.physics import Physics


def test_the_peregrine_clears_0_4_m_and_tips_at_48_2_deg():
    info = Physics(PlantConfig.of(scenario.load("baseline_peregrine_zem_zev"))).vehicle_info()
    # pads: spheres r = 0.15 at x = -0.80, 1.5 m off the axis at 45 deg; hull: a sphere r = 1 at
    # x = 0.45 and rim spheres r = 0.1 at x = -0.45, both reaching down to x = -0.55
    assert info.hull_clearance_m == pytest.approx((-0.55) - (-0.95), abs=1e-9)
    # two neighbouring pads 1.5 sqrt(2) = 2.1213 m apart: their side 1.0607 m from the axis;
    # the CoM 0.95 m over the pads' lowest points (README: 48.2 deg)
    assert math.degrees(info.tip_over_rad) == pytest.approx(math.degrees(math.atan2(1.0607, 0.95)), abs=1e-3)
