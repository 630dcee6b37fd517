"""2-rank tests of Comm.root_verdict: input is judged on rank 0 alone and every rank gets the same
outcome, the result or the same user-facing error (so it is printed once and no rank hangs).

Run: mpiexec -n 2 python -m pytest -q --with-mpi tests/mpi
"""

import pytest

from psph.errors import InputError, PsphError
from psph.parallel import Comm


def _judged_on(rank_seen, fail_with=None):
    rank_seen.append(Comm().rank)
    if fail_with is not None:
        raise fail_with
    return {"scene": "demo", "out": "out/demo"}


@pytest.mark.mpi(min_size=2)
def test_every_rank_gets_rank_0s_result():
    comm, seen = Comm(), []
    assert comm.root_verdict(_judged_on, seen) == {"scene": "demo", "out": "out/demo"}
    assert seen == ([0] if comm.rank == 0 else [])  # decided once, on rank 0


@pytest.mark.mpi(min_size=2)
def test_every_rank_raises_rank_0s_error():
    comm, seen = Comm(), []
    with pytest.raises(InputError, match=r"^--out x: exists and is not a directory$"):
        comm.root_verdict(_judged_on, seen, InputError("--out x: exists and is not a directory"))
    with pytest.raises(PsphError, match="eos.gama: unknown key"):
        from psph.scene import load_scene

        comm.root_verdict(load_scene, "demo", ["eos.gama=3"])
    comm.barrier()  # both ranks are still in step
