"""Decay of velocity modes in a doubly periodic box (the taylor-green scene, psph.studies.decay): the
Taylor-Green vortex's amplitude decays as exp(-2 nu k^2 t), a shear wave's as exp(-nu k^2 t)
(nu = 0.01 m^2/s, k = 2 pi / 1 m: 0.790 and 0.395 1/s). Measured rates in docs/TAYLOR-GREEN.md."""

import shlex
import subprocess
import sys

import pytest

from psph.parallel import Comm
from psph.scene import load_scene
from psph.simulation import Simulation
from psph.studies.decay import decay


def decay_of(tmp_path, overrides):
    Simulation(load_scene("taylor-green", overrides), Comm(), out_dir=str(tmp_path)).run()
    return decay(str(tmp_path))


def test_shear_wave_decays_at_nu_k2(tmp_path):
    """16 x 16, no stabiliser (the rows slide past each other, the lattice stays a lattice):
    measured -1.9 %, the lattice Laplacian's error at k dx = 2 pi / 16."""
    m = decay_of(
        tmp_path,
        ["particles.dx=0.0625", "initial.velocity_field.kind=shear-wave", "stabilisers.shifting=0", "time.end=1.0"],
    )
    assert m["exact_rate"] == pytest.approx(0.3947842, rel=1e-6)
    assert abs(m["err_rate"]) < 0.03, m
    assert m["err_amplitude"] < 0.01, m


def test_taylor_green_vortex_decays_at_2_nu_k2_coarse(tmp_path):
    """32 x 32 to t = 0.6 s with the scene's shifting (A = 0.1): measured -1.9 %; with the viscosity
    5 % low or high the same run measures -5.6 % and +3.3 % of this rate, outside the 3 % allowed."""
    m = decay_of(tmp_path, ["time.end=0.6", "time.output_interval=0.05"])
    assert m["exact_rate"] == pytest.approx(0.7895684, rel=1e-6)
    assert abs(m["err_rate"]) < 0.03, m
    assert m["err_amplitude"] < 0.02, m


@pytest.mark.slow
def test_taylor_green_vortex_decay_rate_within_2_percent_at_64(tmp_path):
    """64 x 64 to t = 2 s (about 12 000 steps of 4 096 particles): the rate within 2 %."""
    m = decay_of(tmp_path, ["particles.dx=0.015625"])
    assert abs(m["err_rate"]) < 0.02, m
    assert m["err_amplitude"] < 0.02, m


def test_readme_taylor_green_lines(tmp_path):
    """The README's run and measure lines, as shown but into tmp_path and to t = 0.3 s: the measure prints
    the rate against 2 nu k^2."""
    from tests.test_readme_commands import readme_commands

    lines = [
        c for c in readme_commands() if c.startswith(("python -m psph taylor-green", "python -m psph measure out/"))
    ]
    assert len(lines) == 2, lines
    out = str(tmp_path / "taylor-green")
    for line in lines:
        argv = [out if a == "out/taylor-green" else a for a in shlex.split(line)[3:]]
        extra = ["--end-time", "0.3", "--no-progress"] if argv[0] == "taylor-green" else []
        proc = subprocess.run(
            [sys.executable, "-m", "psph", *argv, *extra], capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
    assert "taylor-green" in proc.stdout and "0.789568" in proc.stdout, proc.stdout
