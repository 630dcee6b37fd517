"""Stability case: a strongly stratified, very compressible fluid against a wall.

The paper's heated box with gamma = 1 (coarse, dx = 0.05 m): gravity compresses the bottom
rows (rho0 g H / p ~ 0.3) until the fluid lattice is denser than the wall lattice and a fluid
particle slips between wall particles, where the uniform pressure no longer pushes it back.
With the wall pressure condition alone (walls.reflect = false) it leaves the box and the run
stops with the blow-up message (measured: t = 104.7 s); with impermeable walls (the default)
the run reaches 200 s with every particle inside, the mass exact and the density bounded
(measured: rho/rho0 in [0.66, 1.61]; 13 868 reflections, the bottom rows keep pressing on the face).
"""

import numpy as np
import pytest

from psph.physics.integrate import CAUSES
from stability_helpers import FLOW_WITH_HEAT

pytestmark = pytest.mark.stability

BOX = ["eos.gamma=1", "particles.dx=0.05", "time.end=200.0", "time.output_interval=20.0"]
LEFT_THE_DOMAIN = CAUSES[3]


def test_pressure_walls_alone_let_the_compressed_fluid_out(run_scene):
    run = run_scene("heated-box", BOX + ["walls.reflect=false"])
    assert run.blowup is not None, "expected the gamma = 1 box to push a particle through the wall"
    assert run.blowup.cause == LEFT_THE_DOMAIN and "last good snapshot" in str(run.blowup)
    assert "wall_reflection" not in run.sim.pipeline.names()


def test_impermeable_walls_keep_it_inside_to_the_end(run_scene):
    run = run_scene("heated-box", BOX)
    assert run.blowup is None, f"unexpected blow-up: {run.blowup}"
    assert run.sim.state.t == 200.0
    pipeline = run.sim.pipeline.names()
    assert pipeline[:3] == FLOW_WITH_HEAT[:3] and "hydrostatic_reference" in pipeline
    assert run.run_log()["wall_reflections"] > 0  # the reflection did the work
    Lx, Ly = run.sim.layout.extent
    x, y = run.fluid("x"), run.fluid("y")
    assert len(x) == len(run.initial["x"][run.initial["kind"] == 0])
    assert x.min() >= 0 and x.max() <= Lx and y.min() >= 0 and y.max() <= Ly
    assert np.sum(run.fluid("m")) == np.sum(run.initial["m"][run.initial["kind"] == 0])
    ratio = run.fluid("rho") / run.fluid("rho0")
    assert np.all(np.isfinite(ratio)) and ratio.max() < 2.0 and ratio.min() > 0.5


def test_reflection_mirrors_through_faces_and_out_of_bodies():
    from psph.physics.boundaries import reflect_at_walls

    kind = np.array([0, 0, 0, 0, 0, 1], np.int32)
    x = np.array([-0.1, 1.2, 0.5, 0.5, 0.65, -0.3])
    y = np.array([0.5, 0.5, -0.05, 0.5, 0.5, 0.5])
    vx = np.array([-1.0, 2.0, 0.3, 0.0, -1.0, -1.0])
    vy = np.array([0.5, 0.0, -1.0, 0.1, 0.0, 0.0])
    bodies = np.array([[0.5, 0.5, 0.2]])
    n = reflect_at_walls(0, 6, kind, (0.0, 1.0, 0.0, np.inf), bodies, x, y, vx, vy)
    assert n == 4  # the particle at the body's centre is left alone
    assert (x[0], vx[0], vy[0]) == (0.1, 0.0, 0.5)  # through the left face: mirrored, v_n = 0
    assert x[1] == pytest.approx(0.8) and vx[1] == 0.0
    assert (y[2], vy[2], vx[2]) == (0.05, 0.0, 0.3)
    assert x[4] == pytest.approx(0.75) and vx[4] == 0.0  # inside the body: out to 2R - r, radial v removed
    assert (x[5], vx[5]) == (-0.3, -1.0)  # boundary particles never move
