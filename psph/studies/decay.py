"""Decay of an initial velocity mode (`python -m psph measure OUT decay`): the Taylor-Green vortex and
the shear wave of initial.velocity_field (psph.scene.velocity).

The amplitude of each snapshot is the least-squares projection of the fluid velocity on the mode's
shape at the particles' positions, A = sum(v . e) / sum(e . e) (e = the field at amplitude 1), and the
measured decay rate is the slope of ln A against t fitted over the snapshots from FIT_FROM of the run's
last time on (the first tenth is the acoustic start-up of a weakly compressible fluid started with a
uniform density: the pressure that holds the vortex has to build up first). The exact rate is
2 nu k^2 for the vortex (kinetic energy 4 nu k^2) and nu k^2 for the shear wave.
"""

import math

import numpy as np

from psph.errors import PsphError
from psph.particles import FLUID

FIT_FROM = 0.1  # fraction of the last snapshot's time before which the fit starts
MODES = ("taylor-green", "shear-wave")


def mode(scene):
    """(shape function (x, y) -> (ex, ey), exact decay rate) of the scene's velocity field."""
    spec = scene["initial"]["velocity_field"]
    kind = spec.get("kind", "none")
    if kind not in MODES:
        raise PsphError(
            f"decay: the run's initial.velocity_field.kind is {kind!r}; the decay is measured for "
            f"{' and '.join(MODES)} runs"
        )
    L = spec.get("wavelength") or scene["domain"]["size"][0 if kind == "taylor-green" else 1]
    k = 2.0 * math.pi / L
    nu = scene["material"]["mu"] / scene["material"]["rho0"]
    if kind == "taylor-green":
        return (lambda x, y: (np.sin(k * x) * np.cos(k * y), -np.cos(k * x) * np.sin(k * y))), 2.0 * nu * k * k
    return (lambda x, y: (np.sin(k * y), np.zeros_like(y))), nu * k * k


def amplitude(shape, fields) -> float:
    fluid = fields["kind"] == FLUID
    ex, ey = shape(fields["x"][fluid], fields["y"][fluid])
    return float((fields["vx"][fluid] * ex + fields["vy"][fluid] * ey).sum() / (ex * ex + ey * ey).sum())


def decay(out) -> dict:
    """Amplitude history and fitted decay rate of a run against the exact one."""
    from psph.studies.measures import complete_indices, read_state

    indices = complete_indices(out)
    if not indices:
        raise PsphError(f"decay: {out} has no complete snapshot; run a case first")
    times, amps = [], []
    for index in indices:
        fields, attrs, scene = read_state(out, index)
        if index == indices[0]:
            shape, exact = mode(scene)
        times.append(float(attrs["time"]))
        amps.append(amplitude(shape, fields))
    times, amps = np.array(times), np.array(amps)
    fit = times >= FIT_FROM * times[-1]
    if fit.sum() < 3 or not (amps[fit] > 0).all():
        raise PsphError(
            f"decay: {out} has {int(fit.sum())} snapshot(s) to fit, with amplitudes "
            f"{', '.join(f'{a:.3g}' for a in amps[fit])}; it needs >= 3 positive ones (a smaller "
            "time.output_interval, or a run that did not destroy the mode)"
        )
    rate = -float(np.polyfit(times[fit], np.log(amps[fit]), 1)[0])
    expected = amps[0] * np.exp(-exact * times)
    return dict(
        out=str(out),
        mode=scene["initial"]["velocity_field"]["kind"],
        particles=int(round(scene["domain"]["size"][0] / scene["particles"]["dx"])),
        rate=rate,
        exact_rate=exact,
        err_rate=rate / exact - 1.0,
        amplitude_end=float(amps[-1]),
        err_amplitude=float(np.max(np.abs(amps - expected)) / amps[0]),
        time=float(times[-1]),
        history=list(zip(times.tolist(), amps.tolist())),
    )


COLUMNS = ("out", "mode", "particles", "time", "rate", "exact_rate", "err_rate", "amplitude_end", "err_amplitude")


def format_decay(rows) -> str:
    from psph.studies.measures import format_rows

    return format_rows(rows, COLUMNS) + (
        f"\nrate: slope of ln A over t >= {FIT_FROM:g} of the run; err_amplitude: largest |A - A0 exp(-rate t)| "
        "/ A0 with the exact rate, over every snapshot"
    )
