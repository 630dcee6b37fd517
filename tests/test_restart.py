"""Restart (`python -m psph CASE --restart OUT`), crash-safe snapshot appends and the XDMF index.

A run stopped after K outputs and restarted must reach the uninterrupted run's final state
bit for bit, on the same or another number of ranks; interrupted or damaged files must be
skipped or reported, never crash a restart.
"""

import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from psph.errors import InputError
from psph.io.diagnostics import read_diagnostics
from psph.io.restart import RESTORED_FIELDS, load_restart
from psph.io.snapshots import list_steps, read_snapshot
from psph.parallel import Comm
from psph.scene import load_scene
from psph.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]

# Small heated box with strong gravity: motion, heat, walls and a binding CFL limit.
BOX = textwrap.dedent("""\
    name = "restart-box"
    [domain]
    size = [0.2, 0.2]
    [particles]
    dx = 0.02
    [initial]
    T = 60.0
    [walls]
    left = { type = "fixed", T = 80.0 }
    right = { type = "fixed", T = 40.0 }
    [eos]
    law = "energy"
    c0_sq = 0.05
    gamma = 4.0
    [physics]
    gravity = [0.0, -0.01]
    [time]
    end = 6.0
    output_interval = 1.5
    """)


def env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))


def psph(*args, np_=1, timeout=300):
    cmd = [sys.executable, "-m", "psph", *map(str, args)]
    if np_ > 1:
        mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or "mpiexec"
        cmd = [mpiexec, "-n", str(np_)] + cmd
    return subprocess.run(cmd, cwd=ROOT, env=env(), capture_output=True, text=True, timeout=timeout)


def run(scene_path, out, overrides=(), restart=False):
    scene = load_scene(str(scene_path), list(overrides))
    point = load_restart(out) if restart else None
    sim = Simulation(scene, Comm(), out_dir=str(out), restart=point)
    sim.run()
    return sim


def assert_same_final_state(a_dir, b_dir):
    a, _ = read_snapshot(os.path.join(a_dir, "snapshots.h5"))
    b, _ = read_snapshot(os.path.join(b_dir, "snapshots.h5"))
    assert sorted(a) == sorted(b)
    for name in a:
        assert np.array_equal(a[name], b[name]), f"{name} differs after restart"
    steps_a = list_steps(os.path.join(a_dir, "snapshots.h5"))
    steps_b = list_steps(os.path.join(b_dir, "snapshots.h5"))
    assert steps_a == steps_b  # same output indices, times, step numbers, all complete


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    """The scene file, an uninterrupted run and a run stopped after 2 outputs (t = 3 s)."""
    base = tmp_path_factory.mktemp("restart")
    scene = base / "box.toml"
    scene.write_text(BOX)
    run(scene, base / "full")
    run(scene, base / "stopped", ["time.end=3.0"])
    return base, scene


def stopped_copy(box, name):
    base, _ = box
    target = base / name
    shutil.copytree(base / "stopped", target)
    return target


def test_snapshots_carry_the_restart_fields(box):
    base, _ = box
    fields, attrs = read_snapshot(base / "stopped" / "snapshots.h5")
    for name in RESTORED_FIELDS:
        assert name in fields
    assert len(attrs["dt_limits"]) == 4


def test_restart_reaches_the_uninterrupted_state_bitwise(box):
    base, scene = box
    out = stopped_copy(box, "serial")
    sim = run(scene, out, restart=True)
    assert sim.steps_run > 0
    assert_same_final_state(base / "full", out)
    diag = read_diagnostics(out / "diagnostics.csv")
    full = read_diagnostics(base / "full" / "diagnostics.csv")
    assert list(diag["step"]) == list(full["step"])  # one row per output, none repeated
    assert np.array_equal(diag["time"], full["time"])


def test_restart_on_two_ranks_reaches_the_same_state(box):
    base, scene = box
    out = stopped_copy(box, "two-ranks")
    result = psph(scene, "--restart", out, "--no-progress", "--no-plot", np_=2)
    assert result.returncode == 0, result.stderr
    assert "restart from" in result.stdout and "Step#2" in result.stdout
    assert_same_final_state(base / "full", out)
    with h5py.File(out / "snapshots.h5", "r") as f:
        assert int(f.attrs["ranks"]) == 2


