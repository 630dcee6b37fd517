"""A rank that fails must end the whole MPI job quickly, with a non-zero exit naming the rank.

Serial test: it launches `mpiexec -n 2 python -c SCRIPT` itself ($PSPH_MPIEXEC, else the
mpiexec next to the interpreter). The script makes one stage raise on one rank only, then
runs the demo through psph.cli.main, whose crash path must call comm.abort: without it the
other rank would wait forever inside a halo exchange or a reduction.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEADLINE = 30.0  # seconds; a hang is the failure this test exists to catch

SCRIPT = textwrap.dedent("""
    import sys
    from mpi4py import MPI
    import importlib
    rank, stage, after, out = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), sys.argv[4]
    if MPI.COMM_WORLD.Get_rank() == rank:
        module, name = stage.split(":")
        cls = getattr(importlib.import_module(module), name)
        original, calls = cls.run, [0]
        def failing(self, s):
            calls[0] += 1
            if calls[0] > after:
                raise RuntimeError(f"injected failure in {stage} on rank {rank}")
            return original(self, s)
        cls.run = failing
    from psph.cli import main
    sys.exit(main(["demo", "--out", out, "--no-progress", "--no-plot", "--end-time", "2"]))
""")


def mpiexec():
    path = os.environ.get("PSPH_MPIEXEC") or os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if not os.access(path, os.X_OK):
        pytest.skip(f"no mpiexec at {path}")
    return path


def run_job(args, tmp_path):
    env = dict(
        os.environ,
        OMP_NUM_THREADS="1",
        NUMBA_NUM_THREADS="1",
        PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
    )
    cmd = [mpiexec(), "-n", "2", sys.executable, "-c", SCRIPT, *map(str, args), str(tmp_path / "out")]
    t0 = time.monotonic()
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = proc.communicate(timeout=DEADLINE)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the job we started: mpiexec and its ranks
        out, err = proc.communicate()
        pytest.fail(f"the 2-rank job still ran after {DEADLINE:.0f} s (a rank is left waiting)\nstderr:\n{err[-3000:]}")
    return proc.returncode, time.monotonic() - t0, out, err


@pytest.mark.parametrize(
    "rank, stage, after",
    [
        (1, "psph.effects.rates:Rates", 5),  # mid-run, on the rank that does no I/O
        (0, "psph.effects.rates:Rates", 5),  # mid-run, on the rank that writes snapshots and the run log
        (1, "psph.effects.density:Density", 0),  # in the setup stages, inside Simulation()
    ],
    ids=["rank1-mid-run", "rank0-mid-run", "rank1-setup"],
)
def test_failing_rank_ends_the_job(rank, stage, after, tmp_path):
    code, seconds, out, err = run_job((rank, stage, after), tmp_path)
    assert code == 1, f"exit {code}; stderr:\n{err[-3000:]}"
    assert f"psph: rank {rank} failed with an unexpected error" in err, err[-3000:]
    assert f"RuntimeError: injected failure in {stage} on rank {rank}" in err
    assert seconds < DEADLINE
