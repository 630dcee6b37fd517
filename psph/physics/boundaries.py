"""Wall and body particles: several layers of fixed boundary particles.

Pressure and velocity of a boundary particle are extrapolated from the fluid around it
(Adami, Hu & Adams 2012), which gives no penetration with a hydrostatic balance under
gravity and no-slip for viscosity:
    p_w = (sum_f p_f W_wf + g . sum_f rho_f (r_w - r_f) W_wf) / sum_f W_wf
    v_w = - sum_f v_f W_wf / sum_f W_wf            (static wall, no slip)
    (a symmetry wall, walls.<side>.type = "symmetry", reverses only the component normal to it:
    free slip, so the wall is a mirror plane of the flow)
and its number density follows from the EOS inverse, n_w = rho(p_w, T_w) / m_w.
Next to a free surface (psph.physics.free_surface) p_w is floored at the surface pressure, 0:
fluid pulling away from a wall would otherwise see a negative wall pressure that holds it there
(the correction of Hughes & Graham 2010 that PySPH's dam break uses: wall density never below rho0).
Thermally, a fixed-temperature boundary simply keeps its T (its U is never integrated);
an adiabatic one has kappa = 0, so the harmonic-mean conductivity of every pair with it is 0.

The pressure condition repels fluid only as long as a wall particle is at a distance where
the kernel gradient is large: a fluid particle that has slipped between wall particles (the
compressed bottom of a strongly stratified fluid is denser than the wall lattice) sits in
uniform pressure and feels no push back. So walls and bodies are also kinematically
impermeable: reflect_at_walls mirrors a fluid particle that drifted through a wall face or into
a body back across it and removes its normal velocity (a no-penetration contact: the wall takes
the normal momentum). Reversing it instead (specular) keeps kicking the particle back into the
compressed rows: in the coarse heated box that doubled the peak density error (0.27 against
0.15 at 500 s).
"""

import math

from numba import njit

from psph.particles import FLUID, SLIP_X, SLIP_Y
from psph.physics.fields import Fields
from psph.physics.eos import density_of
from psph.sph.kernels import kernel_w
from psph.sph.pairs import pair_loop, pair_term


# wall condition, gathered from the fluid around each boundary particle;
# data = (law, par, gravity, kind, vx, vy, m, n, rho, rho0, T, p, wall_vx, wall_vy, p_floor)
@pair_term
def _is_boundary(i, data):
    return data[3][i] != FLUID


@pair_term
def _is_fluid(j, data):
    return data[3][j] == FLUID


@pair_term
def _wall_start(i, owned, kp, data):
    return 0.0, 0.0, 0.0, 0.0, 0.0


@pair_term
def _wall_pair(acc, li, j, d, r2, kp, data):
    kernel, h, sigma, support2, inv_h = kp
    law, par, gravity, kind, vx, vy, m, n, rho, rho0, T, p, wall_vx, wall_vy, p_floor = data
    sw, sp, sv_x, sv_y, sT = acc
    w = kernel_w(kernel, (r2**0.5) * inv_h, sigma)
    return (
        sw + w,
        sp + (p[j] + rho[j] * (gravity[0] * d[0] + gravity[1] * d[1])) * w,
        sv_x + vx[j] * w,
        sv_y + vy[j] * w,
        sT + T[j] * w,
    )


@pair_term
def _wall_finish(i, acc, data):
    law, par, gravity, kind, vx, vy, m, n, rho, rho0, T, p, wall_vx, wall_vy, p_floor = data
    sw, sp, sv_x, sv_y, sT = acc
    if sw > 0.0:
        p[i] = sp / sw
        if p[i] < p_floor:
            p[i] = p_floor
        wall_vx[i] = -sv_x / sw if kind[i] != SLIP_Y else sv_x / sw  # a symmetry wall keeps the
        wall_vy[i] = -sv_y / sw if kind[i] != SLIP_X else sv_y / sw  # tangential component
        rho[i] = density_of(law, par, p[i], rho0[i], sT / sw)
    else:
        p[i] = 0.0
        wall_vx[i] = 0.0
        wall_vy[i] = 0.0
        rho[i] = rho0[i]
    n[i] = rho[i] / m[i]
    return 0.0


_wall_condition = pair_loop(
    "gather",
    "wall_pressure",
    __file__,
    ACTIVE=_is_boundary,
    ACCEPTS=_is_fluid,
    START=_wall_start,
    PAIR=_wall_pair,
    FINISH=_wall_finish,
)


WALL_CONDITION = Fields(
    order=("kind", "x", "y", "vx", "vy", "m", "n", "rho", "rho0", "T", "p", "wall_vx", "wall_vy"),
    writes=("p", "rho", "n", "wall_vx", "wall_vy"),
    halo=("p", "rho", "vx", "vy", "T"),
)


@njit(cache=True)
def wall_pressure(i0, i1, nb, kp, law, par, gravity, fields, p_floor=-math.inf):
    """Boundary p, n, rho and no-slip velocity on owned boundary particles (reads fluid only);
    p never below p_floor (0 next to a free surface, -inf in a closed box); fields: the arrays of
    WALL_CONDITION."""
    kind, x, y, vx, vy, m, n, rho, rho0, T, p, wall_vx, wall_vy = fields
    data = (law, par, gravity, kind, vx, vy, m, n, rho, rho0, T, p, wall_vx, wall_vy, p_floor)
    _wall_condition(i0, i1, nb, kp, (x, y), data)


@njit(cache=True)
def _mirrored(c, lo, hi):
    """c mirrored back into [lo, hi] across the face it crossed, and whether it had crossed one."""
    if c < lo:
        return 2.0 * lo - c, True
    if c > hi:
        return 2.0 * hi - c, True
    return c, False


@njit(cache=True)
def reflect_at_walls(i0, i1, kind, faces, bodies, x, y, vx, vy):
    """Owned fluid particles beyond a closed wall face or inside a body are mirrored back
    across it, their velocity normal to it set to 0.

    faces = (x_lo, x_hi, y_lo, y_hi): the material region's closed sides (+-inf where open);
    bodies: (k, 3) array of circles (cx, cy, R). Returns how many particles were reflected.
    """
    x_lo, x_hi, y_lo, y_hi = faces
    count = 0
    for i in range(i0, i1):
        if kind[i] != FLUID:
            continue
        x[i], hit_x = _mirrored(x[i], x_lo, x_hi)
        if hit_x:
            vx[i] = 0.0
        y[i], hit_y = _mirrored(y[i], y_lo, y_hi)
        if hit_y:
            vy[i] = 0.0
        hit = hit_x or hit_y
        for b in range(bodies.shape[0]):
            cx, cy, R = bodies[b, 0], bodies[b, 1], bodies[b, 2]
            dx = x[i] - cx
            dy = y[i] - cy
            r = math.sqrt(dx * dx + dy * dy)
            if r < R and r > 0.0:
                nx = dx / r
                ny = dy / r
                x[i] = cx + (2.0 * R - r) * nx
                y[i] = cy + (2.0 * R - r) * ny
                vn = vx[i] * nx + vy[i] * ny
                if vn < 0.0:
                    vx[i] -= vn * nx
                    vy[i] -= vn * ny
                hit = True
        if hit:
            count += 1
    return count
