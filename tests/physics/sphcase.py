"""Helpers for the physics verification tests: load a test scene, run it in-process, read
the material particles. Runs go through psph.simulation.Simulation exactly as the CLI does."""

import math
import tomllib
from pathlib import Path

import numpy as np

from psph.parallel import Comm
from psph.particles import FLUID
from psph.scene import apply_overrides, validate
from psph.simulation import Simulation

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def scene(name, *overrides, eos=None):
    """Validated test scene tests/scenes/<name>.toml; `eos` replaces the whole [eos] table
    (switching law needs that: keys of another law are an error), then --set overrides."""
    with open(SCENES / f"{name}.toml", "rb") as f:
        raw = tomllib.load(f)
    if eos is not None:
        raw["eos"] = dict(eos)
    return validate(apply_overrides(raw, list(overrides)))


def simulation(sc, out_dir=None):
    return Simulation(sc, Comm(), out_dir=None if out_dir is None else str(out_dir))


def material(sim):
    """Owned material (kind 0) particles of a simulation, sorted by id: dict of arrays."""
    s = sim.state
    P, sl = s.P, s.owned()
    keep = P["kind"][sl] == FLUID
    order = np.argsort(P["id"][sl][keep])
    return {f: P[f][sl][keep][order] for f in ("id", "x", "y", "vx", "vy", "rho", "rho0", "p", "T", "U", "cp", "m")}


def diffusivity(sc):
    mat = sc["material"]
    return mat["kappa"] / (mat["rho0"] * mat["cp"])


def observed_order(err_coarse, err_fine):
    return math.log2(err_coarse / err_fine)
