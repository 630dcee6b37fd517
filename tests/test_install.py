"""How psph is installed and started: the bounded dependencies and their lock, the software
versions a run records, the program's name, and ./run refusing to change the system unasked."""

import json
import os
import platform
import re
import stat
import subprocess
import sys
import tomllib
from pathlib import Path

import h5py
import numba
import numpy
import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements.lock"
# .venv-mpio's source builds need these beside the runtime, test and build-system requirements
MPIO_BUILD_TOOLS = {"cython", "pkgconfig"}


def pyproject():
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)


def pyproject_requirements():
    meta = pyproject()
    text = meta["project"]["dependencies"] + meta["project"]["optional-dependencies"]["test"]
    return [Requirement(r) for r in text + meta["build-system"]["requires"]]


def locked():
    """{name: (version, number of hashes)} from requirements.lock."""
    entries, name = {}, None
    for line in LOCK.read_text().splitlines():
        match = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)", line)
        if match:
            name = canonicalize_name(match.group(1))
            entries[name] = [match.group(2), 0]
        elif name and line.strip().startswith("--hash=sha256:"):
            entries[name][1] += 1
    return {k: tuple(v) for k, v in entries.items()}


# ------------------------------------------------------------------ pyproject.toml and the lock


def test_every_dependency_is_bounded_and_locked_at_a_version_inside_its_range():
    lock = locked()
    for req in pyproject_requirements():
        spec = {s.operator for s in req.specifier}
        assert ">=" in spec, f"{req}: no tested lower bound"
        if req.name != "setuptools":  # the build backend: only a lower bound
            assert "<" in spec, f"{req}: no upper bound"
        name = canonicalize_name(req.name)
        assert name in lock, f"{req.name} is in pyproject.toml but not in requirements.lock (./run lock)"
        version, hashes = lock[name]
        assert req.specifier.contains(version, prereleases=True), f"lock has {req.name}=={version}, outside {req}"
        assert hashes >= 1, f"{req.name}: no hash in the lock"
    for tool in MPIO_BUILD_TOOLS:
        assert tool in lock, f"{tool} (needed by ./run setup --parallel-hdf5) missing from the lock"
    # every locked package (dependencies of dependencies too) is pinned with its hashes
    assert all(hashes >= 1 for _, hashes in lock.values())


def test_the_lock_is_what_this_environment_runs():
    """./run setup installed .venv from the lock: the versions imported here are the locked ones."""
    mode = Path(sys.prefix, ".psph-setup-mode")
    if not mode.is_file() or mode.read_text().strip() != "lock":
        pytest.skip("this environment was not installed from the lock by ./run setup")
    lock = locked()
    import mpi4py

    for module in (numpy, numba, h5py, mpi4py, pytest):
        name = canonicalize_name(module.__name__)
        assert module.__version__ == lock[name][0], (
            f"{name} {module.__version__} is installed but the lock has {lock[name][0]}: run ./run setup"
        )


def test_supported_python_range_holds_this_interpreter():
    req = Requirement("python" + pyproject()["project"]["requires-python"])
    assert req.specifier.contains(platform.python_version())


# ------------------------------------------------------------------ versions a run records


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("versions") / "demo"
    proc = subprocess.run(
        [sys.executable, "-m", "psph", "demo", "--end-time", "0.05", "--no-progress", "--no-plot", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    assert proc.returncode == 0, proc.stderr
    return out


def this_stack():
    import mpi4py

    return dict(
        python=platform.python_version(),
        numpy=numpy.__version__,
        numba=numba.__version__,
        mpi4py=mpi4py.__version__,
        h5py=h5py.version.version,
        hdf5=h5py.version.hdf5_version,
    )


def test_run_json_records_the_software_stack(short_run):
    versions = json.loads((short_run / "run.json").read_text())["versions"]
    assert set(versions) == {"python", "numpy", "numba", "mpi4py", "mpi", "h5py", "hdf5"}
    assert {k: v for k, v in versions.items() if k != "mpi"} == this_stack()
    assert re.search(r"\d+\.\d+", versions["mpi"]) and "\n" not in versions["mpi"]  # e.g. "MPICH Version: 5.0.2"


def test_snapshot_root_attributes_record_the_same_stack(short_run):
    versions = json.loads((short_run / "run.json").read_text())["versions"]
    with h5py.File(short_run / "snapshots.h5", "r") as f:
        recorded = {k[: -len("_version")]: f.attrs[k] for k in f.attrs if k.endswith("_version")}
    assert recorded.pop("psph")
    assert recorded == versions


# ------------------------------------------------------------------ the program's name


@pytest.mark.parametrize(
    "command,name",
    [([sys.executable, "-m", "psph"], "python -m psph"), ([str(Path(sys.executable).with_name("psph"))], "psph")],
)
def test_help_names_the_program_as_it_was_started(command, name):
    if not Path(command[0]).exists():
        pytest.skip("no psph console script next to this interpreter")
    proc = subprocess.run(command + ["--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: {name} "), proc.stdout[:200]


# ------------------------------------------------------------------ ./run changes the system only when asked


def test_case_mpio_without_its_venv_names_the_set_up_command_and_installs_nothing(tmp_path):
    """With no .venv-mpio, ./run case --mpio stops with what is missing and how to install it;
    apt-get (and sudo, pip) are stand-ins on PATH that record any call."""
    calls = tmp_path / "calls"
    fake = tmp_path / "bin"
    fake.mkdir()
    for tool in ("apt-get", "apt", "sudo", "pip", "pip3"):
        script = fake / tool
        script.write_text(f'#!/bin/sh\necho {tool} "$@" >> {calls}\nexit 1\n')
        script.chmod(script.stat().st_mode | stat.S_IXUSR)
    missing = tmp_path / "no-venv-mpio"
    env = dict(os.environ, PATH=f"{fake}{os.pathsep}{os.environ['PATH']}", PSPH_MPIO_VENV=str(missing))
    env.pop("CI", None)
    proc = subprocess.run(
        ["bash", str(ROOT / "run"), "case", "--mpio", "--end-time", "0.01"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode != 0
    assert "./run setup --parallel-hdf5" in proc.stderr and str(missing) in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not calls.exists(), calls.read_text()
    assert not missing.exists()
