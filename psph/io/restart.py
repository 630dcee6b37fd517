"""Restart from a run's last complete snapshot (``python -m psph CASE --restart OUT``).

Every Step group holds, beside the output contract's fields, the rest of what a particle
carries between steps (RESTART_FIELDS: cp, kappa, mu, rho0, n, and the rates ax, ay, dUdt
(and dndt) of the leapfrog's next half kick), and the run's time-step limits as the group
attribute ``dt_limits``.  ``load_restart(OUT)`` reads the last complete step; the Simulation
builds its strips from those particles, runs its setup stages, then puts the restored fields
and limits back (``reimpose``): the setup's T = U/cp, rates and limits would differ in the
last bits from the run's, which came from mid-step values.  The rest (p, boundary
velocities, sound speed) the next step recomputes before it uses them, so the continued run
is bitwise the uninterrupted one, on any number of ranks.

A run stopped by a signal between two outputs writes a checkpoint: a complete step with the
attribute ``checkpoint = 1`` and no diagnostics row, holding the state exactly as it is (T
included).  The continued run writes its next output in the checkpoint's place, so the file
ends up as the uninterrupted run's.

A restart may change only RESTART_MAY_CHANGE (when to stop and how often to write); any other
difference from the scene stored in the file is refused, naming the key (``check_scene``).
The writing side (crash-safe snapshots) is psph.io.safe_snapshots.
"""

from __future__ import annotations

import csv
import os
import tomllib
from dataclasses import dataclass

import h5py
import numpy as np

from psph.errors import InputError
from psph.particles import FLOAT_FIELDS, with_third
from psph.timestep import LIMITS as LIMIT_NAMES
from psph.io.snapshots import step_name, steps_in

# Persistent particle fields the output contract lacks, the rates of the next half kick, and n
# (evolved with particles.density = "continuity"; on walls the lagged boundary value).
RESTART_FIELDS = ("cp", "kappa", "mu", "rho0", "ax", "ay", "dUdt", "n") + (("dndt",) if "dndt" in FLOAT_FIELDS else ())
# What a restart restores, per particle.
RESTORED_FIELDS = ("id", "kind", "x", "y", "vx", "vy", "m", "T", "U", "rho") + RESTART_FIELDS
# and, where a step holds them, the fields only some options carry between steps: the transport
# velocity's background acceleration (stabilisers.transport_velocity), written by such runs only
OPTIONAL_RESTART_FIELDS = ("background_ax", "background_ay")  # and background_az in 3D (with_third)

# Group attribute with the run's time-step limits at that step (psph.timestep.LIMITS order):
# they were computed mid-step, from values a snapshot does not keep, so a restart reuses them.
LIMITS_ATTR = "dt_limits"
# Group attribute with the heat ledger's totals and rates (psph.effects.heat_balance) of a scene that keeps one.
LEDGER_ATTR = "heat_ledger"
# Group attribute of a step written because the run was stopped between outputs.
CHECKPOINT_ATTR = "checkpoint"
# Scene keys a restart may change.
RESTART_MAY_CHANGE = ("time.end", "time.output_interval", "time.max_steps")


def snapshot_path(out) -> str:
    out = os.fspath(out)
    return out if out.endswith(".h5") else os.path.join(out, "snapshots.h5")


# ----------------------------------------------------------------------------- reading
@dataclass
class RestartPoint:
    path: str  # the snapshots.h5 it came from
    index: int  # output index K of Step#K
    time: float
    step: int
    fields: dict  # RESTORED_FIELDS -> arrays sorted by id
    scene_toml: str  # scene of the run that wrote the file
    ranks: int
    limits: dict | None  # the time-step limits the run held at that step (None: recompute)
    checkpoint: bool = False  # a step written on a stop between outputs (no diagnostics row)
    heat_ledger: tuple | None = None  # the heat ledger's totals and rates at that step (None: it keeps none)

    @property
    def diagnostics_rows(self) -> int:
        """Rows of diagnostics.csv up to this step."""
        return self.index if self.checkpoint else self.index + 1

    @property
    def next_output(self) -> int:
        """Index of the continued run's next output (a checkpoint's place is taken by it)."""
        return self.index if self.checkpoint else self.index + 1


