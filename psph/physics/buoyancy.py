"""The Boussinesq body force (scene key physics.boussinesq), the conventional alternative to
buoyancy from the equation of state (eos.law = "expansion").

In the Boussinesq approximation the density is rho0 everywhere except in the gravity term,
  rho0 dv/dt = -grad p + mu lap v + rho0 (1 - beta (T - T0)) g.
The uniform part rho0 g is balanced by a hydrostatic pressure. With
physics.boussinesq.hydrostatic = false (the default) it is absorbed into p, which is then the
pressure relative to hydrostatic: the fluid feels only the buoyancy -beta (T - T0) g per unit
mass, so the weakly compressible EOS is not compressed by the weight of the fluid and c0 only
has to cover the flow and buoyancy pressures. With hydrostatic = true the uniform gravity of
physics.gravity acts as well (the full Boussinesq force).

The stage runs after the rates pass and adds the buoyancy to the owned fluid accelerations.
"""

from psph.particles import FLUID
from psph.sph.vectors import add, at, put, scaled, vector_kernel


def parameters(scene) -> tuple | None:
    """(beta, T0, g) of the scene's Boussinesq force, or None when it has none."""
    b = scene["physics"].get("boussinesq")
    if not b or not b.get("beta") or not scene["physics"]["motion"]:
        return None
    return float(b["beta"]), float(b["T0"]), tuple(float(g) for g in scene["physics"]["gravity"])


def uniform_gravity(scene) -> tuple:
    """The uniform body force every fluid particle feels (and the wall condition balances):
    physics.gravity, or nothing when a Boussinesq force absorbs it into the pressure."""
    g = tuple(float(v) for v in scene["physics"]["gravity"])
    if parameters(scene) is not None and not scene["physics"]["boussinesq"].get("hydrostatic", False):
        return (0.0,) * len(g)
    return g


@vector_kernel
def boussinesq_acceleration(i0, i1, kind, beta, T0, gravity, T, a):
    """a_i += -beta (T_i - T0) g on owned fluid particles (after the rates pass set a_i)."""
    for i in range(i0, i1):
        if kind[i] == FLUID:
            f = -beta * (T[i] - T0)
            put(a, i, add(at(a, i), scaled(f, gravity)))
