"""The command line as a user meets it (subprocesses of `python -m psph`): the `check`
report of the time-step limits, clear errors for bad scenes, and blow-up handling."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from psph.io.snapshots import list_steps, read_snapshot
from psph.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "tests" / "scenes"


def psph(*args, timeout=300):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run(
        [sys.executable, "-m", "psph", *map(str, args)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# ------------------------------------------------------------------ check: eq. (4) binds


def test_check_reports_the_binding_conduction_limit():
    result = psph("check", "solid-conduction")
    assert result.returncode == 0, result.stderr
    binds = [line for line in result.stdout.splitlines() if "<- binds" in line]
    assert len(binds) == 1, result.stdout
    match = re.match(r"\s*(\w+)\s+([0-9.eE+-]+) s\s+<- binds", binds[0])
    assert match and match.group(1) == "conduction", binds[0]
    sc = load_scene("solid-conduction")
    mat, part = sc["material"], sc["particles"]
    h = part["h_over_dx"] * part["dx"]
    assert h == pytest.approx(6.03e-3, rel=1e-12)  # the paper's smoothing length
    expected = 0.25 * mat["rho0"] * mat["cp"] * h * h / mat["kappa"]
    printed = match.group(2)
    # within 1e-6, or within the rounding of the digits shown if they are fewer
    digits = len(printed.split("e")[0].replace(".", "").lstrip("0"))
    rounding = 0.5 * 10.0 ** (1 - digits)
    assert abs(float(printed) - expected) / expected <= max(1e-6, rounding), (printed, expected)


# ------------------------------------------------------------------ bad scenes

GOOD = (SCENES / "cli-test.toml").read_text()  # a small motionless solid; each BAD differs in one place

BAD = {  # name: (text replaced, replacement, expected message)
    "unknown-key": ("gamma = 7.0", "gama = 7.0", "eos.gama: unknown key, did you mean eos.gamma?"),
    "wrong-type": ("dx = 0.01", 'dx = "abc"', "particles.dx: expected a number, got 'abc'"),
    "negative-kappa": ("kappa = 52.0", "kappa = -1.0", "material.kappa: must be >= 0 (got -1.0)"),
    "dx-larger-than-domain": ("dx = 0.01", "dx = 0.2", "particles.dx: 0.2 m is larger than the domain allows"),
    # the conduction limit here is 0.25 rho cp h^2 / kappa = 0.374 s
    "unstable-fixed-dt": ("end = 1.0", "end = 1.0\ndt = 5.0", "time.dt: 5 s cannot be stable: the conduction limit"),
    "missing-file": (None, None, "no such built-in scene or file"),
}


@pytest.mark.parametrize("command", ["check", "case"])
@pytest.mark.parametrize("problem", list(BAD))
def test_bad_scene_gives_one_clear_error(tmp_path, command, problem):
    old, new, message = BAD[problem]
    path = tmp_path / f"{problem}.toml"
    if old is not None:
        assert old in GOOD
        path.write_text(GOOD.replace(old, new))
    args = ["check", path] if command == "check" else [path, "--out", tmp_path / "out", "--no-progress", "--no-plot"]
    result = psph(*args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr + result.stdout
    errors = [line for line in result.stderr.splitlines() if line.startswith("psph: error:")]
    assert len(errors) == 1, result.stderr
    assert message in errors[0], errors[0]
    assert result.stderr.strip() == errors[0], result.stderr  # nothing but the one line
    assert not (tmp_path / "out").exists()


def test_base_of_the_bad_scenes_is_valid(tmp_path):
    """Each bad scene above differs from a valid one in one place, so its error has one cause."""
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    result = psph("check", path)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert re.search(r"conduction\s+0\.37375 s\s+<- binds", result.stdout), result.stdout


# ------------------------------------------------------------------ blow-up


def test_blow_up_stops_with_exit_3_and_keeps_earlier_snapshots(tmp_path):
    # a fluid at rest under gravity compresses by ~0.4 % as it settles; a density band of
    # +-0.1 % is crossed after a few hundredths of a second, after two snapshots
    out = tmp_path / "out"
    result = psph(
        SCENES / "hydrostatic-tank.toml",
        "--set",
        "checks.density_band=[0.999, 1.001]",
        "--set",
        "material.mu=0.001",
        "--set",
        "time.end=0.1",
        "--set",
        "time.output_interval=0.005",
        "--out",
        out,
        "--no-progress",
        "--no-plot",
    )
    assert result.returncode == 3, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if "blow-up at step" in line]
    assert len(lines) == 1, result.stderr
    msg = lines[0]
    match = re.search(
        r"blow-up at step (\d+) \(t = ([0-9.eE+-]+) s\): (.+?); "
        r"last good snapshot Step#(\d+) kept in (.+)$",
        msg,
    )
    assert match, msg
    step, t, cause, last, where = int(match[1]), float(match[2]), match[3], int(match[4]), match[5]
    assert cause.startswith("density outside the allowed band (checks.density_band)"), cause
    assert Path(where) == out / "snapshots.h5"

    steps = list_steps(out / "snapshots.h5")
    assert [s[0] for s in steps] == list(range(last + 1)) and last >= 1
    assert all(complete for *_, complete in steps)
    assert all(solver_step < step and time < t for _, time, solver_step, _ in steps)
    fields, attrs = read_snapshot(out / "snapshots.h5")
    assert attrs["index"] == last
    assert len(fields["id"]) == 676 and (fields["id"] == sorted(fields["id"])).all()
    earliest, _ = read_snapshot(out / "snapshots.h5", 0)
    assert (earliest["vx"] == 0).all()

    log = json.loads((out / "run.json").read_text())
    assert log["status"] == "blow-up" and log["message"] == msg.removeprefix("psph: ")


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """`python -m psph list | head -0`: the output's reader has gone before the first line, so writing it
    fails (EPIPE); psph stops with 141 (128 + SIGPIPE, as a shell tool ends) and no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "psph", "list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    proc.stdout.close()  # before the interpreter has started: its first write meets a closed pipe
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "Error" not in err, err
