"""The paper's problems as built-in scenes (Figs. 1-4) and the qualitative findings on coarse runs.

Peacock & Holmes (2014): a pipe at 80 C in 40 C fluid (Fig. 1), a Rayleigh-Benard split along
y = 0.6 + 0.2 sin(-pi x) (Fig. 2) and the heated box swept over gamma and c0^2 (Figs. 3, 4).
Coarse versions run here (20-25 particles across); the measures are those of the sweep and
compare-eos commands (psph.studies.sweep.fluid_measures).
"""

import csv
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from psph.errors import SceneError
from psph.io.snapshots import list_steps, read_snapshot
from psph.scene import list_builtin, load_scene
from psph.scene.layout import build_layout
from psph.studies.compare import law_scenes
from psph.studies.sweep import fluid_measures, sweep_axis

ROOT = Path(__file__).resolve().parents[1]
PAPER_FLUID = dict(rho0=1000.0, mu=0.001, cp=4181.0, kappa=50.0)


def env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))


def psph(*args, np_=1, timeout=300):
    cmd = [sys.executable, "-m", "psph", *map(str, args)]
    if np_ > 1:
        mpiexec = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or "mpiexec"
        cmd = [mpiexec, "-n", str(np_)] + cmd
    return subprocess.run(cmd, cwd=ROOT, env=env(), capture_output=True, text=True, timeout=timeout)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def series(h5, measure):
    """A measure of every complete snapshot of a run, in time order."""
    return [fluid_measures(read_snapshot(h5, i)[0])[measure] for i, _, _, ok in list_steps(h5) if ok]


# ------------------------------------------------------------------ the scenes


def test_the_paper_scenes_are_built_in():
    names = {name for name, _ in list_builtin()}
    assert {"solid-conduction", "pipe", "rayleigh-benard", "heated-box"} <= names
    result = psph("list")
    assert result.returncode == 0
    for name in ("pipe", "rayleigh-benard", "heated-box"):
        assert name in result.stdout


@pytest.mark.parametrize("name", ["pipe", "rayleigh-benard", "heated-box"])
def test_paper_fluid_eos_and_gravity(name):
    sc = load_scene(name)
    for key, value in PAPER_FLUID.items():
        assert sc["material"][key] == value
    assert sc["eos"] == {"law": "energy", "c0_sq": 0.05, "gamma": 4.0}
    assert sc["physics"]["gravity"] == [0.0, -0.001]
    assert sc["physics"]["motion"] and sc["physics"]["conduction"]


def test_pipe_scene_is_fig_1():
    sc = load_scene("pipe")
    (body,) = sc["bodies"]
    assert body["radius"] == 0.1 and body["T"] == 80.0
    assert sc["initial"]["T"] == 40.0 and sc["initial"]["regions"] == []
    assert all(sc["walls"][s]["type"] == "adiabatic" for s in ("left", "right", "bottom", "top"))
    Lx, Ly = sc["domain"]["size"]
    (cx, cy), R = body["center"], body["radius"]
    assert R < cx < Lx - R and R < cy < Ly - R  # the pipe lies inside the enclosure
    text = (ROOT / "psph" / "scene" / "builtin" / "pipe.toml").read_text()
    assert "Enclosure" in text and "1 m x 1 m" in text  # the chosen size and why
    lay = build_layout(sc)
    assert lay.count(2) > 0  # body particles exist


def test_rayleigh_benard_scene_is_fig_2():
    sc = load_scene("rayleigh-benard")
    assert sc["domain"]["size"] == [1.0, 1.0]
    (region,) = sc["initial"]["regions"]
    assert (region["shape"], region["a"], region["b"], region["side"], region["T"]) == (
        "sinusoid",
        0.6,
        0.2,
        "below",
        80.0,
    )
    assert region["k"] == pytest.approx(-math.pi, rel=1e-15)
    assert sc["initial"]["T"] == 40.0
    P = build_layout(sc).initial
    fluid = P["kind"] == 0
    x, y, T = P["x"][fluid], P["y"][fluid], P["T"][fluid]
    below = y < 0.6 + 0.2 * np.sin(-np.pi * x)
    assert np.all(T[below] == 80.0) and np.all(T[~below] == 40.0)
    assert 0.4 < below.mean() < 0.6


