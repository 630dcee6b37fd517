"""Equations of state, side by side (paper eqs. 5-8).

  morris (5): p = c0^2 (rho - rho0) + p_b
  tait   (6): p = B ((rho/rho0)^gamma - 1) + p_b,  B = rho0 c0^2 / gamma
  energy (7): p = c0_sq T (rho/rho0)^gamma,  with T = U / cp (8)
  expansion:  p = c0^2 (rho - rho0 (1 - beta (T - T0))) + p_b

A law is an integer id plus a parameter tuple (c0_sq, gamma, p_b, beta, T0), so one compiled
kernel serves all laws (beta and T0 are 0 for the laws without them). Each law also gives the
sound speed c = sqrt(dp/drho) for the CFL limit and its inverse rho(p, T) for the wall
boundary condition.

The expansion law is the Morris law (5) about a reference density that falls with temperature
at the rate of a real volumetric expansion coefficient beta (1/degC). Why this form:
  * at a given pressure the density is rho = rho0 (1 - beta (T - T0)) + (p - p_b)/c0^2, so
    (d rho/dT)_p = -rho0 beta exactly: fluid warmer than T0 by theta is lighter by rho0 beta theta
    per unit volume, and gravity acting on it gives precisely the Boussinesq buoyancy force
    -rho0 beta theta g. Buoyancy comes from the EOS; the only artificial constant left is c0,
    which is chosen from the flow (Mach number, hydrostatic compression), not tuned by eye;
  * it is linear in rho like (5): the sound speed is c0 at every temperature (the CFL limit does
    not depend on T), and it reduces to (5) at beta = 0;
  * T enters only as T - T0, so (unlike eq. 7, where p is proportional to T in degrees C) the
    origin of the temperature scale does not matter, and nothing requires T > 0.
Choosing another T0 shifts p by the constant c0^2 rho0 beta (T0' - T0) only, which no pressure
gradient sees (a closed box); p_b keeps p > 0 (no tensile instability).
"""
import math

from numba import njit

from psph.particles import FLUID

MORRIS = 0
TAIT = 1
ENERGY = 2
EXPANSION = 3
LAWS = {"morris": MORRIS, "tait": TAIT, "energy": ENERGY, "expansion": EXPANSION}
USES_TEMPERATURE = {MORRIS: False, TAIT: False, ENERGY: True, EXPANSION: True}


def law_parameters(eos: dict) -> tuple:
    """(law id, (c0_sq, gamma, p_background, beta, T0)) from the scene's eos section."""
    law = LAWS[eos["law"]]
    if law == ENERGY:
        return law, (float(eos["c0_sq"]), float(eos["gamma"]), 0.0, 0.0, 0.0)
    c0_sq = float(eos["c0"]) ** 2
    p_b = float(eos.get("p_background", 0.0) or 0.0)
    if law == EXPANSION:
        return law, (c0_sq, 1.0, p_b, float(eos["beta"]), float(eos["T0"]))
    gamma = float(eos.get("gamma", 1.0) or 1.0) if law == TAIT else 1.0
    return law, (c0_sq, gamma, p_b, 0.0, 0.0)


@njit(cache=True)
def state_of(law, par, rho, rho0, T):
    """(p, c): pressure and sound speed c = sqrt(dp/drho), sharing the one power evaluation."""
    c0_sq, gamma, p_b, beta, T0 = par
    if law == MORRIS:
        return c0_sq * (rho - rho0) + p_b, math.sqrt(c0_sq)
    if law == EXPANSION:
        return c0_sq * (rho - rho0 * (1.0 - beta * (T - T0))) + p_b, math.sqrt(c0_sq)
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
    c0_sq, gamma, p_b, beta, T0 = par
    if law == MORRIS:
        return rho0 + (p - p_b) / c0_sq
    if law == EXPANSION:
        return rho0 * (1.0 - beta * (T - T0)) + (p - p_b) / c0_sq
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
        if kind[i] == FLUID:
            p[i], c = state_of(law, par, rho[i], rho0[i], T[i])
            if c > c_max:
                c_max = c
    return c_max


@njit(cache=True)
def temperature_from_energy(i0, i1, kind, U, cp, T):
    """Eq. (8), T = U / cp, on material particles; boundary temperatures are held."""
    for i in range(i0, i1):
        if kind[i] == FLUID:
            T[i] = U[i] / cp[i]


def reference_sound_speed(law: int, par: tuple, rho0: float, T: float) -> float:
    """Sound speed of fluid at rest density (used by `check` before any step)."""
    return float(sound_speed_of(law, par, rho0, rho0, T))

