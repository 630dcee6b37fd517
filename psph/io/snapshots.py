"""Particle snapshots in one H5Part-style HDF5 file (output contract in the README).

Layout: root attrs ``scene`` (resolved scene TOML), ``psph_version``, ``ranks``, ``writer``, and the
versions of the software stack (``python_version``, ``numpy_version``, ``numba_version``,
``mpi4py_version``, ``mpi_version``, ``h5py_version``, ``hdf5_version``) when the writer is given them;
one group ``Step#K`` per output with one 1-D dataset per field, global length, sorted by
``id``; group attrs ``time``, ``step`` and ``complete = 1``.  ``complete`` is written after
the data has been flushed, so a step cut short by a crash is recognisable and skipped.

Two ways of writing, chosen by ``SnapshotWriter(mode=...)``:

* ``"gather"`` — every rank sends its particles to rank 0 (``comm.gather_arrays``); rank 0
  sorts by id and writes with serial h5py.  Works with any h5py build and any rank count.
* ``"mpio"`` — needs an MPI-enabled h5py.  Particle ids are a permutation of 0..N-1, so a
  particle's place in the id-sorted dataset is its id: each rank sorts its own particles,
  cuts them into runs of consecutive ids and writes them all in ONE collective call per
  dataset through a union-of-hyperslabs file selection.  No rank ever holds the global set.

The file is opened, one step written, flushed and closed on each ``write`` call, so a later
crash never costs the steps already written.  psph.io has no MPI dependency: communication
goes through the ``comm`` wrapper from psph.parallel (attributes ``rank``, ``size``, ``mpi``;
methods ``exscan_int``, ``sum_int``, ``gather_arrays``, ``bcast``, ``barrier``).
"""

from __future__ import annotations

import os
import re

import h5py
import numpy as np

STEP_PREFIX = "Step#"
STEP_NAME = re.compile(r"^Step#(\d+)$")


def step_name(index: int) -> str:
    return f"{STEP_PREFIX}{int(index)}"


def _input_error(message: str) -> Exception:
    # Imported lazily so psph.io stays importable while psph.errors is being written.
    from psph.errors import InputError

    return InputError(message)


class SerialComm:
    """The ``comm`` interface for a single process without MPI (tools, tests, plotting)."""

    rank = 0
    size = 1
    mpi = None

    def exscan_int(self, n: int) -> int:
        return 0

    def sum_int(self, n: int) -> int:
        return int(n)

    def gather_arrays(self, arrays):
        return dict(arrays)

    def bcast(self, obj):
        return obj

    def barrier(self) -> None:
        pass


def storage_dtype(name: str, values: np.ndarray) -> np.dtype:
    """Contract dtypes: int64 id, int32 kind, float64 floats, int64 other integers."""
    if name == "id":
        return np.dtype(np.int64)
    if name == "kind":
        return np.dtype(np.int32)
    if values.dtype.kind in "iu":
        return np.dtype(np.int64)
    if values.dtype.kind == "b":
        return np.dtype(np.int8)
    if values.dtype.kind == "f":
        return np.dtype(np.float64)
    raise ValueError(f"snapshot field {name!r}: unsupported dtype {values.dtype}")


def _check_local_fields(fields) -> str | None:
    """Reason why this rank's fields cannot be written, or None."""
    if "id" not in fields:
        return "snapshot fields must include 'id'"
    n = len(fields["id"])
    for name, values in fields.items():
        arr = np.asarray(values)
        if arr.ndim != 1:
            return f"snapshot field {name!r} must be 1-D (got shape {arr.shape})"
        if len(arr) != n:
            return f"snapshot field {name!r} has {len(arr)} values but 'id' has {n}"
        if arr.dtype.kind not in "iufb":
            return f"snapshot field {name!r}: unsupported dtype {arr.dtype}"
    return None


def _consecutive_runs(sorted_ids: np.ndarray) -> list[tuple[int, int]]:
    """(start, count) of each run of consecutive integers in an ascending array."""
    if len(sorted_ids) == 0:
        return []
    breaks = np.flatnonzero(np.diff(sorted_ids) != 1) + 1
    starts = np.concatenate(([0], breaks))
    stops = np.concatenate((breaks, [len(sorted_ids)]))
    return [(int(sorted_ids[a]), int(b - a)) for a, b in zip(starts, stops)]


