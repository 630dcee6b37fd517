"""A run's snapshots.h5, readable by any HDF5 reader at every moment (gather mode).

HDF5 rewrites metadata in place when a group is added to a file, so a process killed (or a
disk filling up) in the middle of an append can leave a file no reader opens.  Instead, each
output is one complete file of its own, ``OUT/snapshots.d/step-<K>.h5`` (root attributes and
the group ``Step#K``), written under a temporary name, synced and renamed; then the index
``OUT/snapshots.h5`` is written anew the same way: the root attributes and one HDF5 external
link ``Step#K -> snapshots.d/step-<K>.h5:/Step#K`` per output.  A rename is atomic, so at any
moment snapshots.h5 is a complete file whose every link leads to a complete step, and readers
(h5py, ParaView through snapshots.xdmf, psph plot/measure) see the H5Part layout as before.
The links are relative: the run directory can be copied or moved.  The index is small (one
link per output), so rewriting it costs far less than the step itself.

A failed write (disk full, permissions) removes its temporary file, leaves the index as it
was and raises OutputError naming the last complete snapshot.  In mpio mode (parallel HDF5)
every rank writes its particles collectively into the step's temporary file, and rank 0 then
syncs, renames and indexes it in the same way.
"""

from __future__ import annotations

import errno
import os

import h5py

from psph.errors import OutputError
from psph.io.snapshots import SnapshotWriter, step_name, write_step_group

STEP_DIR_SUFFIX = ".d"  # snapshots.h5 -> snapshots.d/


def step_directory(h5path) -> str:
    h5path = os.fspath(h5path)
    return os.path.splitext(h5path)[0] + STEP_DIR_SUFFIX


def step_file_name(index: int) -> str:
    return f"step-{int(index):06d}.h5"


def fsync_path(path, directory=False):
    """Flush a file (or a directory entry) to the disk; a file system that cannot is left as is."""
    try:
        fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomically(path, fill):
    """Write the HDF5 file ``path`` through ``fill(h5file)``: built in memory, then written under a
    temporary name, synced and renamed, so readers see the old file or the new one, never a part.
    HDF5 never touches the disk itself: a full disk is a plain OSError from os.write, after which
    nothing of HDF5's is left half-open."""
    with h5py.File(os.path.basename(path), "w", driver="core", backing_store=False) as f:
        fill(f)
        f.flush()
        image = f.id.get_file_image()
    temporary = os.path.join(os.path.dirname(path) or ".", "." + os.path.basename(path) + ".tmp")
    try:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            view = memoryview(image)
            while view:
                view = view[os.write(fd, view) :]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temporary, path)
    except BaseException:
        try:
            os.remove(temporary)
        except OSError:
            pass
        raise
    fsync_path(os.path.dirname(os.path.abspath(path)), directory=True)


def is_disk_full(exc) -> bool:
    text = str(exc)
    return (
        getattr(exc, "errno", None) in (errno.ENOSPC, errno.EDQUOT)
        or "No space left" in text
        or "errno = 28" in text
        or "Disk quota" in text
    )


def step_indices(h5path) -> dict:
    """{index: time} of the complete steps an index file links to (hard groups, as older psph
    wrote them, count as well)."""
    from psph.io.snapshots import steps_in

    with h5py.File(h5path, "r") as f:
        return {index: time for index, time, _step, complete in steps_in(f) if complete}


