"""Smoke test for parallel HDF5: a collective driver='mpio' write of one slice per rank.

Runs only under MPI (`mpiexec -n 2 python -m pytest --with-mpi tests/mpi -m mpio`) and
skips where h5py was built without MPI (the plain .venv), so it passes in both venvs.
"""

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")

pytestmark = [pytest.mark.mpi(min_size=2), pytest.mark.mpio]

SLICE = 5


@pytest.fixture
def comm():
    from mpi4py import MPI  # tests may import mpi4py; psph code outside psph/parallel may not

    return MPI.COMM_WORLD


@pytest.fixture
def shared_path(comm, tmp_path_factory):
    # every rank must open the same file: rank 0 picks the directory and broadcasts it
    path = str(tmp_path_factory.mktemp("mpio") / "slices.h5") if comm.rank == 0 else None
    return comm.bcast(path, root=0)


def test_collective_mpio_write_and_read_back(comm, shared_path):
    if not h5py.get_config().mpi:
        pytest.skip("h5py built without MPI (use .venv-mpio: ./run setup --parallel-hdf5)")
    assert h5py.get_config().mpi

    rank, size = comm.rank, comm.size
    mine = np.arange(SLICE, dtype=np.float64) + 100.0 * rank
    with h5py.File(shared_path, "w", driver="mpio", comm=comm) as f:
        dset = f.create_dataset("x", shape=(size * SLICE,), dtype="f8")  # collective
        with dset.collective:
            dset[rank * SLICE : (rank + 1) * SLICE] = mine
    comm.Barrier()

    with h5py.File(shared_path, "r", driver="mpio", comm=comm) as f:
        whole = f["x"][...]
    expected = np.concatenate([np.arange(SLICE) + 100.0 * r for r in range(size)])
    np.testing.assert_array_equal(whole, expected)