def write_id_runs(dset, sorted_ids: np.ndarray, values: np.ndarray, dxpl=None) -> None:
    """Write ``values`` (ordered like ascending ``sorted_ids``) at positions ``sorted_ids``
    of 1-D ``dset`` in a single H5Dwrite; collective when ``dxpl`` says so.  A rank with no
    particles still takes part (empty selection), as collective I/O requires."""
    from h5py import h5s

    file_space = dset.id.get_space()
    file_space.select_none()
    for start, count in _consecutive_runs(sorted_ids):
        file_space.select_hyperslab((start,), (count,), op=h5s.SELECT_OR)
    if len(values):
        buffer = np.ascontiguousarray(values, dtype=dset.dtype)
        mem_space = h5s.create_simple((len(buffer),))
    else:
        buffer = np.zeros(1, dtype=dset.dtype)
        mem_space = h5s.create_simple((1,))
        mem_space.select_none()
    dset.id.write(mem_space, file_space, buffer, dxpl=dxpl)


def _h5py_has_mpi() -> bool:
    return bool(h5py.get_config().mpi)


def write_step_group(h5file, index, time, step, columns, attrs=None) -> None:
    """Serial write of one complete step (gather mode, rank 0); ``attrs``: more group attributes,
    written before ``complete``."""
    name = step_name(index)
    if name in h5file:  # an earlier, possibly interrupted, write of the same index
        del h5file[name]
    group = h5file.create_group(name)
    for field, values in columns.items():
        group.create_dataset(field, data=values)
    group.attrs["time"] = float(time)
    group.attrs["step"] = int(step)
    for key, value in (attrs or {}).items():
        group.attrs[key] = value
    h5file.flush()
    group.attrs["complete"] = np.int32(1)
    h5file.flush()


