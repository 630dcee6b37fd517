"""Two cures for a particle lattice that behaves like an elastic solid instead of a fluid.

1. Settling (scene key initial.settle_time): the layout is a uniform lattice at rho0, far from
   hydrostatic balance when the weight rho0 g H is a sizable fraction of the pressure (heated box:
   rho0 g H / p ~ 0.33). Released, the column rings in an almost undamped vertical oscillation
   (rms speed ~2.5e-3 m/s, larger than the buoyant flow). Before t = 0, with heat off, the
   velocities are damped, v *= exp(-dt / tau), until the fluid rests at its hydrostatic density.

2. Hydrostatic reference pressure (scene key physics.hydrostatic_reference): under a uniform
   pressure p a summation-density lattice has a shear stiffness of order p. The pair sum of
   (p_i/n_i^2 + p_j/n_j^2) grad W is zero for uniform p only on a perfect lattice; displace it
   and the error pushes the particles back. With the energy EOS p ~ 3 Pa while buoyancy stresses
   are ~0.05 Pa, so the lattice locks and hot fluid cannot rise. So the momentum pair sum sees
   p - p_h, with p_h = p_c + rho_ref g.(r - r_c) (p_c the EOS pressure at rho_ref and the initial
   temperature, r_c the domain centre), and the gradient of p_h, which is exactly rho_ref g,
   is put back per particle as an acceleration -(rho_ref / rho_i) g. In the continuum nothing
   changes (a = -grad(p - p_h)/rho - rho_ref g/rho + g = -grad p/rho + g); on the lattice the
   stiffness now scales with p - p_h (~dynamic and thermal pressures) instead of p.
All kernels are per particle (owned range only), so they split over ranks bit for bit.
"""

from psph.particles import FLUID
from psph.sph.vectors import at, dot, put, scaled, sub, vector_kernel


@vector_kernel
def damp_velocity(i0, i1, kind, factor, v):
    """v *= factor on owned fluid particles (settling)."""
    for i in range(i0, i1):
        if kind[i] == FLUID:
            put(v, i, scaled(factor, at(v, i)))


@vector_kernel
def shift_pressure(i0, i1, sign, p_c, rho_ref, gravity, centre, r, p):
    """p += sign * p_h(r) on all owned particles (material and boundary): sign -1 before the
    momentum pass, +1 after it (snapshots and the wall condition see the absolute pressure)."""
    for i in range(i0, i1):
        p[i] += sign * (p_c + rho_ref * dot(gravity, sub(at(r, i), centre)))


@vector_kernel
def restore_hydrostatic_gradient(i0, i1, kind, rho_ref, gravity, rho, a):
    """a_i += -(rho_ref / rho_i) g on owned fluid: the exact -grad(p_h)/rho the pair sum no longer has."""
    for i in range(i0, i1):
        if kind[i] == FLUID:
            f = rho_ref / rho[i]
            put(a, i, sub(at(a, i), scaled(f, gravity)))
