"""The XDMF index of a run opens in ParaView through every reader it offers for the file:
pvpython (Debian's `paraview` + `python3-paraview`, `./run setup --paraview`) runs
tests/paraview_probe.py in a subprocess with a timeout, so a reader that crashes fails the test.
Skipped only where pvpython is absent and CI is not "true"."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from psph.io.snapshots import list_steps

ROOT = Path(__file__).resolve().parents[1]
PROBE = Path(__file__).with_name("paraview_probe.py")
# what OpenDataFile picks for .xdmf (the XDMF 3 readers) and the legacy XDMF 2 reader
READERS = ["Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader"]
PVPYTHON = shutil.which("pvpython")

if PVPYTHON is None:
    if os.environ.get("CI") == "true":
        pytest.fail(
            "pvpython not found: CI must have ParaView (./run test installs it under CI=true; "
            "by hand: ./run setup --paraview)",
            pytrace=False,
        )
    pytestmark = pytest.mark.skip(reason="pvpython not found (./run setup --paraview installs it)")


RUNS = {"demo": "0.2", "demo-3d": "0.4"}  # scene -> end time (a few outputs of each)


@pytest.fixture(scope="module", params=list(RUNS))
def run_dir(tmp_path_factory, request):
    out = tmp_path_factory.mktemp("paraview") / request.param
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run(
        [sys.executable, "-m", "psph", request.param, "--end-time", RUNS[request.param], "--out", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return out


def pvpython_environment():
    """pvpython brings its own Python and NumPy: nothing of the test's virtual environment."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if not p.startswith(sys.prefix))
    return env


@pytest.mark.parametrize("reader", READERS)
def test_every_paraview_reader_opens_the_run(run_dir, reader, tmp_path):
    proc = subprocess.run(
        [PVPYTHON, "--force-offscreen-rendering", str(PROBE), reader, str(run_dir / "snapshots.xdmf")],
        cwd=tmp_path,
        env=pvpython_environment(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("PROBE ")]
    assert proc.returncode == 0 and lines, f"{reader} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    seen = json.loads(lines[-1][len("PROBE ") :])

    complete = [s for s in list_steps(run_dir / "snapshots.h5") if s[3]]
    assert len(complete) >= 2
    assert seen["times"] == pytest.approx([time for _, time, _, _ in complete], rel=1e-12, abs=0)
    last = f"Step#{complete[-1][0]}"
    with h5py.File(run_dir / "snapshots.h5", "r") as f:
        axes = [a for a in ("x", "y", "z") if a in f[last]]
        coords = [f[last][a][()] for a in axes]
        fields = set(f[last]) - set(axes)
    assert seen["points"] == len(coords[0])
    assert set(seen["arrays"]) == fields
    # the positions are the particles' own (not a fill value): bounds to float rounding (z = 0 in 2D)
    bounds = [v for c in coords for v in (c.min(), c.max())] + ([0.0, 0.0] if len(axes) == 2 else [])
    assert seen["bounds"] == pytest.approx(bounds, abs=1e-12)
