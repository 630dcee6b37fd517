"""Helpers for the stability tests: run a scene in-process, read back what it wrote.
(A uniquely named module rather than conftest.py, so `import` cannot pick up another
directory's conftest.)"""

import json
from pathlib import Path

import numpy as np

from psph.errors import BlowUp
from psph.io.diagnostics import read_diagnostics
from psph.io.snapshots import list_steps, read_snapshot
from psph.parallel import Comm
from psph.particles import FLUID
from psph.scene import load_scene
from psph.simulation import Simulation

SCENES = Path(__file__).parent / "scenes"

# Step pipelines (psph.pipeline.build_pipeline) of the two kinds of scene used here.
CONDUCTION_ONLY = ["kick", "temperature", "wall_temperature", "conduction", "kick", "timestep"]
FLOW_WITH_HEAT = [
    "kick",
    "drift",
    "wall_reflection",
    "neighbours",
    "density",
    "temperature",
    "eos",
    "wall_pressure",
    "wall_temperature",
    "momentum+conduction",
    "kick",
    "timestep",
]
ISOTHERMAL_FLOW = [
    "kick",
    "drift",
    "wall_reflection",
    "neighbours",
    "density",
    "eos",
    "wall_pressure",
    "momentum",
    "kick",
    "timestep",
]
SNAPSHOT_FLOATS = ("x", "y", "vx", "vy", "rho", "p", "T", "U", "m")


class Run:
    """One in-process run: the Simulation, its output directory and the BlowUp, if any."""

    def __init__(self, scene, overrides=(), out_dir=None):
        path = SCENES / scene if (SCENES / scene).is_file() else scene  # else a built-in name
        self.scene = load_scene(str(path), list(overrides))
        self.out = Path(out_dir) if out_dir is not None else None
        self.sim = Simulation(self.scene, Comm(), out_dir=str(out_dir) if out_dir is not None else None)
        self.initial = self.sim.state.P.take(self.sim.state.owned())
        self.blowup = None
        try:
            self.last_row = self.sim.run()
        except BlowUp as e:
            self.blowup = e

    # --- what the run wrote ------------------------------------------------------------
    @property
    def h5(self):
        return self.out / "snapshots.h5"

    def snapshots(self):
        """(fields, attrs) of every complete Step# group, in output order."""
        return [read_snapshot(self.h5, idx) for idx, _t, _s, complete in list_steps(self.h5) if complete]

    def diagnostics(self):
        return read_diagnostics(self.out / "diagnostics.csv")

    def run_log(self):
        with open(self.out / "run.json") as f:
            return json.load(f)

    # --- the final in-memory state ------------------------------------------------------
    def fluid(self, field):
        P, sl = self.sim.state.P, self.sim.state.owned()
        return P[field][sl][P["kind"][sl] == FLUID]

    def assert_pipeline(self, expected):
        """The step pipeline is exactly `expected`, and nothing else ever ran (run.json)."""
        assert self.sim.pipeline.names() == expected
        log = self.run_log()
        assert log["pipeline"] == expected
        # setup runs neighbours + density once even with motion off; halo_exchange is bookkeeping
        allowed = set(expected) | {"neighbours", "density", "halo_exchange"}
        assert set(log["kernels"]) <= allowed, f"unexpected kernels ran: {set(log['kernels']) - allowed}"


def fluid_of(fields):
    return fields["kind"] == FLUID


def assert_finite_snapshot(fields, attrs):
    for name in SNAPSHOT_FLOATS:
        assert np.all(np.isfinite(fields[name])), f"non-finite {name} in Step#{attrs['index']}"


def min_pair_distance(x, y):
    """Smallest distance between two distinct points (N is a few hundred: dense is fine)."""
    d2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
    np.fill_diagonal(d2, np.inf)
    return float(np.sqrt(d2.min()))


def lattice_indices(x, y, dx):
    """Column and row of particles that sit on the initial lattice ((i + 1/2) dx)."""
    i = np.rint(x / dx - 0.5).astype(np.int64)
    j = np.rint(y / dx - 0.5).astype(np.int64)
    assert np.allclose((i + 0.5) * dx, x, rtol=0, atol=1e-9 * dx)
    assert np.allclose((j + 0.5) * dx, y, rtol=0, atol=1e-9 * dx)
    return i, j


def checkerboard_amplitude(x, y, T, dx):
    """Projection of T onto the lattice checkerboard (-1)^(i+j): the mode an unstable
    explicit conduction step amplifies first."""
    i, j = lattice_indices(x, y, dx)
    sign = np.where((i + j) % 2 == 0, 1.0, -1.0)
    return abs(float(np.mean(sign * (T - T.mean()))))


def roughness(x, y, T, dx):
    """max_i |T_i - mean of its lattice neighbours (4-point, those that exist)|."""
    i, j = lattice_indices(x, y, dx)
    grid = np.full((i.max() + 3, j.max() + 3), np.nan)
    grid[i + 1, j + 1] = T
    nbrs = np.stack([grid[:-2, 1:-1], grid[2:, 1:-1], grid[1:-1, :-2], grid[1:-1, 2:]])
    mean = np.nanmean(nbrs, axis=0)
    return float(np.nanmax(np.abs(grid[1:-1, 1:-1] - mean)))
