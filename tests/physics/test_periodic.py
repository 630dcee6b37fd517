"""Periodic x (walls.left/right.type = "periodic"): halo images one period away, wrapping at the
seam, and the Poiseuille scene that needs them (psph.parallel.domain, psph.scene.layout)."""

from pathlib import Path

import numpy as np
import pytest

from psph.parallel import Comm
from psph.particles import FLUID, WALL
from psph.effects.density import Density
from psph.effects.neighbours import Neighbours
from psph.scene import load_scene
from psph.simulation import Simulation
from psph.sph.neighbours import Grid
from psph.studies.references import poiseuille_transient

L, NU = 1e-3, 1e-6  # the poiseuille scene's gap and kinematic viscosity


def fluid(sim, *fields):
    s = sim.state
    P, sl = s.P, s.owned()
    keep = P["kind"][sl] == FLUID
    order = np.argsort(P["id"][sl][keep])
    return {f: P[f][sl][keep][order] for f in ("id",) + fields}


def test_periodic_grid_columns_divide_the_period():
    for period, support in ((1e-3, 1.3e-4), (1.0, 0.3), (0.7, 0.7 / 3)):
        g = Grid(0.0, -0.1, period, 1.1, support, periodic_x=True)
        assert g.ncx * g.cell == pytest.approx(period, rel=1e-14) and g.cell >= support
        assert period / (g.ncx + 1) < support  # the most columns that stay >= the support
        assert g.x1 == period and g.period == period


def test_periodic_lattice_has_no_seam():
    """Every fluid particle of a row has the same number density, right next to the seam as in the
    middle: the images across the seam stand in exactly for the missing side walls. Shifting the
    whole lattice by 0.37 periods (so the seam cuts it elsewhere) changes no n beyond round-off."""
    sim = Simulation(load_scene("poiseuille"), Comm())
    before = fluid(sim, "x", "y", "n")
    for row in np.unique(np.round(before["y"] / 5e-5, 6)):
        n_row = before["n"][np.isclose(before["y"] / 5e-5, row)]
        assert np.ptp(n_row) <= 1e-13 * n_row.mean()
    after = shifted_lattice(sim, 0.37 * L, 0.0)
    assert after["x"].min() >= 0.0 and after["x"].max() < L
    np.testing.assert_allclose(after["n"], before["n"], rtol=1e-12)


def shifted_lattice(sim, sx, sy):
    """Every particle moved by (sx, sy), unwrapped (Neighbours must wrap them back), and n found again."""
    s = sim.state
    s.P["x"][s.i0 : s.i1] += sx
    s.P["y"][s.i0 : s.i1] += sy
    for stage in (Neighbours(), Density()):
        stage.run(s)
    return fluid(sim, "x", "y", "n")


def test_poiseuille_profile_from_rest_to_steady(tmp_path):
    """20 particles across the gap: within 0.7 % of the series solution's peak speed at every output
    from the start-up (t = 0.1 s, when the centre has 40 % of u0) to steady flow (t = 1 s)."""
    from psph.io import list_steps, read_snapshot

    sim = Simulation(load_scene("poiseuille"), Comm(), out_dir=str(tmp_path))
    sim.run()
    u0 = 2e-4 * L**2 / (8 * NU)
    h5 = str(tmp_path / "snapshots.h5")
    steps = list_steps(h5)
    assert len(steps) == 11
    for index, *_ in steps[1:]:
        snap, attrs = read_snapshot(h5, index)
        fl = snap["kind"] == FLUID
        exact = poiseuille_transient(snap["y"][fl], attrs["time"], L, 2e-4, NU)
        err = np.abs(snap["vx"][fl] - exact).max()
        assert err < 0.007 * u0, (attrs["time"], err / u0)
        assert np.abs(snap["vy"][fl]).max() < 3e-3 * u0  # weak compressibility: 0.11 % at 1 s


