"""Equations of state, side by side (paper eqs. 5-8).

  morris (5): p = c0^2 (rho - rho0) + p_b
  tait   (6): p = B ((rho/rho0)^gamma - 1) + p_b,  B = rho0 c0^2 / gamma
  energy (7): p = c0_sq T (rho/rho0)^gamma,  with T = U / cp (8)

A law is an integer id plus a parameter tuple (c0_sq, gamma, p_b, B), so one compiled kernel
serves all laws. Each law also gives the sound speed c = sqrt(dp/drho) for the CFL limit and
its inverse rho(p, T) for the wall boundary condition.
"""
import math

from numba import njit

MORRIS = 0
TAIT = 1
ENERGY = 2
LAWS = {"morris": MORRIS, "tait": TAIT, "energy": ENERGY}
USES_TEMPERATURE = {MORRIS: False, TAIT: False, ENERGY: True}


def law_parameters(eos: dict) -> tuple:
    """(law id, (c0_sq, gamma, p_background, B)) from the scene's eos section."""
    law = LAWS[eos["law"]]
    if law == ENERGY:
        return law, (float(eos["c0_sq"]), float(eos["gamma"]), 0.0, 0.0)
    c0_sq = float(eos["c0"]) ** 2
    gamma = float(eos.get("gamma", 1.0) or 1.0) if law == TAIT else 1.0
    return law, (c0_sq, gamma, float(eos.get("p_background", 0.0)), 0.0)


@njit(cache=True)
def state_of(law, par, rho, rho0, T):
    """(p, c): pressure and sound speed c = sqrt(dp/drho), sharing the one power evaluation."""
    c0_sq, gamma, p_b, _ = par
    if law == MORRIS:
        return c0_sq * (rho - rho0) + p_b, math.sqrt(c0_sq)
    ratio_pow = (rho / rho0) ** gamma
    if law == TAIT:
        return rho0 * c0_sq / gamma * (ratio_pow - 1.0) + p_b, math.sqrt(c0_sq * ratio_pow * rho0 / rho)
    p = c0_sq * T * ratio_pow
    return p, math.sqrt(gamma * abs(p) / rho)


@njit(cache=True)
def pressure_of(law, par, rho, rho0, T):
    return state_of(law, par, rho, rho0, T)[0]


@njit(cache=True)
def sound_speed_of(law, par, rho, rho0, T):
    return state_of(law, par, rho, rho0, T)[1]


@njit(cache=True)
def density_of(law, par, p, rho0, T):
    """Inverse of pressure_of: the density a boundary particle needs to exert pressure p."""
    c0_sq, gamma, p_b, _ = par
    if law == MORRIS:
        return rho0 + (p - p_b) / c0_sq
    if law == TAIT:
        base = (p - p_b) * gamma / (rho0 * c0_sq) + 1.0
        return rho0 * base ** (1.0 / gamma) if base > 0.0 else rho0 * 1e-3
    if p <= 0.0 or T <= 0.0:
        return rho0
    return rho0 * (p / (c0_sq * T)) ** (1.0 / gamma)


@njit(cache=True)
def pressure(i0, i1, law, par, kind, rho, rho0, T, p):
    """p on owned fluid particles; returns their largest sound speed (for the CFL limit).
    Boundary pressure comes from psph.physics.boundaries."""
    c_max = 0.0
    for i in range(i0, i1):
        if kind[i] == 0:
            p[i], c = state_of(law, par, rho[i], rho0[i], T[i])
            if c > c_max:
                c_max = c
    return c_max


@njit(cache=True)
def temperature_from_energy(i0, i1, kind, U, cp, T):
    """Eq. (8), T = U / cp, on material particles; boundary temperatures are held."""
    for i in range(i0, i1):
        if kind[i] == 0:
            T[i] = U[i] / cp[i]


def reference_sound_speed(law: int, par: tuple, rho0: float, T: float) -> float:
    """Sound speed of fluid at rest density (used by `check` before any step)."""
    return float(sound_speed_of(law, par, rho0, rho0, T))

