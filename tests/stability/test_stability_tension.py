"""Stability case 5: negative pressure and the tensile instability (scenes/tension-tank.toml).

A full closed tank settles under gravity (Morris EOS, c0 = 2 m/s, g = 1 m/s^2): the top
half expands into tension (static p_top = p_b - 100 Pa). Measured over 2000 steps
(400 fluid particles, Wendland kernel):
  p_background = 0:   pressure down to -440 Pa, the lattice clumps within ~370 steps,
                      min pair distance 0.066 dx, |rho/rho0 - 1| up to 0.13, speeds ~0.5 m/s.
  p_background = 300: pressure stays >= 108 Pa > 0, min pair distance >= 0.85 dx, speeds
                      ~0.06 m/s.
The other cures (delta-SPH density diffusion, particle shifting) are not scene options
yet; they get their tests when they exist.
"""

import numpy as np
import pytest

from stability_helpers import ISOTHERMAL_FLOW, assert_finite_snapshot, fluid_of, min_pair_distance

pytestmark = pytest.mark.stability

STEPS = 2000
SCENE = "tension-tank.toml"


def pair_distances(run):
    """(min pair distance / dx, min p, max |rho/rho0 - 1|) over fluid at every snapshot."""
    dx = run.sim.layout.dx
    out = []
    for fields, attrs in run.snapshots():
        assert_finite_snapshot(fields, attrs)
        f = fluid_of(fields)
        out.append(
            (
                min_pair_distance(fields["x"][f], fields["y"][f]) / dx,
                float(fields["p"][f].min()),
                float(np.abs(fields["rho"][f] / 1000.0 - 1.0).max()),
            )
        )
    return np.array(out)


def test_plain_scheme_under_tension_clumps(run_scene):
    run = run_scene(SCENE, [f"time.max_steps={STEPS}"])  # p_background = 0
    assert run.blowup is None and run.sim.steps_run == STEPS
    run.assert_pipeline(ISOTHERMAL_FLOW)
    d = pair_distances(run)
    assert d[:, 1].min() < -100.0, "the premise: the top of the tank is in tension"
    assert d[:, 0].min() < 0.5, f"no clumping: min pair distance {d[:, 0].min():.3f} dx"


def test_background_pressure_keeps_the_lattice_regular(run_scene):
    run = run_scene(SCENE, ["eos.p_background=300.0", f"time.max_steps={STEPS}"])
    assert run.blowup is None and run.sim.steps_run == STEPS
    run.assert_pipeline(ISOTHERMAL_FLOW)
    d = pair_distances(run)
    assert d[:, 1].min() > 0.0, "background pressure should exceed the largest tension"
    assert d[:, 0].min() > 0.75, f"clumped: min pair distance {d[:, 0].min():.3f} dx"
    # hydrostatic +-2.5 % and the undamped settling oscillation doubling it (measured 0.05)
    assert d[:, 2].max() < 0.08
