"""Restart from a run's last complete snapshot, and crash-safe appends to snapshots.h5.

Restart (``python -m psph CASE --restart OUT``)
    Every Step group holds, beside the output contract's fields, the rest of what a particle
    carries between steps (RESTART_FIELDS: cp, kappa, mu, rho0, n, and the rates ax, ay,
    dUdt (and dndt) of the leapfrog's next half kick), and the run's time-step limits as the
    group attribute ``dt_limits``.  ``load_restart(OUT)`` reads the last complete step; the
    Simulation builds its strips from those particles, runs its setup stages, then puts the
    restored fields and limits back (``reimpose``): the setup's T = U/cp, rates and limits
    would differ in the last bits from the run's, which came from mid-step values.  The rest
    (p, boundary velocities, sound speed) the next step recomputes before it uses them, so
    the continued run is bitwise the uninterrupted one, on any number of ranks.

Crash-safe appends (gather mode, i.e. rank 0 writes with serial h5py)
    Appending a step to an HDF5 file rewrites a few small metadata blocks in place; a
    process killed in the middle of that can leave a file HDF5 cannot open, and copying the
    file before each append costs O(file) per output.  Instead the append goes through an
    undo journal, OUT/.snapshots.h5.journal: before a byte of the existing file is
    overwritten, its old contents are written (and fsync'ed) to the journal; new steps
    only add bytes past the old end.  Removing the journal after the file is closed and
    synced is the commit.  If a journal is found (``recover_snapshot_file``), the
    interrupted append is undone: the saved bytes go back, the file is cut to its old size
    and is exactly the file before the interrupted output.  The journal holds only the
    metadata bytes HDF5 rewrote (a few kB), so the cost is a few fsyncs per output.  New
    files are written to a temporary name and renamed.  In mpio mode (parallel HDF5) the
    appends are not journaled; a Step group without ``complete = 1`` is still skipped.
"""

from __future__ import annotations

import csv
import os
import struct
import zlib
from dataclasses import dataclass

import h5py
import numpy as np

from psph.errors import InputError
from psph.particles import FLOAT_FIELDS
from psph.timestep import LIMITS as LIMIT_NAMES
from psph.io.snapshots import (SnapshotWriter, _STEP_NAME, _steps_in, _storage_dtype, _write_step_group,
                                step_name)

# Persistent particle fields the output contract lacks, the rates of the next half kick, and n
# (evolved with particles.density = "continuity"; on walls the lagged boundary value).
RESTART_FIELDS = ("cp", "kappa", "mu", "rho0", "ax", "ay", "dUdt", "n") + \
    (("dndt",) if "dndt" in FLOAT_FIELDS else ())
# What a restart restores, per particle.
RESTORED_FIELDS = ("id", "kind", "x", "y", "vx", "vy", "m", "T", "U", "rho") + RESTART_FIELDS

# Group attribute with the run's time-step limits at that step (psph.timestep.LIMITS order):
# they were computed mid-step, from values a snapshot does not keep, so a restart reuses them.
LIMITS_ATTR = "dt_limits"

JOURNAL_MAGIC = b"PSPH-UNDO-1\n"
_HEADER = struct.Struct("<QQQ")     # old file size, st_dev, st_ino of the journaled file
_RECORD = struct.Struct("<QQ")      # offset, length; then the bytes, then crc32 of all three


def snapshot_path(out) -> str:
    out = os.fspath(out)
    return out if out.endswith(".h5") else os.path.join(out, "snapshots.h5")


def journal_path(h5path) -> str:
    h5path = os.fspath(h5path)
    return os.path.join(os.path.dirname(h5path) or ".", "." + os.path.basename(h5path) + ".journal")