def load_restart(out) -> RestartPoint:
    """The last complete step of OUT/snapshots.h5, with everything a restart needs.

    InputError (naming the file) if there is no such file, it is damaged, or no complete step
    carries the restart fields.
    """
    path = snapshot_path(out)
    if not os.path.exists(path):
        raise InputError(
            f"{path}: no such snapshot file; --restart needs the output directory of an "
            "earlier run (OUT, holding snapshots.h5)"
        )
    if not h5py.is_hdf5(path):
        raise InputError(f"{path}: not an HDF5 file (truncated or damaged?); cannot restart from it")
    try:
        with h5py.File(path, "r") as f:
            steps = [s for s in steps_in(f) if s[3]]
            if not steps:
                raise InputError(
                    f"{path}: no complete snapshot to restart from (every Step# group was "
                    "interrupted or there is none); run the case from the start"
                )
            index, time, step, _ = steps[-1]
            group = f[step_name(index)]
            restored = with_third(RESTORED_FIELDS, 3 if "z" in group else 2)
            missing = [k for k in restored if k not in group]
            if missing:
                raise InputError(
                    f"{path}: {step_name(index)} lacks the restart fields {', '.join(missing)} "
                    "(written by an older psph?); run the case from the start"
                )
            fields = {
                k: group[k][()]
                for k in restored
                + tuple(k for k in with_third(OPTIONAL_RESTART_FIELDS, 3 if "z" in group else 2) if k in group)
            }
            saved = group.attrs.get(LIMITS_ATTR)
            limits = None
            if saved is not None and len(saved) == len(LIMIT_NAMES):
                limits = {k: float(v) for k, v in zip(LIMIT_NAMES, saved)}
            checkpoint = int(group.attrs.get(CHECKPOINT_ATTR, 0)) == 1
            ledger = group.attrs.get(LEDGER_ATTR)
            ledger = None if ledger is None else tuple(float(v) for v in ledger)
            scene_toml = _text(f.attrs.get("scene", ""))
            ranks = int(f.attrs.get("ranks", 1))
    except InputError:
        raise
    except (OSError, KeyError, ValueError, RuntimeError) as exc:
        raise InputError(f"{path}: cannot be read ({exc}); the file is damaged, cannot restart from it") from exc
    n = len(fields["id"])
    if any(len(v) != n for v in fields.values()) or not np.all(np.diff(fields["id"]) > 0):
        raise InputError(f"{path}: {step_name(index)} is inconsistent (field lengths or ids); cannot restart")
    return RestartPoint(path, int(index), float(time), int(step), fields, scene_toml, ranks, limits, checkpoint, ledger)


def _text(value):
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def restored_particles(point: RestartPoint, layout, outflow=False):
    """Particles for the Simulation: the layout's set with the restored fields put back. With
    outflow (a free surface) fluid particles the run removed may be missing from the snapshot."""
    from psph.particles import FLUID, Particles

    P0 = layout.materialise()
    f = point.fields
    order = np.argsort(P0["id"], kind="stable")
    ids = P0["id"][order]
    kept = np.isin(ids, f["id"])
    gone_fluid = outflow and np.all(P0["kind"][order][~kept] == FLUID)
    if kept.sum() != len(f["id"]) or not (kept.all() or gone_fluid):
        raise InputError(
            f"{point.path}: {step_name(point.index)} has {len(f['id'])} particles but this scene "
            f"makes {len(P0)}; restart with the scene (and --set values) that wrote it"
        )
    order = order[kept]
    if not np.array_equal(P0["kind"][order], f["kind"]):
        raise InputError(
            f"{point.path}: particle kinds differ from this scene's; restart with the scene that wrote the file"
        )
    P = P0.take(order)
    for name in f:
        P[name][:] = f[name]
    return Particles(P.arrays)