def test_heated_box_runs_to_500_s():
    sc = load_scene("heated-box")
    assert sc["time"]["end"] == 500.0
    assert (sc["walls"]["left"]["T"], sc["walls"]["right"]["T"], sc["initial"]["T"]) == (80.0, 40.0, 60.0)


@pytest.mark.parametrize(
    "name,dx,end",
    [
        ("pipe", 0.04, 20.0),
        ("rayleigh-benard", 0.04, 20.0),
        ("heated-box", 0.05, 20.0),
        ("solid-conduction", 0.01, 4.0),
    ],
)
@pytest.mark.slow
def test_scene_runs_on_two_ranks(tmp_path, name, dx, end):
    """Coarse and short: the full-size runs are the README figures (docs/FIGURES.md)."""
    out = tmp_path / name
    result = psph(
        name, "--set", f"particles.dx={dx}", "--end-time", end, "--out", out, "--no-progress", "--no-plot", np_=2
    )
    assert result.returncode == 0, result.stdout + result.stderr
    steps = list_steps(out / "snapshots.h5")
    assert steps[-1][1] == end and all(s[3] for s in steps)
    assert (out / "snapshots.xdmf").is_file()


# ------------------------------------------------------------------ the sweeps (Figs. 3 and 4)


def test_the_sweep_axis_is_the_one_set_with_commas():
    fixed, key, values = sweep_axis(["eos.c0_sq=0.01", "eos.gamma=1,2,4,7", "physics.gravity=[0.0,-0.001]"], [])
    assert key == "eos.gamma" and values == ["1", "2", "4", "7"]
    assert fixed == ["eos.c0_sq=0.01", "physics.gravity=[0.0,-0.001]"]
    assert sweep_axis([], ["eos.c0_sq=0.01,0.05"])[1:] == ("eos.c0_sq", ["0.01", "0.05"])
    from psph.errors import PsphError

    with pytest.raises(PsphError, match="only one key"):
        sweep_axis(["eos.gamma=1,2", "eos.c0_sq=0.01,0.05"], [])
    with pytest.raises(PsphError, match="no sweep axis"):
        sweep_axis(["eos.gamma=1"], [])


# Coarse heated box (20 x 20 fluid particles). gamma = 1, whose compressed bottom rows need the
# impermeable walls, has its own test: tests/stability/test_stability_stratified_wall.py.
COARSE_BOX = ["--set", "particles.dx=0.05", "--set", "time.output_interval=5", "--end-time", "60"]


def sweep(tmp_path, *args):
    out = tmp_path / "sweep"
    result = psph("sweep", "heated-box", *COARSE_BOX, *args, "--out", out, "--no-progress")
    assert result.returncode == 0, result.stdout + result.stderr
    rows = read_csv(out / "sweep.csv")
    assert (out / "sweep.png").stat().st_size > 10_000
    for row in rows:
        assert row["status"] == "ok", row
        assert (out / row["variant"] / "snapshots.h5").is_file()
    return out, rows


def time_mean(out, variant, measure):
    """Mean of a measure over the outputs after t = 0 (the box sloshes as it settles)."""
    return float(np.mean(series(out / variant / "snapshots.h5", measure)[1:]))


@pytest.mark.slow
def test_larger_gamma_limits_compression(tmp_path):
    """Fig. 3: the greater gamma, the less the fluid compresses (max |rho/rho0 - 1| falls)."""
    out, rows = sweep(tmp_path, "--set", "physics.gravity=[0.0,-0.0005]", "--set", "eos.gamma=2,4,7")
    assert [r["value"] for r in rows] == ["2", "4", "7"]
    final = [float(r["rho_err_max"]) for r in rows]
    mean = [time_mean(out, r["variant"], "rho_err_max") for r in rows]
    assert final[0] > final[1] > final[2], final
    assert mean[0] > 1.5 * mean[1] > 1.5 * 1.2 * mean[2], mean