@pytest.mark.parametrize(
    "options",
    [["particles.density=continuity", "stabilisers.delta_sph=0.1"], ["stabilisers.shifting=0.5"]],
    ids=["continuity+delta", "shifting"],
)
@pytest.mark.slow
def test_restart_with_stabilisers_is_bitwise(box, tmp_path, options):
    """n evolved by the continuity equation (and its rate), shifted positions: all restored."""
    from psph.errors import SceneError

    _, scene = box
    try:
        load_scene(str(scene), options)
    except SceneError as exc:
        pytest.skip(f"this build has no {options[0]}: {exc}")
    full, part = tmp_path / "full", tmp_path / "part"
    run(scene, full, options)
    run(scene, part, options + ["time.end=3.0"])
    run(scene, part, options, restart=True)
    assert_same_final_state(full, part)


def test_a_two_rank_run_restarts_on_one_rank(box, tmp_path):
    base, scene = box
    out = tmp_path / "from-two"
    result = psph(scene, "--end-time", 3.0, "--out", out, "--no-progress", "--no-plot", np_=2)
    assert result.returncode == 0, result.stderr
    run(scene, out, restart=True)
    assert_same_final_state(base / "full", out)


def restarted_halfway(tmp_path, scene, coarse, first_part):
    """An uninterrupted run and one stopped after `first_part` then restarted: the same final state."""
    full, part = tmp_path / "full", tmp_path / "part"
    run(scene, full, coarse)
    run(scene, part, coarse[:1] + first_part)
    run(scene, part, coarse, restart=True)
    assert_same_final_state(full, part)
    return full, part


def test_restart_of_a_conduction_only_run(tmp_path):
    coarse = ["particles.dx=0.01", "time.end=6.0", "time.output_interval=2.0"]
    restarted_halfway(tmp_path, "solid-conduction", coarse, ["time.end=2.0", "time.output_interval=2.0"])


def test_restart_continues_the_heat_ledger(tmp_path):
    """A scene that books its heat (a convective wall) restarts bitwise, its ledger where it was."""
    from psph.io import read_diagnostics

    coarse = ["particles.dx=0.01", "time.end=72.0", "time.output_interval=36.0"]
    full, part = restarted_halfway(tmp_path, "cooling-slab", coarse, ["time.end=36.0", "time.output_interval=36.0"])
    a, b = read_diagnostics(full / "diagnostics.csv"), read_diagnostics(part / "diagnostics.csv")
    assert a["heat_in_left"][-1] < 0 and b["heat_in_left"][-1] == pytest.approx(a["heat_in_left"][-1], rel=1e-9)
    stored = b["internal_energy"][-1] - b["internal_energy"][0]
    assert stored == pytest.approx(b["heat_in_left"][-1], rel=1e-9)


@pytest.mark.slow
def test_restart_of_a_periodic_flow_crossing_the_seam(tmp_path):
    """The restored particles are wrapped and their images rebuilt exactly as in the running flow."""
    scene = "poiseuille"
    fast = [
        "particles.dx=1e-4",
        "eos.c0=2.5e-2",
        "physics.gravity=[2e-3, 0.0]",
        "time.end=3.0",
        "time.output_interval=1.0",
    ]
    full, part = tmp_path / "full", tmp_path / "part"
    run(scene, full, fast)
    run(scene, part, fast + ["time.end=2.0"])
    run(scene, part, fast, restart=True)
    assert_same_final_state(full, part)


def test_an_interrupted_step_is_skipped_by_reading_and_by_restart(box):
    base, scene = box
    out = stopped_copy(box, "interrupted")
    h5 = out / "snapshots.h5"
    with h5py.File(h5, "a") as f:  # Step#2 as a write cut short leaves it: no `complete`
        del f["Step#2"].attrs["complete"]
    _, attrs = read_snapshot(h5)
    assert attrs["index"] == 1
    point = load_restart(out)
    assert (point.index, point.time) == (1, 1.5)
    run(scene, out, restart=True)
    assert_same_final_state(base / "full", out)


