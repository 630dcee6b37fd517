"""The solver's two Laplacians on the particles of a `cavity-3d` run (docs/CAVITY-3D.md, "Fourth part": what
the Ra = 1e4 ladder's fall below Tric et al. is not): known fields are put on the fluid of the run's last
snapshot (or of the scene's lattice), the set-up stages compute the rates with the run's walls, and each
rate is divided by its exact value.

* interior (every fluid particle 2h + dx from every face): T = 0.5 + 0.1 f and v = 1e-3 f along one axis for
  f = x^2, y^2, z^2 (exact Laplacian 2); the rate of the field less the rate of the uniform field;
* by row from the hot face (away from the other faces): T = 1 - x^2, which the held faces (1 and 0) admit,
  less T = 1 - x (whose exact rate is 0, printed too): the rate of x - x^2 with homogeneous held faces;
* by row from the floor: vx = 4e-3 y (1 - y), zero on the no-slip floor and ceiling (the viscous term is
  linear in v: the walls' velocities follow the fluid's).

    .venv/bin/python -m tests.physics.cavity_operators OUT       # the run's last snapshot
    .venv/bin/python -m tests.physics.cavity_operators OUT --lattice   # the same scene at t = 0
"""

import sys
import tomllib

import numpy as np

from psph.io.restart import load_restart
from psph.parallel import Comm
from psph.particles import FLUID
from psph.scene.schema import validate
from psph.simulation import Simulation


class OnParticles:
    """A Simulation on the run's particles whose fluid fields can be set and whose rates are read."""

    def __init__(self, out, lattice=False):
        point = load_restart(out)
        self.scene = validate(tomllib.loads(point.scene_toml))
        self.sim = Simulation(self.scene, Comm(), restart=None if lattice else point)
        s = self.sim.state
        self.sl = s.owned()
        self.fluid = s.P["kind"][self.sl] == FLUID
        self.r = tuple(s.P[c][self.sl].copy() for c in ("x", "y", "z"))
        self.saved = {k: s.P[k][self.sl].copy() for k in ("U", "vx", "vy", "vz")}
        p = self.scene["particles"]
        self.dx, self.h = p["dx"], p["dx"] * p["h_over_dx"]
        self.size = self.scene["domain"]["size"]
        self.mat = self.scene["material"]

    def rates(self, T, v=None):
        """dU/dt and a of the owned particles with T and v = {component: values} on the fluid."""
        s, sl, fl = self.sim.state, self.sl, self.fluid
        s.P["U"][sl] = np.where(fl, self.mat["cp"] * T, self.saved["U"])
        for c in ("vx", "vy", "vz"):
            s.P[c][sl] = np.where(fl, (v or {}).get(c, 0.0), self.saved[c])
        self.sim.pipeline.run(self.sim.pipeline.setup, s)
        return {k: s.P[k][sl].copy() for k in ("dUdt", "ax", "ay", "az", "rho")}

    def away(self, *axes):
        """Fluid at least 2h + dx from both faces along each axis given (0, 1, 2)."""
        far = 2 * self.h + self.dx
        keep = self.fluid.copy()
        for a in axes:
            keep &= (self.r[a] > far) & (self.r[a] < self.size[a] - far)
        return keep

    def rows(self, axis, count=4):
        """Masks of the rows 0 .. count-1 of fluid from the face at 0 along axis."""
        return [(self.r[axis] > k * self.dx) & (self.r[axis] < (k + 1) * self.dx) for k in range(count)]


def report(out, lattice=False):
    run = OnParticles(out, lattice)
    x, y, z = run.r
    kappa, mu = run.mat["kappa"], run.mat["mu"]
    uniform = run.rates(0.5 + 0 * x)
    inner = run.away(0, 1, 2)
    print(f"{out} ({'lattice' if lattice else 'last snapshot'}): {inner.sum()} interior fluid particles")
    for name, f in (("x^2", x * x), ("y^2", y * y), ("z^2", z * z)):
        r = run.rates(0.5 + 0.1 * f)
        ratio = ((r["dUdt"] - uniform["dUdt"]) * r["rho"] / (kappa * 0.2))[inner]
        print(f"  conduction, T = 0.5 + 0.1 {name}: rate / exact mean {ratio.mean():.4f}, scatter {ratio.std():.3f}")
    for comp, f, name in (("vx", y * y, "y^2"), ("vx", z * z, "z^2"), ("vy", x * x, "x^2")):
        r = run.rates(0.5 + 0 * x, {comp: 1e-3 * f})
        a = "a" + comp[1:]
        ratio = ((r[a] - uniform[a]) * r["rho"] / (mu * 2e-3))[inner]
        print(f"  viscous, {comp} = 1e-3 {name}: rate / exact mean {ratio.mean():.4f}, scatter {ratio.std():.3f}")
    linear = run.rates(1.0 - x)
    curved = run.rates(1.0 - x * x)
    beside = run.away(1, 2)
    for k, row in enumerate(run.rows(0)):
        row &= beside
        ratio = ((curved["dUdt"] - linear["dUdt"]) * curved["rho"] / (-2.0 * kappa))[row]
        flat = (linear["dUdt"] * linear["rho"] / kappa)[row]
        print(
            f"  conduction, row {k} from the hot face: T = 1 - x^2 rate / exact {ratio.mean():.4f}; "
            f"T = 1 - x rate {flat.mean():+.4f} (exact 0)"
        )
    shear = run.rates(0.5 + 0 * x, {"vx": 4e-3 * y * (1.0 - y)})
    beside = run.away(0, 2)
    for k, row in enumerate(run.rows(1)):
        row &= beside
        ratio = ((shear["ax"] - uniform["ax"]) * shear["rho"] / (-8e-3 * mu))[row]
        print(f"  viscous, row {k} from the floor: vx = 4e-3 y (1 - y) rate / exact {ratio.mean():.4f}")


if __name__ == "__main__":
    report(sys.argv[1], lattice="--lattice" in sys.argv[2:])
