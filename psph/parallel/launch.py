"""Re-running a psph command on N ranks from a plain process (`study --np N`, the bench's 2-rank job).

The launcher must belong to the MPI that mpi4py was built against: $PSPH_MPIEXEC if set, else
the `mpiexec` next to the Python executable (the PyPI mpich wheel puts it in the venv's bin).
"""

import os
import subprocess
import sys

from psph.errors import PsphError


def mpiexec_path():
    env = os.environ.get("PSPH_MPIEXEC")
    if env:
        return env if os.access(env, os.X_OK) else None
    path = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    return path if os.access(path, os.X_OK) else None


def child_environment(extra=None) -> dict:
    """The environment of a re-launched job: one thread per rank, this psph first on the path."""
    import psph

    root = os.path.dirname(os.path.dirname(os.path.abspath(psph.__file__)))
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", **(extra or {}))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def command(ranks: int, psph_args) -> list:
    """`mpiexec -n ranks python -m psph ARGS`; a PsphError if there is no matching mpiexec."""
    mpiexec = mpiexec_path()
    if mpiexec is None:
        raise PsphError(
            f"--np {ranks}: no mpiexec next to {sys.executable} (and $PSPH_MPIEXEC not set); "
            f"run `mpiexec -n {ranks} python -m psph ...` yourself, or use --np 1"
        )
    return [mpiexec, "-n", str(ranks), sys.executable, "-m", "psph", *psph_args]


def without_option(argv, name) -> list:
    """argv without `name VALUE` / `name=VALUE`."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == name:
            skip = True
        elif not a.startswith(name + "="):
            out.append(a)
    return out


def rerun(ranks: int, argv) -> int:
    """Run this command line again on `ranks` ranks (output streams through); its exit code."""
    return subprocess.run(command(ranks, without_option(argv, "--np")), env=child_environment()).returncode
