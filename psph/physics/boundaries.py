"""Wall and body particles: several layers of fixed boundary particles.

Pressure and velocity of a boundary particle are extrapolated from the fluid around it
(Adami, Hu & Adams 2012), which gives no penetration with a hydrostatic balance under
gravity and no-slip for viscosity:
    p_w = (sum_f p_f W_wf + g . sum_f rho_f (r_w - r_f) W_wf) / sum_f W_wf
    v_w = - sum_f v_f W_wf / sum_f W_wf            (static wall, no slip)
and its number density follows from the EOS inverse, n_w = rho(p_w, T_w) / m_w.
Thermally, a fixed-temperature boundary simply keeps its T (its U is never integrated);
an adiabatic one has kappa = 0, so the harmonic-mean conductivity of every pair with it is 0.
"""
from numba import njit

from psph.physics.eos import density_of
from psph.sph.kernels import kernel_w
from psph.sph.neighbours import neighbour_segment


@njit(cache=True)
def wall_pressure(i0, i1, nb, kp, law, par, gravity, kind, x, y, vx, vy, m, n, rho, rho0, T, p,
                  wall_vx, wall_vy):
    """Boundary p, n, rho and no-slip velocity on owned boundary particles (reads fluid only)."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    gx, gy = gravity
    for i in range(i0, i1):
        if kind[i] == 0:
            continue
        sw = 0.0
        sp = 0.0
        sv_x = 0.0
        sv_y = 0.0
        sT = 0.0
        for s in range(3):
            a, b = neighbour_segment(nb, i, s)
            for j in range(a, b):
                if kind[j] != 0:
                    continue
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                r2 = dx * dx + dy * dy
                if r2 >= support2:
                    continue
                w = kernel_w(kernel, (r2 ** 0.5) * inv_h, sigma)
                sw += w
                sp += (p[j] + rho[j] * (gx * dx + gy * dy)) * w
                sv_x += vx[j] * w
                sv_y += vy[j] * w
                sT += T[j] * w
        if sw > 0.0:
            p[i] = sp / sw
            wall_vx[i] = -sv_x / sw
            wall_vy[i] = -sv_y / sw
            rho[i] = density_of(law, par, p[i], rho0[i], sT / sw)
        else:
            p[i] = 0.0
            wall_vx[i] = 0.0
            wall_vy[i] = 0.0
            rho[i] = rho0[i]
        n[i] = rho[i] / m[i]
