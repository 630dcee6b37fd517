"""Stability case 2: the constant of the conduction time-step limit (paper eq. 4),
dt = C rho cp h^2 / kappa, on the paper's solid (scenes/conduction-dt.toml, 20 x 20, motion off).

Where the instability starts: with motion off the leapfrog kicks make the internal energy
at the rate-evaluation points a forward-Euler sequence, V_{n+1} = V_n + dt R(V_n), so it is
stable while dt * lambda_max <= 2, lambda_max being the largest eigenvalue of the SPH
conduction operator (eq. 2). For the cubic kernel at h/dx = 1.3 that is the lattice
checkerboard mode, and C_crit = 2 / (lambda_max rho cp h^2 / kappa) = 0.3530 (eigenvalues
of this scene's matrix; 0.3529 for the infinite lattice). Runs agree: C = 0.353 is stable
for 10 000 steps, C = 0.354 grows the checkerboard by 1.003x per step (and C = 0.36 is
stopped by the temperature-range blow-up check after ~235 steps). The paper's 0.5 is past
it (blow-up at step 7); the default 0.25 has a margin of 1.41.
"""

import numpy as np
import pytest

from psph import cli
from psph.io.snapshots import list_steps
from stability_helpers import (
    CONDUCTION_ONLY,
    SCENES,
    assert_finite_snapshot,
    checkerboard_amplitude,
    fluid_of,
    roughness,
)

pytestmark = pytest.mark.stability

SCENE = "conduction-dt.toml"
T_LOW, T_HIGH = 40.0, 80.0
T_MEAN = 40.0 + 40.0 * 64 / 400  # 8 x 8 hot particles of 400: the equilibrium temperature
C_CRIT = 0.353  # measured (see module docstring), 0.353 < C_crit < 0.354


def test_quarter_constant_is_stable_for_10000_steps(run_scene):
    run = run_scene(SCENE)  # time.conduction = 0.25 (default), max_steps = 10 000
    assert run.blowup is None
    run.assert_pipeline(CONDUCTION_ONLY)
    assert run.sim.steps_run == 10000
    dx = run.sim.layout.dx
    energy = run.diagnostics()["internal_energy"]
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-10
    snaps = run.snapshots()
    assert len(snaps) >= 10
    for fields, attrs in snaps:
        assert_finite_snapshot(fields, attrs)
        f = fluid_of(fields)
        x, y, T = fields["x"][f], fields["y"][f], fields["T"][f]
        assert T.min() >= T_LOW - 1e-9 and T.max() <= T_HIGH + 1e-9, f"Step#{attrs['index']}"
        # the initial hot square has no checkerboard component; a stable step never makes one
        assert checkerboard_amplitude(x, y, T, dx) < 1e-9, f"checkerboard grows in Step#{attrs['index']}"
    # after ~100 diffusion times the plate is uniform at the mean temperature, smooth to round-off
    fields, _ = snaps[-1]
    f = fluid_of(fields)
    assert roughness(fields["x"][f], fields["y"][f], fields["T"][f], dx) < 1e-9
    assert np.allclose(fields["T"][f], T_MEAN, rtol=0, atol=1e-9)


@pytest.mark.parametrize("constant, stable", [(0.35, True), (0.36, False)])
def test_stability_threshold_of_the_constant(run_scene, constant, stable):
    """Pins the measured threshold 0.353 < C_crit < 0.354 between 0.35 and 0.36."""
    steps = 6000 if stable else 3000
    run = run_scene(SCENE, [f"time.conduction={constant}", f"time.max_steps={steps}"], out=False)
    T = run.fluid("T")
    x, y = run.fluid("x"), run.fluid("y")
    if stable:
        assert run.blowup is None and run.sim.steps_run == steps
        assert T.min() >= T_LOW - 1e-9 and T.max() <= T_HIGH + 1e-9
        assert checkerboard_amplitude(x, y, T, run.sim.layout.dx) < 1e-9
    else:
        # growth |1 - 2 C / C_crit| = 1.04 per step: the checkerboard leaves the temperature
        # band within a few hundred steps (blow-up); without that check it is > 1e30 C by 3000
        if run.blowup is None:
            assert np.max(np.abs(T - T_MEAN)) > 1e3
            assert checkerboard_amplitude(x, y, T, run.sim.layout.dx) > 1e3
        else:
            assert "blow-up at step" in str(run.blowup)


@pytest.mark.parametrize("constant", [0.5, 2.0])
def test_constant_past_the_limit_blows_up_cleanly(run_scene, constant):
    """The paper's 0.5 and 2.0 (growth 1.8x and 7x per step): the run must stop with the
    blow-up message within a few steps (the temperature-range check catches the first
    overshoot), with a snapshot after every step and none holding a NaN or inf."""
    limit = run_scene(SCENE, ["time.max_steps=1"], out=False).sim.state.limits["conduction"]
    dt = constant / 0.25 * limit
    run = run_scene(SCENE, [f"time.conduction={constant}", f"time.output_interval={dt!r}"])
    assert run.blowup is not None, f"ran to the end with a conduction constant {constant / C_CRIT:.2g}x past stability"
    message = str(run.blowup)
    assert "blow-up at step" in message and "snapshots.h5" in message
    assert run.blowup.step <= 50  # measured: step 7 (C = 0.5), step 1 (C = 2.0)
    complete = [idx for idx, _t, _s, ok in list_steps(run.h5) if ok]
    assert complete == list(range(run.blowup.step)), "one snapshot per good step, none after the bad one"
    assert f"last good snapshot Step#{complete[-1]} " in message
    for fields, attrs in run.snapshots():
        assert_finite_snapshot(fields, attrs)
    log = run.run_log()
    assert log["status"] == "blow-up" and log["message"] == message


def test_fixed_dt_ten_times_the_limit_is_refused_by_check(run_scene, capsys):
    limit = run_scene(SCENE, ["time.max_steps=1"], out=False).sim.state.limits["conduction"]
    path = str(SCENES / SCENE)
    capsys.readouterr()
    rc = cli.main(["check", path, "--set", f"time.dt={10 * limit!r}"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "psph: error: time.dt:" in err and "conduction limit" in err
    assert "Traceback" not in err
    # the same dt just under the limit is accepted
    rc = cli.main(["check", path, "--set", f"time.dt={0.99 * limit!r}"])
    assert rc == 0