@pytest.mark.slow
def test_small_c0_sq_lets_gravity_compact_the_fluid(tmp_path):
    """Fig. 4: with a small c0^2 the pressure is too weak against gravity and the fluid packs at
    the bottom: denser bottom than top, lower centre of mass."""
    out, rows = sweep(tmp_path, "--sweep", "eos.c0_sq=0.03,0.1,0.3")
    ratio = [time_mean(out, r["variant"], "rho_bottom_top") for r in rows]
    height = [time_mean(out, r["variant"], "y_mass") for r in rows]
    assert ratio[0] > ratio[1] > ratio[2] > 1.0, ratio
    assert ratio[0] - 1 > 2 * (ratio[1] - 1), ratio
    assert height[0] < height[1] < height[2] < 0.5, height


# ------------------------------------------------------------------ buoyancy: energy EOS vs Morris


def compare(tmp_path, scene, *sets, end):
    out = tmp_path / "cmp"
    args = [a for s in sets for a in ("--set", s)]
    result = psph(
        "compare-eos", scene, "--laws", "morris,energy", *args, "--end-time", end, "--out", out, "--no-progress"
    )
    assert result.returncode == 0, result.stdout + result.stderr
    rows = {r["law"]: r for r in read_csv(out / "compare-eos.csv")}
    assert set(rows) == {"morris", "energy"} and all(r["status"] == "ok" for r in rows.values())
    assert (out / "compare-eos.png").is_file()
    return {law: series(out / law / "snapshots.h5", "centre_of_heat") for law in rows}


def test_compare_eos_gives_each_law_its_parameters():
    scenes = law_scenes("pipe", ["particles.dx=0.05"], ["morris", "tait", "energy"])
    c = math.sqrt(4.0 * 0.05 * 40.0 / 1000.0)  # the energy law's sound speed sqrt(gamma c0_sq T0 / rho0)
    assert scenes["morris"]["eos"] == {"law": "morris", "c0": c, "p_background": 0.0}
    assert scenes["tait"]["eos"] == {"law": "tait", "c0": c, "gamma": 7.0, "p_background": 0.0}
    assert scenes["energy"]["eos"] == {"law": "energy", "c0_sq": 0.05, "gamma": 4.0}
    given = law_scenes("pipe", ["eos.c0=0.3", "eos.gamma=2"], ["tait", "energy"])
    assert given["tait"]["eos"]["c0"] == 0.3 and given["tait"]["eos"]["gamma"] == 2.0
    assert given["energy"]["eos"]["gamma"] == 2.0
    assert all(sc["particles"]["dx"] == 0.05 for sc in scenes.values())


def test_compare_eos_takes_every_law_of_the_registry():
    from psph.physics import eos
    from psph.studies.compare import parse_laws

    assert parse_laws(",".join(eos.REGISTRY)) == list(eos.REGISTRY)
    # a law's required key that no rule supplies is named
    with pytest.raises(SceneError, match="eos.heat_capacity_ratio: law 'stiffened' needs it"):
        law_scenes("pipe", ["particles.dx=0.05"], ["stiffened"])
    stiff = ["eos.heat_capacity_ratio=1.4", "eos.cv=718.0", "eos.p_inf=0.0", "eos.beta=2e-4", "eos.T0=40.0"]
    scenes = law_scenes("pipe", ["particles.dx=0.05", *stiff], ["stiffened", "expansion", "morris"])
    assert scenes["stiffened"]["eos"] == {"law": "stiffened", "heat_capacity_ratio": 1.4, "cv": 718.0, "p_inf": 0.0}
    c = scenes["morris"]["eos"]["c0"]
    assert scenes["expansion"]["eos"] == {"law": "expansion", "c0": c, "beta": 2e-4, "T0": 40.0, "p_background": 0.0}
    # c0 and p_background carry over from a scene under another law that has them
    tait = str(ROOT / "tests" / "stability" / "scenes" / "gamma7-tait.toml")
    own = load_scene(tait)["eos"]
    assert law_scenes(tait, [], ["morris"])["morris"]["eos"] == {
        "law": "morris",
        "c0": own["c0"],
        "p_background": own["p_background"],
    }