def reimpose(point: RestartPoint, state, pipeline):
    """After the setup stages ran on the restored particles: put back every restored field on
    every local particle (owned and halo), and the run's time-step limits.

    The setup recomputes T = U/cp, the rates and n from the state; the run's own values came
    from mid-step (T and the rates before the last half kick, a wall's n from the last boundary
    pass), so they are restored as saved. Whatever else the setup derived (p, boundary
    velocities, the sound speed) the next step recomputes before using it.
    """
    P, ids = state.P, point.fields["id"]
    where = np.searchsorted(ids, P["id"])
    for name in point.fields:
        if name not in ("id", "kind"):
            P[name][:] = point.fields[name][where]
    if point.limits is not None:
        state.limits = dict(point.limits)
    else:  # a file without saved limits: derive them from the restored state (may differ in the last bit)
        pipeline.run([pipeline.setup[-1]], state)


def _flat(table, prefix=""):
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, dict) and isinstance(b, dict):  # TOML has no None: a missing key is unset
        return all(_same(a.get(k), b.get(k)) for k in set(a) | set(b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return a == b


def check_scene(point: RestartPoint, scene: dict) -> None:
    """Refuse a restart whose scene differs from the stored one in anything but
    RESTART_MAY_CHANGE, naming the first differing key."""
    if not point.scene_toml:
        return  # a file without its scene (written by hand): nothing to compare with
    try:
        stored_scene = tomllib.loads(point.scene_toml)
    except tomllib.TOMLDecodeError:
        return
    stored = dict(_flat(_with_new_defaults(stored_scene)))
    given = dict(_flat(scene))
    for key in sorted(set(stored) | set(given)):
        if key in RESTART_MAY_CHANGE:
            continue
        old, new = stored.get(key), given.get(key)
        if not _same(old, new):
            raise InputError(
                f"{key}: {_shown(new)} here but {_shown(old)} in the run being continued ({point.path}); a "
                f"restart may change only {', '.join(RESTART_MAY_CHANGE)} (--end-time among them): restart "
                "with the scene and --set values that wrote it, or start a new run with --out"
            )


def _with_new_defaults(stored: dict) -> dict:
    """The stored scene as this version reads it: a key added since the run was written gets its
    default, which is what that run computed (a new stabiliser defaults to off), so a run from an
    older version continues; a stored scene this version refuses is compared as written."""
    from psph.errors import SceneError
    from psph.scene.schema import validate

    try:
        return validate(stored)
    except SceneError:
        return stored


def _shown(value) -> str:
    if value is None:
        return "unset"
    if isinstance(value, float):
        return f"{value:g}" if float(f"{value:g}") == value else repr(value)
    from psph.scene.tomlio import value_text

    try:
        return value_text(value)
    except (TypeError, ValueError):
        return repr(value)


def first_output_slot(point: RestartPoint, interval: float) -> int:
    """k of the next output time k * interval after the restart time."""
    k = int(np.floor(point.time / interval + 1e-9))
    return k + 1


def trim_diagnostics(path, rows: int):
    """Keep the header and the first ``rows`` rows of diagnostics.csv (atomically)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        return
    with open(path, newline="", encoding="utf-8") as f:
        lines = [line for line in f.read().splitlines() if line]
    if not lines:
        return
    kept = lines[: 1 + rows]
    temporary = path + ".tmp"
    with open(temporary, "w", newline="", encoding="utf-8") as out:
        out.write("\n".join(kept) + "\n")
    os.replace(temporary, path)


def reopen_diagnostics(path, rows: int, columns=None):
    """A DiagnosticsCSV (of these columns, default COLUMNS) appending to ``path`` after its first ``rows`` rows."""
    from psph.io.diagnostics import COLUMNS, DiagnosticsCSV

    columns = tuple(columns or COLUMNS)
    path = os.fspath(path)
    if not os.path.exists(path):
        return DiagnosticsCSV(path, columns)
    with open(path, newline="", encoding="utf-8") as f:
        header = next(csv.reader(f), None)
    if header != list(columns):
        return DiagnosticsCSV(path, columns)
    trim_diagnostics(path, rows)
    diag = DiagnosticsCSV.__new__(DiagnosticsCSV)
    diag.path, diag.columns = path, columns
    return diag
