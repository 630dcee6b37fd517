"""A symmetry (free-slip) wall halves a symmetric problem: plane Poiseuille flow in the lower half of the
channel with walls.top.type = "symmetry" on the centre line gives the full channel's lower half."""

import numpy as np

from psph.particles import FLUID, SLIP_Y
from psph.scene import load_scene
from sphcase import material, simulation

END = "time.end=0.3"  # most of the way to the steady profile (time scale H^2 / nu = 1 s)


def run(*overrides):
    sim = simulation(load_scene("poiseuille", [END, "time.output_interval=0.3", *overrides]))
    sim.run()
    return material(sim)


def test_symmetry_wall_on_the_centre_line_gives_the_full_channel():
    full = run()
    H = 1.0e-3
    half = run(f"domain.size=[1.0e-3, {H / 2!r}]", 'walls.top.type="symmetry"')
    no_slip = run(f"domain.size=[1.0e-3, {H / 2!r}]")  # the same half with a no-slip top: a different flow
    below = full["y"] < H / 2
    # the lower half of the full channel against the half channel, particle by particle in (row, x) order
    # (the flow is along x: each particle keeps its row)
    row = lambda y: np.round(y / 5.0e-5).astype(np.int64)  # noqa: E731 (dx of the scene)
    order_full = np.lexsort((full["x"][below], row(full["y"][below])))
    order_half = np.lexsort((half["x"], row(half["y"])))
    assert len(order_half) == np.count_nonzero(below)
    u_full = full["vx"][below][order_full]
    u_half = half["vx"][order_half]
    y_full = full["y"][below][order_full]
    y_half = half["y"][order_half]
    np.testing.assert_allclose(y_half, y_full, rtol=0, atol=1e-8)  # dx = 5e-5: the same rows
    u_max = u_full.max()
    assert u_max > 0
    assert np.max(np.abs(u_half - u_full)) < 0.01 * u_max
    # measured: 0.33 % of u_max apart, where a no-slip wall on the centre line gives 27 % of u_max at most
    assert np.max(np.abs(half["vy"])) < 5e-3 * u_max
    assert no_slip["vx"].max() < 0.5 * u_max


def test_symmetry_wall_particles_are_free_slip_walls():
    sim = simulation(load_scene("poiseuille", ["time.end=1e-6", 'walls.top.type="symmetry"']))
    kinds = set(np.unique(sim.state.P["kind"][sim.state.owned()]).tolist())
    assert kinds == {FLUID, 1, SLIP_Y}