@pytest.mark.slow
def test_hot_fluid_overturns_with_the_energy_eos_only(tmp_path):
    """Fig. 2 coarse: under the energy law the hot lower fluid rises (its centre of heat climbs);
    under Morris temperature does not enter the pressure and the split only diffuses.
    (Morris gets a background pressure: with p = c0^2 (rho - rho0) alone the rarefied top goes
    into tension and particles clump and leave the box.)"""
    coh = compare(
        tmp_path, "rayleigh-benard", "particles.dx=0.05", "eos.p_background=2.0", "time.output_interval=25", end=300.0
    )
    rise = {law: s[-1] - s[1] for law, s in coh.items()}
    # measured 0.076 (0.105 before the viscous lattice calibration, psph.physics.momentum: the
    # overturning is a slow instability whose pace a 1 % change of viscosity shifts)
    assert rise["energy"] > 0.06, coh
    assert coh["energy"][-1] > coh["energy"][-2] > coh["energy"][-3], coh  # still climbing at the end
    assert rise["morris"] < 0.01, coh


@pytest.mark.slow
def test_hot_fluid_rises_from_the_pipe_with_the_energy_eos_only(tmp_path):
    """Fig. 1 coarse: the centre of heat climbs above the pipe under the energy law and sinks
    under Morris. (A weak effect at this resolution: about +0.014 m against -0.011 m in 250 s.)"""
    coh = compare(tmp_path, "pipe", "particles.dx=0.04", "eos.p_background=2.0", "time.output_interval=50", end=300.0)
    energy, morris = coh["energy"][1:], coh["morris"][1:]  # from t = 50 s: the hot half is defined
    assert energy[-1] - energy[0] > 0.008, coh
    assert sum(b > a for a, b in zip(energy, energy[1:])) >= len(energy) - 2, coh  # rising, not noise
    assert morris[-1] - morris[0] < 0.003, coh
    assert (energy[-1] - energy[0]) - (morris[-1] - morris[0]) > 0.015, coh


@pytest.mark.slow
def test_hot_fluid_rises_from_the_heated_wall_with_the_energy_eos_only(tmp_path):
    coh = compare(
        tmp_path, "heated-box", "particles.dx=0.05", "eos.p_background=2.0", "time.output_interval=50", end=300.0
    )
    energy, morris = coh["energy"][1:], coh["morris"][1:]
    assert energy[-1] - energy[0] > 0.03, coh
    assert morris[-1] - morris[0] < 0.01, coh


# ------------------------------------------------------------------ eq. (4): the time-step constant


@pytest.mark.slow
def test_dtconst_finds_the_conduction_constant(tmp_path):
    """The paper's search for the constant of eq. 4 on its solid conduction problem: the value it
    uses (0.25) is stable and converged here; a constant of 1 is not stable."""
    out = tmp_path / "dtconst"
    result = psph("dtconst", "--constants", "0.1,0.25,1.0", "--end-time", 10, "--out", out, "--no-progress")
    assert result.returncode == 0, result.stdout + result.stderr
    rows = {float(r["constant"]): r for r in read_csv(out / "dtconst.csv")}
    assert rows[0.1]["verdict"] == "converged" and rows[0.25]["verdict"] == "converged", rows
    assert rows[1.0]["verdict"] == "unstable", rows
    assert float(rows[0.1]["err_max"]) < float(rows[0.25]["err_max"])
    assert "largest converged constant 0.25" in result.stdout
    assert (out / "dtconst.png").is_file()


@pytest.mark.slow
def test_study_commands_report_bad_input_plainly():
    for args, message in (
        (("compare-eos", "pipe", "--laws", "morris,ideal-gas"), "--laws: unknown law"),
        (("compare-eos", "pipe", "--set", "eos.law=tait"), "compare-eos chooses the law"),
        (("sweep", "pipe", "--set", "eos.gamma=1,2", "--set", "eos.c0_sq=0.01,0.1"), "only one key can vary"),
        (("sweep", "pipe", "--set", "eos.gamma=1,-2"), "eos.gamma"),
        (("dtconst", "pipe"), "must not move"),
    ):
        result = psph(*args)
        assert result.returncode == 2, (args, result.stderr)
        assert result.stderr.startswith("psph: error: ") and message in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr
