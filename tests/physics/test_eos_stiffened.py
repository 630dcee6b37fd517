"""The stiffened-gas law (psph/physics/eos/stiffened.py), against its analytic relations and in a run."""

import numpy as np
import pytest

from psph.physics import eos
from psph.scene import SceneError
from sphcase import material, scene, simulation

GAMMA, P_INF = 2.0, 12300.0
T_K = 60.0 + 273.15
CV = 12500.0 / (1000.0 * T_K)  # p = 200 Pa and c = 5 m/s at rho0 = 1000, T = 60 C (as the Morris tank)
TABLE = {"law": "stiffened", "heat_capacity_ratio": GAMMA, "cv": CV, "p_inf": P_INF}


def test_pressure_sound_speed_and_inverse_are_the_stiffened_gas_relations():
    law, par = eos.law_parameters(TABLE)
    assert law == eos.STIFFENED and eos.USES_TEMPERATURE[law]
    for rho, T in ((990.0, 20.0), (1000.0, 60.0), (1013.0, 95.0), (1.2, -40.0)):
        p, c = eos.state_of(law, par, rho, 1000.0, T)
        tk = T + 273.15
        assert p == pytest.approx((GAMMA - 1.0) * rho * CV * tk - P_INF, rel=1e-13, abs=1e-9)
        assert c * c == pytest.approx(GAMMA * (p + P_INF) / rho, rel=1e-13)
        assert eos.density_of(law, par, p, 1000.0, T) == pytest.approx(rho, rel=1e-12)
        # c^2 = dp/drho along an isentrope, on which T_K is proportional to rho^(gamma - 1)
        d = 1e-6 * rho
        p_up = eos.pressure_of(law, par, rho + d, 1000.0, tk * ((rho + d) / rho) ** (GAMMA - 1.0) - 273.15)
        p_dn = eos.pressure_of(law, par, rho - d, 1000.0, tk * ((rho - d) / rho) ** (GAMMA - 1.0) - 273.15)
        assert (p_up - p_dn) / (2 * d) == pytest.approx(c * c, rel=1e-6)


def test_stiffened_gas_needs_its_keys():
    with pytest.raises(SceneError, match="eos.p_inf"):
        scene("hydrostatic-tank", eos={"law": "stiffened", "heat_capacity_ratio": GAMMA, "cv": CV})
    with pytest.raises(SceneError, match="eos.c0"):
        scene("hydrostatic-tank", eos=dict(TABLE, c0=5.0))


def test_stiffened_gas_tank_holds_hydrostatic_pressure():
    """The Morris hydrostatic tank with the stiffened gas at the same rest pressure and sound speed: every
    fluid particle's p is the law's p(rho, T), and the pressure gradient carries the weight, dp/dy = -rho g."""
    sc = scene("hydrostatic-tank", "time.end=0.3", eos=TABLE)
    sim = simulation(sc)
    sim.run()
    f = material(sim)
    expected = (GAMMA - 1.0) * f["rho"] * CV * (f["T"] + 273.15) - P_INF
    np.testing.assert_allclose(f["p"], expected, rtol=0, atol=1e-9 * P_INF)
    g = -sc["physics"]["gravity"][1]
    interior = (f["y"] > 0.04) & (f["y"] < 0.16)
    slope = np.polyfit(f["y"][interior], f["p"][interior], 1)[0]
    assert slope == pytest.approx(-1000.0 * g, rel=0.05)
    assert np.max(np.hypot(f["vx"], f["vy"])) < 0.05
