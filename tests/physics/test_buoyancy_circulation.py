"""Buoyancy from the energy EOS turns the heated box over (Peacock & Holmes 2014, Figs. 3-4).

Circulation = mean vy of the fluid next to the hot (left) wall minus next to the cold (right)
wall: positive when hot fluid rises and cold fluid sinks. On a coarse heated box (dx = 0.05)
with initial.settle_time (hydrostatic start) and physics.hydrostatic_reference (no lattice
stiffness from the ~3 Pa background pressure) it builds up steadily; with both side walls at
60 C (no heating) there is none, nor with the options off (the lattice locks, the column rings).
A wrong buoyancy (no temperature dependence, or hot fluid sinking) fails the first test.
"""

import numpy as np
import pytest

from psph.parallel import Comm
from psph.particles import FLUID
from psph.scene import load_scene
from psph.simulation import Simulation

pytestmark = pytest.mark.slow  # long physics runs: left out by ./run test --fast

COARSE = ["particles.dx=0.05", "time.end=200.0", "time.output_interval=25.0"]
CURES = ["initial.settle_time=100.0", "physics.hydrostatic_reference=true"]
NO_CURES = ["initial.settle_time=0.0", "physics.hydrostatic_reference=false"]
UNHEATED = ['walls.left={type="fixed",T=60.0}', 'walls.right={type="fixed",T=60.0}']
SAMPLES = (150.0, 175.0, 200.0)


def near_wall_vy(sim, width=0.15):
    s = sim.state
    P, sl = s.P, s.owned()
    fl = P["kind"][sl] == FLUID
    x, vy = P["x"][sl][fl], P["vy"][sl][fl]
    return float(vy[x < width].mean()), float(vy[x > sim.layout.extent[0] - width].mean()), float(vy.mean())


def circulation(*overrides):
    """(mean circulation over SAMPLES, last (vy_hot, vy_cold), largest |mean vy| of the column)."""
    sim = Simulation(load_scene("heated-box", COARSE + list(overrides)), Comm(), out_dir=None)
    circ, column = [], 0.0
    for t in SAMPLES:
        sim.run(t)
        hot, cold, mean = near_wall_vy(sim)
        circ.append(hot - cold)
        column = max(column, abs(mean))
    return float(np.mean(circ)), (hot, cold), column, sim


@pytest.fixture(scope="module")
def cured():
    return circulation(*CURES)


def test_heated_box_circulates_with_settling_and_hydrostatic_reference(cured):
    circ, (hot, cold), _, sim = cured
    assert sim.settle_log is not None and sim.settle_log["steps"] > 0
    assert "hydrostatic_reference" in sim.pipeline.names()
    # measured 2.1e-3 m/s (hot wall +0.9e-3, cold wall -1.6e-3 at 200 s)
    assert circ > 1e-3, f"no buoyant circulation: {circ:.3g} m/s"
    assert hot > 0 > cold, f"hot fluid must rise and cold sink: vy_hot {hot:.3g}, vy_cold {cold:.3g}"


def test_no_heating_no_circulation(cured):
    circ_on = cured[0]
    circ, _, column, sim = circulation(*CURES, *UNHEATED)
    # measured ~1e-16 (left-right symmetric) and a column at rest to 1e-6 m/s
    assert abs(circ) < circ_on / 50, f"unheated control circulates: {circ:.3g} against {circ_on:.3g}"
    assert column < 1e-4, f"settled column still oscillates: |mean vy| {column:.3g} m/s"


def test_without_the_cures_the_lattice_does_not_turn_over(cured):
    circ_on = cured[0]
    circ, _, column, sim = circulation(*NO_CURES)
    assert sim.settle_log is None and "hydrostatic_reference" not in sim.pipeline.names()
    # measured -9e-5 m/s circulation under a ~1e-3 m/s whole-column oscillation
    assert circ < circ_on / 3, f"uncured box circulates: {circ:.3g} against {circ_on:.3g}"
    assert column > 3e-4


def test_settle_tau_must_be_positive():
    from psph.errors import PsphError

    with pytest.raises(PsphError, match="initial.settle_tau"):
        Simulation(
            load_scene("heated-box", COARSE + ["initial.settle_time=10.0", "initial.settle_tau=0.0"]),
            Comm(),
            out_dir=None,
        )