class SnapshotWriter:
    """Writes ``Step#K`` groups to ``path``; call ``write`` on every rank (it is collective).

    mode: "auto" (mpio if h5py is MPI-enabled and comm.size > 1, else gather), "gather" or
    "mpio".  ``self.mode`` is the mode actually used; it is also stored as root attr
    ``writer``.  The file is created (truncated) here, collectively.
    """

    def __init__(self, path, comm=None, scene_toml: str = "", version: str = "", mode: str = "auto", versions=None):
        self.path = os.fspath(path)
        self.comm = comm if comm is not None else SerialComm()
        mpi_h5py = _h5py_has_mpi()
        if mode == "auto":
            mode = "mpio" if (mpi_h5py and self.comm.size > 1) else "gather"
        if mode not in ("gather", "mpio"):
            raise ValueError(f"SnapshotWriter mode must be 'auto', 'gather' or 'mpio' (got {mode!r})")
        if mode == "mpio" and not mpi_h5py:
            raise ValueError("SnapshotWriter mode 'mpio' needs an MPI-enabled h5py build; use 'gather'")
        self.mode = mode
        self._root_attrs = {
            "scene": str(scene_toml),
            "psph_version": str(version),
            "ranks": int(self.comm.size),
            "writer": mode,
            # the software stack (psph.versions.software_versions): python_version, numpy_version, ...
            **{f"{name}_version": str(value) for name, value in (versions or {}).items()},
        }
        if mode == "mpio":
            self._create_mpio()
        else:
            self._on_root(self._create_serial)

    def _create_mpio(self):
        with self._open_mpio("w") as f:
            for key, value in self._root_attrs.items():
                f.attrs[key] = value

    # -- helpers ---------------------------------------------------------------------------
    def _open_mpio(self, file_mode):
        return h5py.File(self.path, file_mode, driver="mpio", comm=self.comm.mpi)

    @staticmethod
    def _collective_dxpl():
        from h5py import h5fd, h5p

        dxpl = h5p.create(h5p.DATASET_XFER)
        dxpl.set_dxpl_mpio(h5fd.MPIO_COLLECTIVE)
        return dxpl

    def _create_serial(self):
        with h5py.File(self.path, "w") as f:
            for key, value in self._root_attrs.items():
                f.attrs[key] = value

    def _on_root(self, action, *args):
        """Run ``action`` on rank 0 and make every rank fail if it failed (no hang)."""
        error = None
        if self.comm.rank == 0:
            try:
                action(*args)
            except Exception as exc:  # re-raised below, on every rank
                error = exc
        from psph.errors import PsphError

        # a user-facing error (disk full) is raised as itself on every rank, printed once
        verdict = None if error is None else (isinstance(error, PsphError), str(error))
        verdict = self.comm.bcast(verdict)
        if error is not None:
            raise error
        if verdict is not None:
            user_facing, message = verdict
            if user_facing:
                raise PsphError(message)
            raise OSError(f"snapshot write failed on rank 0: {self.path}: {message}")

    def _agree_fields_valid(self, fields) -> None:
        """Every rank checks its fields; all raise together so no rank hangs in a collective."""
        problem = _check_local_fields(fields)
        root_names = self.comm.bcast(sorted(fields))
        if problem is None and sorted(fields) != root_names:
            problem = f"snapshot fields {sorted(fields)} differ from rank 0's {root_names}"
        if self.comm.sum_int(0 if problem is None else 1):
            raise ValueError(problem or "another rank passed invalid snapshot fields")

    # -- public ----------------------------------------------------------------------------
    def write(self, index: int, time: float, step: int, fields: dict) -> None:
        """Write this rank's owned particles ``fields`` (equal-length 1-D arrays incl. ``id``)
        as group ``Step#index`` with attrs time, step and, last, complete = 1."""
        self._agree_fields_valid(fields)
        if self.mode == "mpio":
            self._write_mpio(index, time, step, fields)
        else:
            self._write_gather(index, time, step, fields)

    def _write_gather(self, index, time, step, fields):
        gathered = self.comm.gather_arrays({k: np.asarray(v) for k, v in fields.items()})
        self._on_root(self._write_gathered, index, time, step, gathered)

    @staticmethod
    def sorted_columns(gathered) -> dict:
        """The gathered fields sorted by id, in their storage dtypes."""
        ids = np.asarray(gathered["id"], dtype=np.int64)
        order = np.argsort(ids, kind="stable")
        if len(ids) > 1 and np.any(np.diff(ids[order]) == 0):
            raise ValueError("particle ids are not unique; cannot sort the snapshot by id")
        columns = {}
        for name, values in gathered.items():
            values = np.asarray(values)
            columns[name] = values[order].astype(storage_dtype(name, values), copy=False)
        return columns

    def _write_gathered(self, index, time, step, gathered):
        with h5py.File(self.path, "a") as f:
            write_step_group(f, index, time, step, self.sorted_columns(gathered))

    def _write_mpio(self, index, time, step, fields, path=None, file_mode="a", attrs=None):
        """Collective write of Step#index into ``path`` (default the snapshot file itself), opened
        with ``file_mode``; ``attrs`` go on the group before ``complete``."""
        comm = self.comm
        ids = np.asarray(fields["id"], dtype=np.int64)
        n_total = comm.sum_int(len(ids))
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]
        # ids must be a permutation of 0..N-1 (guaranteed by the solver); cheap global check.
        local_ok = len(ids) == 0 or (
            sorted_ids[0] >= 0 and sorted_ids[-1] < n_total and np.all(np.diff(sorted_ids) > 0)
        )
        bad = comm.sum_int(0 if local_ok else 1)
        id_sum = comm.sum_int(int(sorted_ids.sum()))
        if bad or id_sum != n_total * (n_total - 1) // 2:
            raise ValueError("mpio snapshot: particle ids must be a permutation of 0..N-1")
        # Same datasets with the same dtypes on every rank (empty ranks may have odd dtypes).
        names = comm.bcast(list(fields))
        dtypes = comm.bcast({k: storage_dtype(k, np.asarray(v)).str for k, v in fields.items()})

        dxpl = self._collective_dxpl()
        name = step_name(index)
        if path is None:
            opened = self._open_mpio(file_mode)
        else:
            opened = h5py.File(path, file_mode, driver="mpio", comm=comm.mpi)
        with opened as f:
            if file_mode == "w":
                for key, value in self._root_attrs.items():
                    f.attrs[key] = value
            if name in f:
                del f[name]
            group = f.create_group(name)
            for field in names:
                dset = group.create_dataset(field, shape=(n_total,), dtype=np.dtype(dtypes[field]))
                write_id_runs(dset, sorted_ids, np.asarray(fields[field])[order], dxpl=dxpl)
            group.attrs["time"] = float(time)
            group.attrs["step"] = int(step)
            for key, value in (attrs or {}).items():
                group.attrs[key] = value
            f.flush()
            group.attrs["complete"] = np.int32(1)
            f.flush()