def test_a_damaged_file_is_a_clear_error_naming_it(box, tmp_path):
    base, scene = box
    missing = tmp_path / "nothing-here"
    with pytest.raises(InputError, match="nothing-here/snapshots.h5: no such snapshot file"):
        load_restart(missing)
    truncated = stopped_copy(box, "truncated")
    h5 = truncated / "snapshots.h5"
    with open(h5, "r+b") as f:
        f.truncate(os.path.getsize(h5) // 2)
    with pytest.raises(InputError, match=str(h5)):
        load_restart(truncated)
    garbage = stopped_copy(box, "garbage")
    (garbage / "snapshots.h5").write_bytes(b"not an HDF5 file at all" * 100)
    with pytest.raises(InputError, match="not an HDF5 file"):
        load_restart(garbage)
    # on the command line: exit 2, one line naming the file, no traceback
    result = psph(scene, "--restart", truncated, "--no-progress", "--no-plot")
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("psph: error: ") and str(h5) in result.stderr
    assert "Traceback" not in result.stderr


def test_restart_with_a_different_scene_is_refused(box):
    out = stopped_copy(box, "other-scene")
    with pytest.raises(InputError, match="particles but this scene makes"):
        run(box[1], out, ["particles.dx=0.025"], restart=True)


# ---------------------------------------------------------------- crash-safe writes
# (killing the writer at random moments: tests/test_faults.py)


def test_what_a_killed_write_leaves_is_ignored_by_reading_and_by_restart(box):
    """A write killed part-way leaves only temporary files; the index still names complete steps."""
    base, scene = box
    out = stopped_copy(box, "leftovers")
    (out / "snapshots.d" / ".step-000003.h5.tmp").write_bytes(b"\x89HDF half a step")
    (out / ".snapshots.h5.tmp").write_bytes(b"half an index")
    assert [s[0] for s in list_steps(out / "snapshots.h5")] == [0, 1, 2]
    run(scene, out, restart=True)
    assert_same_final_state(base / "full", out)
    assert not (out / "snapshots.d" / ".step-000003.h5.tmp").exists()


def test_a_moved_run_directory_restarts(box, tmp_path):
    base, scene = box
    out = stopped_copy(box, "to-move")
    moved = tmp_path / "elsewhere"
    shutil.move(str(out), str(moved))
    run(scene, moved, restart=True)
    assert_same_final_state(base / "full", moved)


# ---------------------------------------------------------------- XDMF index


def test_every_run_writes_an_xdmf_index_of_its_snapshots(box):
    base, _ = box
    out = base / "full"
    xdmf = out / "snapshots.xdmf"
    assert xdmf.is_file()
    root = ET.parse(xdmf).getroot()
    grids = root.findall("./Domain/Grid/Grid")
    complete = [s for s in list_steps(out / "snapshots.h5") if s[3]]
    assert len(grids) == len(complete)
    with h5py.File(out / "snapshots.h5", "r") as f:
        for grid, (index, time, _, _) in zip(grids, complete):
            assert float(grid.find("Time").get("Value")) == time
            items = grid.findall(".//DataItem")
            names = {a.get("Name") for a in grid.findall("Attribute")}
            assert {"T", "p", "rho", "vx", "vy", "U", "m", "id", "kind"} <= names
            for item in items:
                file_name, _, dataset = item.text.strip().partition(":")
                assert (out / file_name).is_file()
                with h5py.File(out / file_name, "r") as g:
                    assert dataset in g, dataset
                    assert item.get("Dimensions") == " ".join(map(str, g[dataset].shape))
            n = int(grid.find("Topology").get("NumberOfElements"))
            assert n == f[f"Step#{index}/x"].shape[0]


def _written_by_an_older_version(box, name):
    """A stopped run whose stored scene lacks stabilisers.artificial_viscosity, as files written
    before that key existed do."""
    out = stopped_copy(box, name)
    with h5py.File(out / "snapshots.h5", "r+") as f:
        text = f.attrs["scene"]
        text = text.decode() if isinstance(text, bytes) else str(text)
        lines = [line for line in text.splitlines() if not line.startswith("artificial_viscosity")]
        assert len(lines) == len(text.splitlines()) - 1
        f.attrs["scene"] = "\n".join(lines) + "\n"
    return out


def test_a_run_written_before_a_key_existed_restarts_with_its_default(box):
    base, scene = box
    out = _written_by_an_older_version(box, "older-version")
    run(scene, out, restart=True)
    assert_same_final_state(base / "full", out)


def test_a_key_added_since_is_still_checked_against_its_default(box):
    _, scene = box
    out = _written_by_an_older_version(box, "older-version-changed")
    with pytest.raises(InputError, match=r"stabilisers.artificial_viscosity: 0.05 here but 0 in the run"):
        run(scene, out, ["stabilisers.artificial_viscosity=0.05"], restart=True)
