"""The step pipeline runs only the physics a scene calls for, as recorded in OUT/run.json."""

import json

import pytest

from psph.io import read_diagnostics
from psph.scene.layout import build_layout

from sphcase import scene, simulation


def run_log(sc, tmp_path):
    sim = simulation(sc, out_dir=tmp_path)
    sim.run()
    with open(tmp_path / "run.json") as f:
        log = json.load(f)
    assert log["status"] == "ok" and log["message"] == ""
    assert log["steps"] == sim.steps_run > 0
    assert log["particle_steps_per_second"] > 0
    assert log["simulated_time"] == pytest.approx(sc["time"]["end"], rel=1e-12)
    assert log["particles"]["total"] == sim.layout.n_total == build_layout(sc).initial["id"].size
    for name, rec in log["kernels"].items():
        assert rec["calls"] >= 1 and rec["seconds"] >= 0, name
    return log


def effects(log):
    """Physics names of the kernels that ran; a fused kernel 'momentum+conduction' counts as both."""
    return {part for name in log["kernels"] for part in name.split("+")}


def calls(log, effect):
    return sum(rec["calls"] for name, rec in log["kernels"].items() if effect in name.split("+"))


def test_motion_off_runs_no_fluid_kernels(tmp_path):
    log = run_log(scene("conduction-halfplanes", "time.end=1.0"), tmp_path)
    ran = effects(log)
    assert not ran & {"momentum", "drift", "eos", "wall_pressure"}, sorted(ran)
    assert calls(log, "density") == 1  # once, at setup: particles never move
    assert calls(log, "conduction") == log["steps"] + 1
    assert calls(log, "temperature") == log["steps"] + 1
    assert log["physics"]["motion"] is False and log["physics"]["heat"] is True


@pytest.mark.parametrize("no_heat", ["material.kappa=0.0", "physics.conduction=false"])
def test_no_heat_runs_no_conduction_or_temperature(tmp_path, no_heat):
    # Morris law (T not used), fluid at rest, 30 steps
    log = run_log(
        scene(
            "hydrostatic-tank",
            no_heat,
            "material.kappa=0.0" if "kappa" in no_heat else "material.kappa=50.0",
            "time.end=0.0066",
            "time.output_interval=0.0066",
        ),
        tmp_path,
    )
    ran = effects(log)
    assert "conduction" not in ran and "temperature" not in ran, sorted(ran)
    assert {"momentum", "drift", "eos", "density", "wall_pressure"} <= ran
    assert calls(log, "density") == log["steps"] + 1
    assert log["physics"]["heat"] is False and log["physics"]["temperature"] is False


def test_gravity_flag_follows_the_scene(tmp_path):
    sc = scene("hydrostatic-tank", "physics.gravity=[0.0, 0.0]", "time.end=0.0066", "time.output_interval=0.0066")
    log = run_log(sc, tmp_path)
    assert log["physics"]["gravity"] is False
    assert calls(log, "momentum") == log["steps"] + 1
    # no net force on a uniform lattice at uniform pressure: the fluid stays at rest to round-off
    assert read_diagnostics(tmp_path / "diagnostics.csv")["max_speed"].max() < 1e-12
    sc = scene("hydrostatic-tank", "time.end=0.0066", "time.output_interval=0.0066")
    assert run_log(sc, tmp_path)["physics"]["gravity"] is True


def test_energy_law_with_conduction_off_updates_no_temperature_per_step(tmp_path):
    # the energy EOS reads T, but with no heat flow T = U/cp never changes: computed once
    sc = scene("buoyant-blob", "time.end=0.09", "time.output_interval=0.09")
    log = run_log(sc, tmp_path)
    assert "conduction" not in effects(log)
    assert calls(log, "temperature") == 1
    assert log["physics"]["temperature"] is True
