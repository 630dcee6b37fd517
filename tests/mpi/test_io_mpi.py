"""2-rank tests of the snapshot writer: files written from 2 ranks equal the 1-rank file.

Run: mpiexec -n 2 python -m pytest --with-mpi tests/mpi/test_io_mpi.py
The mpio test runs only with an MPI-enabled h5py (.venv-mpio) and skips otherwise.
"""

import os
import shutil
import tempfile

import h5py
import numpy as np
import pytest

from psph.io import SnapshotWriter, read_snapshot

pytestmark = pytest.mark.mpi(min_size=2)

SCENE = 'name = "io-mpi"\n[particles]\ndx = 0.1\n'


class MPIComm:
    """Stand-in for psph.parallel.comm.Comm: the duck-typed interface psph.io relies on."""

    def __init__(self, mpi_comm):
        self.mpi = mpi_comm
        self.rank = mpi_comm.Get_rank()
        self.size = mpi_comm.Get_size()

    def exscan_int(self, n):
        value = self.mpi.exscan(int(n))
        return 0 if self.rank == 0 else int(value)

    def sum_int(self, n):
        return int(self.mpi.allreduce(int(n)))

    def gather_arrays(self, arrays):
        parts = self.mpi.gather(arrays, root=0)
        if self.rank != 0:
            return None
        return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}

    def bcast(self, obj):
        return self.mpi.bcast(obj, root=0)

    def barrier(self):
        self.mpi.Barrier()


class OneRankComm:
    rank, size, mpi = 0, 1, None

    def exscan_int(self, n):
        return 0

    def sum_int(self, n):
        return int(n)

    def gather_arrays(self, arrays):
        return dict(arrays)

    def bcast(self, obj):
        return obj

    def barrier(self):
        pass


@pytest.fixture
def comm():
    from mpi4py import MPI

    return MPIComm(MPI.COMM_WORLD)


@pytest.fixture
def shared_dir(comm):
    path = tempfile.mkdtemp(prefix="psph-io-") if comm.rank == 0 else None
    path = comm.bcast(path)
    yield path
    comm.barrier()
    if comm.rank == 0:
        shutil.rmtree(path, ignore_errors=True)


def global_particles(step):
    """The same global particle set on every rank, ids scrambled relative to position."""
    rng = np.random.default_rng(100 + step)
    n = 257
    x = rng.uniform(0.0, 2.0, n)
    return {
        "id": rng.permutation(n).astype(np.int64),
        "kind": rng.integers(0, 3, n).astype(np.int32),
        "x": x,
        "y": rng.uniform(0.0, 1.0, n),
        "vx": rng.normal(size=n),
        "vy": rng.normal(size=n),
        "T": rng.uniform(20.0, 80.0, n),
        "rho": rng.uniform(990.0, 1010.0, n),
    }


def owned_by(fields, rank, size):
    """Strip decomposition in x, like psph.parallel: rank r owns x in [2r/size, 2(r+1)/size)."""
    strip = np.minimum((fields["x"] / 2.0 * size).astype(int), size - 1)
    return {k: v[strip == rank] for k, v in fields.items()}


def write_case(path, comm, mode, steps=(0, 1)):
    writer = SnapshotWriter(path, comm, SCENE, "0.1.0", mode=mode)
    for step in steps:
        fields = global_particles(step)
        if comm.size > 1:
            fields = owned_by(fields, comm.rank, comm.size)
        writer.write(step, 0.25 * step, 10 * step, fields)
    return writer


def assert_same_file(path_a, path_b, ignore_root=("ranks", "writer")):
    with h5py.File(path_a, "r") as a, h5py.File(path_b, "r") as b:
        assert sorted(a) == sorted(b)
        for key in set(a.attrs) - set(ignore_root):
            assert a.attrs[key] == b.attrs[key], key
        for step in a:
            assert dict(a[step].attrs) == dict(b[step].attrs), step
            assert sorted(a[step]) == sorted(b[step]), step
            for name in a[step]:
                da, db = a[step][name], b[step][name]
                assert da.dtype == db.dtype, (step, name)
                np.testing.assert_array_equal(da[()], db[()], err_msg=f"{step}/{name}")


