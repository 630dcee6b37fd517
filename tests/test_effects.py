"""The effect registry (psph.effects): phases, what a scene calls for, and adding an effect."""

import inspect

import pytest

from psph import effects
from psph.effects import PHASE_ORDER, Stage, effect
from psph.physics import density, eos, fields, relaxation
from psph.pipeline import build_pipeline, build_settle_pipeline
from psph.scene import load_scene
from psph.scene.layout import build_layout


def pipeline(name, *overrides, settle=False):
    sc = load_scene(name, list(overrides))
    build = build_settle_pipeline if settle else build_pipeline
    return build(sc, build_layout(sc), None)


def test_every_effect_has_a_known_phase_and_loop():
    registered = effects.registered()
    names = [e.name for e in registered]
    assert len(names) == len(set(names))
    assert [PHASE_ORDER[e.phase] for e in registered] == sorted(PHASE_ORDER[e.phase] for e in registered)
    for e in registered:
        assert e.loops and set(e.loops) <= {"setup", "step"}, e.name
        assert issubclass(e.stage, Stage), e.name
    assert registered[-1].name == "timestep"


def test_unknown_phase_or_loop_is_refused():
    with pytest.raises(ValueError, match="unknown phase 'sources'"):
        effect("x", "sources")
    with pytest.raises(ValueError, match="unknown loops"):
        effect("x", "body_forces", loops=("restart",))


def test_the_step_is_the_wanted_effects_in_phase_order():
    p = pipeline("demo")
    rates = ["neighbours", "density", "temperature", "eos", "wall_pressure", "wall_temperature", "momentum+conduction"]
    assert p.names() == ["kick", "drift", "wall_reflection"] + rates + ["kick", "timestep"]
    assert [st.name for st in p.setup] == rates + ["timestep"]
    still = pipeline("demo", "physics.motion=false")
    assert still.names() == ["kick", "temperature", "wall_temperature", "conduction", "kick", "timestep"]
    assert pipeline("demo", settle=True).names()[-2:] == ["settle_damping", "timestep"]
    assert "settle_damping" not in pipeline("demo").names()


def test_an_effect_is_one_registered_class(monkeypatch):
    """What a new effect module does: register a Stage in a phase, wanted by the scene's physics."""
    monkeypatch.setattr(effects, "_REGISTRY", dict(effects._REGISTRY))

    @effect("example_source", "body_forces", wanted=lambda ctx: ctx.physics.heat)
    class ExampleSource(Stage):
        name = "example_source"
        fields = fields.Fields(order=("kind", "dUdt"), writes=("dUdt",))

        def run(self, s):
            pass

    with_heat = pipeline("demo")
    assert with_heat.names()[-4:] == ["momentum+conduction", "example_source", "kick", "timestep"]
    assert [st.name for st in with_heat.setup][-2:] == ["example_source", "timestep"]
    assert with_heat.step[-3].writes == ("dUdt",)
    assert "example_source" not in pipeline("demo", "physics.conduction=false").names()


def test_positional_kernels_take_their_arrays_in_the_declared_order():
    """Kernels called with *FIELDS.arrays(P) end with the declared arrays, in order."""
    for kernel, declared in (
        (eos.pressure, eos.PRESSURE),
        (eos.temperature_from_energy, eos.TEMPERATURE),
        (density.mass_density, density.MASS_DENSITY),
    ):
        params = tuple(inspect.signature(kernel.py_func).parameters)
        assert params[-len(declared.order) :] == declared.order, kernel.__name__
    from psph.effects.hydrostatic_reference import SHIFTED

    params = tuple(inspect.signature(relaxation.shift_pressure.py_func).parameters)
    assert params[-len(SHIFTED.order) :] == SHIFTED.order