class SafeSnapshotWriter(SnapshotWriter):
    """SnapshotWriter whose file stays readable whatever happens (see the module docstring).

    ``resume_after=K`` continues an existing run: it keeps Step#0..K (drops later ones from the
    index) and writes from there on, updating the root attributes."""

    def __init__(self, path, comm=None, scene_toml="", version="", mode="auto", resume_after=None, versions=None):
        self.resume_after = resume_after
        self._step_attrs = {}
        self.steps = {}  # rank 0: {index: time} of the complete steps in the index
        super().__init__(path, comm, scene_toml, version, mode, versions)

    @property
    def step_dir(self) -> str:
        return step_directory(self.path)

    def _create_mpio(self):
        # the same layout as the gathered writer: rank 0 keeps the index and the step directory
        self._on_root(self._create_serial)

    def write(self, index, time, step, fields, attrs=None):
        """As SnapshotWriter.write, plus the group attributes ``attrs`` (written before
        ``complete``)."""
        self._step_attrs = dict(attrs or {})
        super().write(index, time, step, fields)

    def _write_mpio(self, index, time, step, fields):
        """Every rank writes its particles collectively into a temporary step file; rank 0 then
        syncs and renames it and writes the index, as the gathered writer does."""
        final = os.path.join(self.step_dir, step_file_name(index))
        temporary = os.path.join(self.step_dir, "." + step_file_name(index) + ".tmp")
        failed = 0
        try:
            super()._write_mpio(index, time, step, fields, path=temporary, file_mode="w", attrs=self._step_attrs)
        except OSError:
            failed = 1
        if self.comm.sum_int(failed):
            if self.comm.rank == 0 and os.path.exists(temporary):
                os.remove(temporary)
            raise self.output_error(
                OSError(errno.EIO, "parallel HDF5 write failed"), f"{step_name(index)} (t = {time:.6g} s)"
            )
        self._on_root(self._publish, final, temporary, index, time)

    def _publish(self, final, temporary, index, time):
        try:
            fd = os.open(temporary, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(temporary, final)
            self._add_step(index, time)
        except OSError as exc:
            raise self.output_error(exc, f"{step_name(index)} (t = {time:.6g} s)") from exc

    def _add_step(self, index, time):
        """Step ``index`` is complete on disk: list it in the index (later steps are replaced)."""
        kept = self.steps
        self.steps = {k: t for k, t in kept.items() if k < index}
        self.steps[index] = float(time)
        try:
            self._write_index()
        except OSError:
            self.steps = kept
            raise

    def last_complete(self) -> str:
        """'Step#K (t = ... s) in PATH', or that there is none (rank 0)."""
        if not self.steps:
            return f"no complete snapshot in {self.path}"
        index = max(self.steps)
        return f"the last complete snapshot is {step_name(index)} (t = {self.steps[index]:.6g} s) in {self.path}"

    def output_error(self, exc, what):
        directory = os.path.dirname(os.path.abspath(self.path))
        cause = "the disk is full" if is_disk_full(exc) else f"cannot write ({exc})"
        return OutputError(
            f"{directory}: {cause} while writing {what}; {self.last_complete()}; free space "
            f"(or copy {directory} to a bigger disk) and continue with --restart {directory}"
        )

    # -- rank 0, gather mode ---------------------------------------------------------------
    def _create_serial(self):
        os.makedirs(self.step_dir, exist_ok=True)
        if self.resume_after is not None:
            self.steps = {k: t for k, t in step_indices(self.path).items() if k <= self.resume_after}
            self._adopt_hard_groups()
        else:
            for name in os.listdir(self.step_dir):  # a replaced run's steps
                if name.endswith(".h5") or name.endswith(".tmp"):
                    os.remove(os.path.join(self.step_dir, name))
        try:
            self._write_index()
        except OSError as exc:
            raise self.output_error(exc, self.path) from exc

    def _adopt_hard_groups(self):
        """A file written by an older psph holds its steps as groups: copy them to step files once."""
        with h5py.File(self.path, "r") as f:
            hard = [k for k in self.steps if isinstance(f.get(step_name(k), getlink=True), h5py.HardLink)]
            for index in hard:
                write_atomically(
                    os.path.join(self.step_dir, step_file_name(index)),
                    lambda out, index=index: self._fill_copy(out, f, index),
                )

    def _fill_copy(self, out, source, index):
        self._root_attributes(out)
        source.copy(source[step_name(index)], out, name=step_name(index))

    def _root_attributes(self, f):
        for key, value in self._root_attrs.items():
            f.attrs[key] = value

    def _write_index(self):
        relative = os.path.basename(self.step_dir)

        def fill(f):
            self._root_attributes(f)
            for index in sorted(self.steps):
                f[step_name(index)] = h5py.ExternalLink(f"{relative}/{step_file_name(index)}", step_name(index))

        write_atomically(self.path, fill)

    def _write_gathered(self, index, time, step, gathered):
        columns = self.sorted_columns(gathered)

        def fill(f):
            self._root_attributes(f)
            write_step_group(f, index, time, step, columns, self._step_attrs)

        try:
            write_atomically(os.path.join(self.step_dir, step_file_name(index)), fill)
            self._add_step(index, time)
        except OSError as exc:
            raise self.output_error(exc, f"{step_name(index)} (t = {time:.6g} s)") from exc