def test_gather_writer_matches_one_rank_writer(comm, shared_dir):
    two_ranks = f"{shared_dir}/two.h5"
    one_rank = f"{shared_dir}/one.h5"
    writer = write_case(two_ranks, comm, "gather")
    assert writer.mode == "gather"
    if comm.rank == 0:
        write_case(one_rank, OneRankComm(), "gather")
    comm.barrier()
    if comm.rank == 0:
        assert_same_file(two_ranks, one_rank)
        fields, attrs = read_snapshot(two_ranks)
        assert attrs["ranks"] == comm.size and attrs["index"] == 1
        np.testing.assert_array_equal(fields["id"], np.arange(257))


def test_gather_writer_with_an_empty_rank(comm, shared_dir):
    path = f"{shared_dir}/empty-rank.h5"
    fields = global_particles(0)
    mine = fields if comm.rank == 0 else {k: v[:0] for k, v in fields.items()}
    SnapshotWriter(path, comm, SCENE, "0.1.0", mode="gather").write(0, 0.0, 0, mine)
    comm.barrier()
    if comm.rank == 0:
        got, _ = read_snapshot(path)
        order = np.argsort(fields["id"])
        np.testing.assert_array_equal(got["T"], fields["T"][order])


def test_invalid_fields_fail_on_every_rank(comm, shared_dir):
    writer = SnapshotWriter(f"{shared_dir}/bad.h5", comm, SCENE, "0.1.0", mode="gather")
    fields = owned_by(global_particles(0), comm.rank, comm.size)
    if comm.rank == 1:
        fields["T"] = fields["T"][:-1]  # only rank 1 is wrong; rank 0 must not hang
    with pytest.raises(ValueError):
        writer.write(0, 0.0, 0, fields)


@pytest.mark.mpio
def test_mpio_writer_matches_gather_writer(comm, shared_dir):
    if not h5py.get_config().mpi:
        pytest.skip("h5py built without MPI (use .venv-mpio: ./run setup --parallel-hdf5)")
    mpio_path = f"{shared_dir}/mpio.h5"
    gather_path = f"{shared_dir}/gather.h5"
    writer = write_case(mpio_path, comm, "auto")
    assert writer.mode == "mpio"
    write_case(gather_path, comm, "gather")
    comm.barrier()
    if comm.rank == 0:
        assert_same_file(mpio_path, gather_path)
        with h5py.File(mpio_path, "r") as f:
            assert f.attrs["writer"] == "mpio"


@pytest.mark.mpio
def test_mpio_run_stays_readable_when_a_step_write_is_cut_short(comm, shared_dir):
    """The mpio writer keeps the gathered writer's guarantee: each step is its own file, renamed
    into place when complete, so a write killed half-way leaves only a temporary file behind."""
    if not h5py.get_config().mpi:
        pytest.skip("h5py built without MPI (use .venv-mpio: ./run setup --parallel-hdf5)")
    from psph.io.safe_snapshots import SafeSnapshotWriter, step_directory

    path = f"{shared_dir}/run/snapshots.h5"
    if comm.rank == 0:
        os.makedirs(os.path.dirname(path))
    comm.barrier()

    def write(writer, step):
        fields = owned_by(global_particles(step), comm.rank, comm.size)
        writer.write(step, 0.25 * step, 10 * step, fields)

    writer = SafeSnapshotWriter(path, comm, SCENE, "0.1.0", mode="mpio")
    write(writer, 0)
    write(writer, 1)
    comm.barrier()
    torn = os.path.join(step_directory(path), ".step-000002.h5.tmp")
    if comm.rank == 0:  # a collective write of Step#2 killed half-way
        with open(torn, "wb") as f:
            f.write(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    comm.barrier()
    seen = None
    if comm.rank == 0:
        with h5py.File(path, "r") as f:
            seen = (f.attrs["writer"], sorted(f), [int(f[k].attrs["complete"]) for k in sorted(f)])
        got, _ = read_snapshot(path, 1)
    comm.barrier()
    resumed = SafeSnapshotWriter(path, comm, SCENE, "0.1.0", mode="mpio", resume_after=1)
    write(resumed, 2)
    comm.barrier()
    if comm.rank == 0:
        assert seen == ("mpio", ["Step#0", "Step#1"], [1, 1])
        assert np.array_equal(got["T"], global_particles(1)["T"][np.argsort(global_particles(1)["id"])])
        with h5py.File(path, "r") as f:
            assert sorted(f) == ["Step#0", "Step#1", "Step#2"]
        assert not os.path.exists(torn)