def _fsync_dir(path):
    try:
        fd = os.open(os.path.dirname(os.path.abspath(path)) or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------- undo journal
class UndoJournal:
    """Write-ahead undo log of the bytes of ``path`` (as it is now) that get overwritten."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self.journal = journal_path(self.path)
        st = os.stat(self.path)
        self.old_size = st.st_size
        self.saved = []
        self._fd = os.open(self.path, os.O_RDONLY)
        self._out = open(self.journal, "wb", buffering=0)
        self._out.write(JOURNAL_MAGIC + _HEADER.pack(self.old_size, st.st_dev, st.st_ino))
        os.fsync(self._out.fileno())
        _fsync_dir(self.journal)

    def save(self, start, end):
        """Keep the current bytes [start, end) of the old file before they are overwritten."""
        end = min(end, self.old_size)
        if start >= end or any(a <= start and end <= b for a, b in self.saved):
            return
        old = os.pread(self._fd, end - start, start)
        head = _RECORD.pack(start, len(old))
        self._out.write(head + old + struct.pack("<I", zlib.crc32(head + old)))
        os.fsync(self._out.fileno())
        self.saved.append((start, start + len(old)))

    def commit(self):
        """The append is complete and on disk: drop the journal."""
        fd = os.open(self.path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        self.close()
        os.remove(self.journal)
        _fsync_dir(self.journal)

    def close(self):
        if self._out is not None:
            self._out.close()
            os.close(self._fd)
            self._out = None


class _JournaledFile:
    """The file object h5py writes through: every overwrite of old bytes is journaled first."""

    def __init__(self, path, journal: UndoJournal):
        self._f = open(path, "r+b", buffering=0)
        self._journal = journal

    def readinto(self, buffer):
        return self._f.readinto(buffer)

    def read(self, size=-1):
        return self._f.read(size)

    def write(self, data):
        position = self._f.tell()
        self._journal.save(position, position + memoryview(data).nbytes)
        return self._f.write(data)

    def seek(self, offset, whence=0):
        return self._f.seek(offset, whence)

    def tell(self):
        return self._f.tell()

    def truncate(self, size=None):
        size = self._f.tell() if size is None else size
        self._journal.save(size, self._journal.old_size)
        return self._f.truncate(size)

    def flush(self):
        self._f.flush()

    def close(self):
        self._f.close()


class journaled_append:
    """``with journaled_append(path) as f:`` an h5py.File open for appending, undo-journaled."""

    def __init__(self, path):
        self.path = os.fspath(path)

    def __enter__(self):
        recover_snapshot_file(self.path)
        self.journal = UndoJournal(self.path)
        self.raw = _JournaledFile(self.path, self.journal)
        try:
            self.h5 = h5py.File(self.raw, "r+")
        except Exception:
            self.raw.close()
            self.journal.close()
            raise
        return self.h5

    def __exit__(self, kind, value, tb):
        try:
            self.h5.close()
        finally:
            self.raw.close()
        if kind is None:
            self.journal.commit()
        else:  # the append failed part-way: put the file back as it was
            self.journal.close()
            recover_snapshot_file(self.path)
        return False


def recover_snapshot_file(h5path) -> bool:
    """Undo an append that was interrupted (journal present); True if something was undone."""
    h5path = os.fspath(h5path)
    journal = journal_path(h5path)
    if not os.path.exists(journal):
        return False
    with open(journal, "rb") as f:
        data = f.read()
    header_end = len(JOURNAL_MAGIC) + _HEADER.size
    if not data.startswith(JOURNAL_MAGIC) or len(data) < header_end or not os.path.exists(h5path):
        os.remove(journal)  # torn before any byte of the file was touched
        return False
    old_size, dev, ino = _HEADER.unpack_from(data, len(JOURNAL_MAGIC))
    st = os.stat(h5path)
    if (st.st_dev, st.st_ino) != (dev, ino):
        os.remove(journal)  # the file was replaced since (a new run): the journal is stale
        return False
    records, at = [], header_end
    while at + _RECORD.size <= len(data):
        offset, length = _RECORD.unpack_from(data, at)
        end = at + _RECORD.size + length
        if end + 4 > len(data):
            break
        (crc,) = struct.unpack_from("<I", data, end)
        if crc != zlib.crc32(data[at:end]):
            break  # torn record: its overwrite never started (the record is synced first)
        records.append((offset, data[at + _RECORD.size:end]))
        at = end + 4
    with open(h5path, "r+b") as f:
        for offset, old in reversed(records):
            f.seek(offset)
            f.write(old)
        f.truncate(old_size)
        f.flush()
        os.fsync(f.fileno())
    os.remove(journal)
    _fsync_dir(journal)
    return True


# ----------------------------------------------------------------------------- writer
class SafeSnapshotWriter(SnapshotWriter):
    """SnapshotWriter with crash-safe file creation and appends (gather mode), which can
    also continue an existing file: ``resume_after=K`` keeps Step#0..K (drops later groups)
    and appends from Step#K+1 on, updating the root attributes."""

    def __init__(self, path, comm=None, scene_toml="", version="", mode="auto", resume_after=None, versions=None):
        self.resume_after = resume_after
        self._step_attrs = {}
        super().__init__(path, comm, scene_toml, version, mode, versions)
        if self.mode == "mpio" and resume_after is not None:
            with self._open_mpio("a") as f:   # collective: every rank drops the same groups
                self._prepare_resume(f)

    def _open_mpio(self, file_mode):
        if file_mode == "w" and self.resume_after is not None:
            file_mode = "a"
        return super()._open_mpio(file_mode)

    def _prepare_resume(self, f):
        for key in list(f.keys()):
            match = _STEP_NAME.match(key)
            if match and int(match.group(1)) > self.resume_after:
                del f[key]
        for key, value in self._root_attrs.items():
            f.attrs[key] = value

    def write(self, index, time, step, fields, attrs=None):
        """As SnapshotWriter.write, plus extra group attributes ``attrs`` (in the same journaled
        append in gather mode; just after ``complete`` in mpio mode)."""
        self._step_attrs = dict(attrs or {})
        super().write(index, time, step, fields)
        if self.mode == "mpio" and self._step_attrs:
            with self._open_mpio("a") as f:
                group = f[step_name(index)]
                for key, value in self._step_attrs.items():
                    group.attrs[key] = value

    def _create_serial(self):
        if self.resume_after is not None:
            with journaled_append(self.path) as f:
                self._prepare_resume(f)
            return
        temporary = os.path.join(os.path.dirname(self.path) or ".", "." + os.path.basename(self.path) + ".tmp")
        with h5py.File(temporary, "w") as f:
            for key, value in self._root_attrs.items():
                f.attrs[key] = value
        stale = journal_path(self.path)
        if os.path.exists(stale):
            os.remove(stale)
        os.replace(temporary, self.path)
        _fsync_dir(self.path)

    def _write_gathered(self, index, time, step, gathered):
        ids = np.asarray(gathered["id"], dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        if len(ids) > 1 and np.any(np.diff(ids[order]) == 0):
            raise ValueError("particle ids are not unique; cannot sort the snapshot by id")
        columns = {}
        for name, values in gathered.items():
            values = np.asarray(values)
            columns[name] = values[order].astype(_storage_dtype(name, values), copy=False)
        with journaled_append(self.path) as f:   # one journaled append: all of it or none
            _write_step_group(f, index, time, step, columns)
            group = f[step_name(index)]
            for key, value in self._step_attrs.items():
                group.attrs[key] = value


# ----------------------------------------------------------------------------- reading
@dataclass
class RestartPoint:
    path: str            # the snapshots.h5 it came from
    index: int           # output index K of Step#K
    time: float
    step: int
    fields: dict         # RESTORED_FIELDS -> arrays sorted by id
    scene_toml: str      # scene of the run that wrote the file
    ranks: int
    limits: dict | None  # the time-step limits the run held at that step (None: recompute)


def load_restart(out) -> RestartPoint:
    """The last complete step of OUT/snapshots.h5, with everything a restart needs.

    Undoes an interrupted append first. InputError (naming the file) if there is no such
    file, it is damaged, or no complete step carries the restart fields.
    """
    path = snapshot_path(out)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such snapshot file; --restart needs the output directory of an "
                         "earlier run (OUT, holding snapshots.h5)")
    try:
        recover_snapshot_file(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot undo the interrupted write recorded in {journal_path(path)} "
                         f"({exc}); delete that journal to use the file as it is") from exc
    if not h5py.is_hdf5(path):
        raise InputError(f"{path}: not an HDF5 file (truncated or damaged?); cannot restart from it")
    try:
        with h5py.File(path, "r") as f:
            steps = [s for s in _steps_in(f) if s[3]]
            if not steps:
                raise InputError(f"{path}: no complete snapshot to restart from (every Step# group was "
                                 "interrupted or there is none); run the case from the start")
            index, time, step, _ = steps[-1]
            group = f[step_name(index)]
            missing = [k for k in RESTORED_FIELDS if k not in group]
            if missing:
                raise InputError(f"{path}: {step_name(index)} lacks the restart fields {', '.join(missing)} "
                                 "(written by an older psph?); run the case from the start")
            fields = {k: group[k][()] for k in RESTORED_FIELDS}
            saved = group.attrs.get(LIMITS_ATTR)
            limits = None
            if saved is not None and len(saved) == len(LIMIT_NAMES):
                limits = {k: float(v) for k, v in zip(LIMIT_NAMES, saved)}
            scene_toml = _text(f.attrs.get("scene", ""))
            ranks = int(f.attrs.get("ranks", 1))
    except InputError:
        raise
    except (OSError, KeyError, ValueError, RuntimeError) as exc:
        raise InputError(f"{path}: cannot be read ({exc}); the file is damaged, cannot restart from it") from exc
    n = len(fields["id"])
    if any(len(v) != n for v in fields.values()) or not np.all(np.diff(fields["id"]) > 0):
        raise InputError(f"{path}: {step_name(index)} is inconsistent (field lengths or ids); cannot restart")
    return RestartPoint(path, int(index), float(time), int(step), fields, scene_toml, ranks, limits)


def _text(value):
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def restored_particles(point: RestartPoint, layout):
    """Particles for the Simulation: the layout's set with the restored fields put back."""
    from psph.particles import Particles

    P0 = layout.materialise()
    f = point.fields
    if len(f["id"]) != len(P0) or not np.array_equal(np.sort(P0["id"]), f["id"]):
        raise InputError(f"{point.path}: {step_name(point.index)} has {len(f['id'])} particles but this scene "
                         f"makes {len(P0)}; restart with the scene (and --set values) that wrote it")
    order = np.argsort(P0["id"], kind="stable")
    if not np.array_equal(P0["kind"][order], f["kind"]):
        raise InputError(f"{point.path}: particle kinds differ from this scene's; restart with the scene "
                         "that wrote the file")
    P = P0.take(order)
    for name in RESTORED_FIELDS:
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
    for name in RESTORED_FIELDS:
        if name not in ("id", "kind"):
            P[name][:] = point.fields[name][where]
    if point.limits is not None:
        state.limits = dict(point.limits)
    else:  # a file without saved limits: derive them from the restored state (may differ in the last bit)
        pipeline.run([pipeline.setup[-1]], state)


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


def reopen_diagnostics(path, rows: int):
    """A DiagnosticsCSV appending to ``path`` after its first ``rows`` rows."""
    from psph.io.diagnostics import COLUMNS, DiagnosticsCSV

    path = os.fspath(path)
    if not os.path.exists(path):
        return DiagnosticsCSV(path)
    with open(path, newline="", encoding="utf-8") as f:
        header = next(csv.reader(f), None)
    if header != list(COLUMNS):
        return DiagnosticsCSV(path)
    trim_diagnostics(path, rows)
    diag = DiagnosticsCSV.__new__(DiagnosticsCSV)
    diag.path = path
    return diag
