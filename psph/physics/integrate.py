"""Leapfrog (kick-drift-kick) updates and the end-of-step sanity check, on owned particles."""

import numpy as np
from numba import njit

from psph.particles import FLUID
from psph.physics.fields import Fields

# Blow-up causes reported by check_state (0 = all good).
CAUSES = {
    1: "non-finite position or velocity",
    2: "non-finite internal energy",
    3: "particle left the domain",
    4: "density outside the allowed band (checks.density_band)",
    5: "temperature far outside the range of the initial and boundary temperatures "
    "(heat has no source here, so this is an unstable step: lower time.conduction)",
}


@njit(cache=True)
def kick_velocity(i0, i1, kind, dt_half, vx, vy, ax, ay):
    for i in range(i0, i1):
        if kind[i] == FLUID:
            vx[i] += dt_half * ax[i]
            vy[i] += dt_half * ay[i]


@njit(cache=True)
def kick_energy(i0, i1, kind, dt_half, U, dUdt):
    for i in range(i0, i1):
        if kind[i] == FLUID:
            U[i] += dt_half * dUdt[i]


@njit(cache=True)
def kick_number_density(i0, i1, kind, dt_half, n, dndt):
    """particles.density = "continuity": n integrated like U (boundary n comes from the wall condition)."""
    for i in range(i0, i1):
        if kind[i] == FLUID:
            n[i] += dt_half * dndt[i]


@njit(cache=True)
def drift(i0, i1, kind, dt, x, y, vx, vy):
    for i in range(i0, i1):
        if kind[i] == FLUID:
            x[i] += dt * vx[i]
            y[i] += dt * vy[i]


CHECKED = Fields(order=("kind", "id", "x", "y", "vx", "vy", "U", "T", "rho", "rho0"))


@njit(cache=True)
def check_state(i0, i1, limits, fields):
    """Return (cause, particle id) of the first bad owned fluid particle, (0, -1) if none.

    limits = (box, band, check_density, T_band); fields: the arrays of CHECKED.
    T_band is the range of the initial and boundary temperatures widened by its own width:
    conduction obeys a maximum principle, so leaving it can only mean an unstable step.
    """
    box, band, check_density, T_band = limits
    kind, id, x, y, vx, vy, U, T, rho, rho0 = fields
    x0, y0, x1, y1 = box
    lo, hi = band
    T_lo, T_hi = T_band
    for i in range(i0, i1):
        if kind[i] != FLUID:
            continue
        if not (np.isfinite(x[i]) and np.isfinite(y[i]) and np.isfinite(vx[i]) and np.isfinite(vy[i])):
            return 1, id[i]
        if not np.isfinite(U[i]):
            return 2, id[i]
        if not (T[i] >= T_lo and T[i] <= T_hi):
            return 5, id[i]
        if x[i] < x0 or x[i] > x1 or y[i] < y0 or y[i] > y1:
            return 3, id[i]
        if check_density:
            ratio = rho[i] / rho0[i]
            if not (ratio >= lo and ratio <= hi):
                return 4, id[i]
    return 0, -1