@pytest.mark.slow
def test_particles_cross_the_seam(tmp_path):
    """Ten times the body force (u0 = 2.5e-4 m/s, the fluid moves most of a period in 3 s): particles
    leave at x = Lx and come back at x = 0; the count, the mass and the x-independence of the flow
    (every row moves as one) survive, the profile still follows the series solution, and every
    particle has travelled the time integral of it (measured: within 1.6 % of the largest distance)."""
    F = 2e-3
    scene = load_scene(
        "poiseuille",
        [
            "particles.dx=1e-4",
            "eos.c0=2.5e-2",
            f"physics.gravity=[{F}, 0.0]",
            "time.end=3.0",
            "time.output_interval=3.0",
        ],
    )
    sim = Simulation(scene, Comm())
    start = fluid(sim, "x", "y", "m")
    sim.run()
    end = fluid(sim, "x", "y", "vx", "m")
    assert np.array_equal(start["id"], end["id"]) and np.array_equal(start["m"], end["m"])
    crossed = end["x"] < start["x"]
    assert crossed.sum() >= 20, crossed.sum()
    assert end["x"].min() >= 0.0 and end["x"].max() < L
    u0 = F * L**2 / (8 * NU)
    rows = np.round(end["y"] / 1e-4 - 0.5).astype(int)
    for row in np.unique(rows):
        assert np.ptp(end["vx"][rows == row]) < 1e-6 * u0
    exact = poiseuille_transient(end["y"], sim.state.t, L, F, NU)
    assert np.abs(end["vx"] - exact).max() < 0.03 * u0
    assert sim.wall_reflections() == 0
    # the particles travel with the flow: x(t) - x(0) = the time integral of the series velocity
    times = np.linspace(0.0, sim.state.t, 601)
    travelled = np.trapezoid([poiseuille_transient(end["y"], t, L, F, NU) for t in times], times, axis=0)
    assert travelled.max() < L  # less than one period: (x(t) - x(0)) mod L is the distance
    moved = np.mod(end["x"] - start["x"], L)
    assert np.abs(moved - travelled).max() < 0.03 * travelled.max(), np.abs(moved - travelled).max() / travelled.max()


# --------------------------------------------------------------------------- periodic y
CHANNEL_Y = str(Path(__file__).resolve().parents[1] / "scenes" / "channel-y.toml")
DOUBLY = ("walls.bottom.type=periodic", "walls.top.type=periodic")


def test_periodic_grid_rows_divide_both_periods():
    """With x and y periodic each axis gets its own whole cells; with one periodic axis the other takes
    that axis' (widened) cell size, so cells stay square as before."""
    g = Grid(0.0, 0.0, 1.0, 0.7, 0.13, periodic_x=True, periodic_y=True)
    assert g.ncx * g.cell == pytest.approx(1.0, rel=1e-14) and g.ncy * g.cell_y == pytest.approx(0.7, rel=1e-14)
    assert min(g.cell, g.cell_y) >= 0.13 and 0.7 / (g.ncy + 1) < 0.13
    assert (g.period, g.period_y) == (1.0, 0.7)
    only_y = Grid(-0.1, 0.0, 1.1, 1.0, 0.3, periodic_y=True)
    assert only_y.cell == only_y.cell_y == pytest.approx(1.0 / 3) and only_y.x1 == pytest.approx(-0.1 + 4 / 3)
    assert only_y.period == 0.0


def test_doubly_periodic_lattice_has_no_seam():
    """Both axes periodic: every fluid particle has the same number density (the rows across the y seam
    stand in for the missing bottom and top walls, the columns across x for the side walls), and shifting
    the lattice by (0.37, 0.61) periods (wrapped back by the next neighbour search) changes no n."""
    sim = Simulation(load_scene("poiseuille", list(DOUBLY)), Comm())
    before = fluid(sim, "x", "y", "n")
    assert len(before["id"]) == 400 and sim.layout.count(WALL) == 0  # no wall particles at all
    assert np.ptp(before["n"]) <= 1e-13 * before["n"].mean()
    after = shifted_lattice(sim, 0.37 * L, -0.61 * L)
    assert after["y"].min() >= 0.0 and after["y"].max() < L
    np.testing.assert_allclose(after["n"], before["n"], rtol=1e-12)


def test_channel_along_y_matches_the_series_and_the_x_channel(tmp_path):
    """The Poiseuille channel turned a quarter (plates at x = 0 and L, periodic along y, pushed along y):
    vy(x) follows the series solution as the x-periodic channel's vx(y) does, and the two runs agree
    particle for particle to round-off (the same operator, summed in another order)."""
    turned = Simulation(load_scene(CHANNEL_Y, ["time.end=0.3"]), Comm())
    turned.run()
    plain = Simulation(load_scene("poiseuille", ["time.end=0.3"]), Comm())
    plain.run()
    a, b = fluid(turned, "x", "y", "vx", "vy"), fluid(plain, "x", "y", "vx", "vy")
    u0 = 2e-4 * L**2 / (8 * NU)
    exact = poiseuille_transient(a["x"], turned.state.t, L, 2e-4, NU)
    assert np.abs(a["vy"] - exact).max() < 0.007 * u0
    assert np.abs(a["vx"]).max() < 3e-3 * u0
    # match the particles by position: the turned run's (x, y) is the plain run's (y, x)
    key_a = np.lexsort((np.floor(a["y"] / 5e-5), np.floor(a["x"] / 5e-5)))
    key_b = np.lexsort((np.floor(b["x"] / 5e-5), np.floor(b["y"] / 5e-5)))
    np.testing.assert_allclose(a["vy"][key_a], b["vx"][key_b], rtol=0, atol=1e-9 * u0)
    assert turned.wall_reflections() == 0
