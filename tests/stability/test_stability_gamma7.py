"""Stability case 3: gamma = 7 with a small sound speed, closed tank with a hot block.

True behaviour (measured over 3000 steps, 400 fluid particles): both runs stay bounded,
no blow-up.
  energy EOS, c0_sq = 0.05 (scenes/gamma7-energy.toml): max |rho/rho0 - 1| = 0.12,
    max speed 5.7e-3 m/s (Mach 0.05 against c = 0.12-0.17 m/s).
    Bound 0.2: the hot block (2x the pressure of the cold fluid at equal density) must
    expand to rho_hot/rho_cold = (40/80)^(1/7) = 0.906 to balance, a static |drho| of
    0.094 (hydrostatics add 1 %); the sudden start can overshoot that by up to 2x.
  Tait EOS, c0 = 0.14 m/s (scenes/gamma7-tait.toml): max |rho/rho0 - 1| = 0.040,
    max speed 8.6e-3 m/s (Mach 0.06).
    Bound 0.1 (= the free-fall Mach number sqrt(g H)/c0): the hydrostatic change is only
    g H / c0^2 = 1 % top to bottom; the rest is noise from particle pairing (the top is in
    tension with p_background = 0, and the cubic kernel pairs particles, see below).
Both bounds are far inside checks.density_band [0.5, 2], which would stop the run.
Particle order is NOT regular in either run: with the cubic kernel at h/dx = 1.3 the
minimum pair distance falls to 0.002 dx (energy) and 0.003 dx (Tait) — pairing, even where
p > 0 everywhere (energy EOS). With kernel = "wendland" the energy run keeps >= 0.80 dx.
"""

import numpy as np
import pytest

from stability_helpers import FLOW_WITH_HEAT, assert_finite_snapshot, fluid_of

pytestmark = pytest.mark.stability

STEPS = 3000


@pytest.mark.parametrize(
    "scene, density_bound, speed_bound",
    [
        ("gamma7-energy.toml", 0.2, 0.05),
        ("gamma7-tait.toml", 0.1, 0.05),
    ],
)
def test_gamma7_small_sound_speed_stays_bounded(run_scene, scene, density_bound, speed_bound):
    run = run_scene(scene)
    assert run.blowup is None, f"unexpected blow-up: {run.blowup}"
    assert run.sim.steps_run == STEPS
    run.assert_pipeline(FLOW_WITH_HEAT)
    snaps = run.snapshots()
    assert len(snaps) >= 10
    worst_density = worst_speed = 0.0
    for fields, attrs in snaps:
        assert_finite_snapshot(fields, attrs)
        f = fluid_of(fields)
        worst_density = max(worst_density, float(np.max(np.abs(fields["rho"][f] / 1000.0 - 1.0))))
        worst_speed = max(worst_speed, float(np.max(np.hypot(fields["vx"][f], fields["vy"][f]))))
        # heat only diffuses here: the maximum principle holds with adiabatic walls
        assert fields["T"][f].min() >= 40.0 - 1e-9 and fields["T"][f].max() <= 80.0 + 1e-9
    assert worst_density < density_bound, f"max |rho/rho0 - 1| = {worst_density:.4f}"
    assert worst_speed < speed_bound, f"max speed {worst_speed:.3g} m/s"
    # closed tank: nothing is lost
    assert run.fluid("m").size == run.sim.counts["fluid"]
    assert np.sum(run.fluid("m")) == np.sum(run.initial["m"][run.initial["kind"] == 0])