# -- reading -----------------------------------------------------------------------------------
def open_for_reading(path):
    path = os.fspath(path)
    if not os.path.exists(path):
        raise _input_error(f"{path}: no such snapshot file; run a case first (python -m psph CASE --out DIR)")
    if not h5py.is_hdf5(path):
        raise _input_error(f"{path}: not an HDF5 file; expected a psph snapshots.h5")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise _input_error(f"{path}: cannot be read ({exc}); the file may be damaged") from exc


def steps_in(h5file) -> list[tuple[int, float, int, bool]]:
    steps = []
    for key in h5file.keys():
        match = STEP_NAME.match(key)
        if not match:
            continue
        try:
            group = h5file[key]
        except (KeyError, OSError):  # a link to a step file that is missing: not a complete step
            steps.append((int(match.group(1)), float("nan"), -1, False))
            continue
        if not isinstance(group, h5py.Group):
            continue
        attrs = group.attrs
        complete = int(attrs.get("complete", 0)) == 1
        time = float(attrs["time"]) if "time" in attrs else float("nan")
        step = int(attrs["step"]) if "step" in attrs else -1
        steps.append((int(match.group(1)), time, step, complete))
    steps.sort()
    return steps


def list_steps(path) -> list[tuple[int, float, int, bool]]:
    """(index, time, step, complete) of every Step# group, by index."""
    with open_for_reading(path) as f:
        return steps_in(f)


def _decode(value):
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_snapshot(path, index: int = -1):
    """Fields and attributes of one complete step.

    index >= 0 selects ``Step#index``; negative indices count complete steps from the end
    (-1 = last complete step).  Returns ``(fields, attrs)``: fields maps dataset name to a
    numpy array (sorted by id); attrs holds the step's ``index``, ``time``, ``step`` and the
    file's ``scene``, ``psph_version``, ``ranks``, ``writer``.
    """
    path = os.fspath(path)
    with open_for_reading(path) as f:
        steps = steps_in(f)
        if not steps:
            raise _input_error(f"{path}: not a psph snapshot file (no Step# groups); run a case first")
        complete = [s[0] for s in steps if s[3]]
        if not complete:
            raise _input_error(f"{path}: no complete snapshot (every Step# group was interrupted); rerun the case")
        index = int(index)
        if index < 0:
            if -index > len(complete):
                raise _input_error(f"{path}: index {index} out of range; the file has {len(complete)} complete steps")
            chosen = complete[index]
        else:
            known = {s[0]: s[3] for s in steps}
            if index not in known:
                raise _input_error(f"{path}: no {step_name(index)}; complete steps are {_ranges(complete)}")
            if not known[index]:
                raise _input_error(
                    f"{path}: {step_name(index)} is incomplete (interrupted write); "
                    f"complete steps are {_ranges(complete)}"
                )
            chosen = index
        group = f[step_name(chosen)]
        fields = {name: group[name][()] for name in group if isinstance(group[name], h5py.Dataset)}
        attrs = {key: _decode(value) for key, value in f.attrs.items()}
        attrs.update({key: _decode(value) for key, value in group.attrs.items()})
        attrs["index"] = chosen
        return fields, attrs


def _ranges(indices) -> str:
    if len(indices) <= 6:
        return ", ".join(str(i) for i in indices)
    return f"{indices[0]}..{indices[-1]} ({len(indices)} steps)"
