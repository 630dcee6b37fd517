"""The bitwise regression checksums on 2 ranks: the same digests as the 1-rank reference."""

import shutil
import tempfile

import pytest
from mpi4py import MPI

from psph.parallel import Comm
from tests.regression.checksums import CASES, reference, run_case

REFERENCE = reference()
world = MPI.COMM_WORLD


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_snapshots_bitwise_unchanged_on_2_ranks(case):
    path = world.bcast(tempfile.mkdtemp(prefix="psph-sum-") if world.rank == 0 else None, root=0)
    try:
        got = run_case(case, Comm(world), path)
    finally:
        world.Barrier()
        if world.rank == 0:
            shutil.rmtree(path, ignore_errors=True)
    assert got == REFERENCE[case[0]]
