"""Equations of state (paper eqs. 5-8) in motion: hydrostatic rest for every law, and
buoyancy from the energy law (7) that the density-only Morris law (5) cannot produce."""

import math

import numpy as np
import pytest

from sphcase import material, scene, simulation

# ------------------------------------------------------------------ hydrostatic tank

G = 1.0  # m/s^2, tests/scenes/hydrostatic-tank.toml
C = 5.0  # m/s, sound speed at rest for every law below
T_TANK = 60.0  # C
EOS = {
    "morris": {"law": "morris", "c0": C, "p_background": 200.0},
    "tait": {"law": "tait", "c0": C, "gamma": 7.0, "p_background": 200.0},
    # c^2 = gamma c0_sq T / rho0 -> the same sound speed as the other two
    "energy": {"law": "energy", "c0_sq": C * C * 1000.0 / (4.0 * T_TANK), "gamma": 4.0},
}
# Interior pressure gradient against rho g. SPH's pressure gradient on a lattice has a 1 %
# normalisation error (cubic, h = 1.3 dx); a large background pressure adds a zeroth-order
# error on the slightly compressed lattice: the energy law carries p/(rho c^2) = 1/gamma and
# gives the same 6 % as a Morris fluid with that background pressure (checked by hand).
SLOPE_TOLERANCE = {"morris": 0.03, "tait": 0.03, "energy": 0.08}
# Largest departure of any fluid particle's p (wall rows included) from that interior line,
# in units of rho g dx: this is where the wall pressure (fluid p + rho g . r extrapolated)
# shows. Measured 0.07 (Morris, Tait) and 0.51 (energy); with the sign of the wall's gravity
# term flipped they become 1.8 and 0.9.
RESIDUAL_TOLERANCE = {"morris": 0.2, "tait": 0.2, "energy": 0.7}


@pytest.mark.parametrize("law", list(EOS))
def test_fluid_at_rest_in_closed_tank_stays_at_rest(law):
    sc = scene("hydrostatic-tank", eos=EOS[law])
    assert sc["physics"]["gravity"] == [0.0, -G]
    assert math.sqrt(G * sc["domain"]["size"][1]) / C < 0.1
    sim = simulation(sc)
    lay = sim.layout
    Lx, Ly = lay.extent
    tol = 0.5 * lay.dx
    end, interval = sc["time"]["end"], sc["time"]["output_interval"]
    settled_after = 0.5 * end
    late_speed = 0.0
    closest = math.inf
    n_samples = round(end / interval)
    for k in range(1, n_samples + 1):
        sim.run(k * interval)
        mp = material(sim)
        closest = min(closest, mp["x"].min(), mp["y"].min(), Lx - mp["x"].max(), Ly - mp["y"].max())
        assert closest > -tol, f"{law}: a fluid particle crossed a wall by {-closest:.3g} m at t = {sim.state.t:.3g} s"
        if sim.state.t >= settled_after - 1e-12:
            late_speed = max(late_speed, float(np.hypot(mp["vx"], mp["vy"]).max()))
    interior = (mp["y"] > 3 * lay.dx) & (mp["y"] < Ly - 3 * lay.dx)
    line = np.polyfit(mp["y"][interior], mp["p"][interior], 1)
    slope_ratio = -line[0] / (np.mean(mp["rho"]) * G)
    residual = np.abs(mp["p"] - np.polyval(line, mp["y"])).max() / (np.mean(mp["rho"]) * G * lay.dx)
    print(
        f"\nhydrostatic {law}: max speed after settling {late_speed / C:.2e} c; closest to a wall "
        f"{closest / lay.dx:.3f} dx; dp/dy = {slope_ratio:.4f} rho g; max |p - line| = {residual:.3f} rho g dx"
    )
    assert late_speed < 0.01 * C
    assert sim.wall_reflections() == 0  # the wall pressure alone holds the fluid (walls.reflect never acts)
    assert abs(slope_ratio - 1.0) < SLOPE_TOLERANCE[law]
    assert residual < RESIDUAL_TOLERANCE[law]
    assert np.all(mp["p"] > 0.0)


# ------------------------------------------------------------------ buoyancy


def warm_height(mp):
    """Temperature-weighted mean height of the warmer half of the fluid."""
    excess = np.clip(mp["T"] - np.median(mp["T"]), 0.0, None)
    return float(np.sum(excess * mp["y"]) / np.sum(excess))


def rise_and_late_speed(sc):
    sim = simulation(sc)
    y0 = warm_height(material(sim))
    end, interval = sc["time"]["end"], sc["time"]["output_interval"]
    late_speed = 0.0
    for k in range(1, round(end / interval) + 1):
        sim.run(k * interval)
        if sim.state.t >= 0.5 * end - 1e-12:
            mp = material(sim)
            late_speed = max(late_speed, float(np.hypot(mp["vx"], mp["vy"]).max()))
    return warm_height(material(sim)) - y0, late_speed


@pytest.mark.slow
def test_energy_eos_warm_fluid_rises_and_morris_does_not():
    energy = scene("buoyant-blob")
    dx = energy["particles"]["dx"]
    rise, speed = rise_and_late_speed(energy)
    # control 1: no gravity, the same expansion of the warm disc but no buoyancy
    rise_no_g, _ = rise_and_late_speed(scene("buoyant-blob", "physics.gravity=[0.0, 0.0]"))
    # control 2: the Morris law ignores T. c0 = 0.3 m/s gives sqrt(g H)/c0 = 0.1 as usual for
    # weakly compressible SPH; p_background = rho0 g H = 1 Pa keeps the top out of tension.
    morris = scene("buoyant-blob", eos={"law": "morris", "c0": 0.3, "p_background": 1.0})
    rise_morris, speed_morris = rise_and_late_speed(morris)
    print(
        f"\nbuoyancy: warm-half height change energy {rise * 1e3:.1f} mm (max speed late {speed:.2e} m/s), "
        f"energy without g {rise_no_g * 1e3:.1f} mm, morris {rise_morris * 1e3:.1f} mm "
        f"(max speed late {speed_morris:.2e} m/s)"
    )
    assert rise > 2 * dx, "warm fluid under the energy EOS should rise by more than two spacings"
    assert abs(rise_no_g) < 0.25 * rise, "the rise is not buoyancy: it happens without gravity too"
    assert rise_morris < 0.1 * rise
    assert speed_morris < speed / 3, "the Morris fluid moves about as much as the energy-EOS fluid"
