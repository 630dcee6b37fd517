"""The rates pass composes the pair terms a scene calls for (psph.physics.rates): the composed pass
gives each term's rates bit for bit as that term's pass alone, and a pass holds only its own terms."""

from types import SimpleNamespace

import numpy as np

from psph.physics import conduction, momentum, rates
from sphcase import scene, simulation


def rates_of(sim, names):
    """(ax, ay, dUdt) on the owned particles after the pass of the terms `names`, from one state."""
    s = sim.state
    P = s.P
    saved = {f: P[f].copy() for f in ("ax", "ay", "dUdt")}
    for f in saved:
        P[f][:] = np.nan  # what a pass leaves unwritten shows
    scratch = tuple(np.empty(len(P)) for _ in range(sum(rates.TERMS[n].scratch_count(P.dim) for n in names)))
    physics = SimpleNamespace(viscous=True)
    rates.interaction_rates(s.i0, s.i1, s.nb, s.kp, names, P, scratch, s, physics)
    out = {f: P[f][s.owned()].copy() for f in saved}
    for f, v in saved.items():
        P[f][:] = v
    return out


def test_the_composed_pass_gives_each_terms_rates_bit_for_bit():
    sim = simulation(scene("buoyant-blob", "time.end=0.01"))  # motion, heat, walls, a temperature field
    s = sim.state
    rng = np.random.default_rng(3)
    s.P["vx"][:] = rng.normal(0.0, 1e-3, len(s.P))  # a velocity field, so the viscous sum is not zero
    s.P["vy"][:] = rng.normal(0.0, 1e-3, len(s.P))
    both = rates_of(sim, ("momentum", "conduction"))
    alone = {**rates_of(sim, ("momentum",)), "dUdt": rates_of(sim, ("conduction",))["dUdt"]}
    for f in ("ax", "ay", "dUdt"):
        assert np.isfinite(both[f]).all() and np.abs(both[f]).max() > 0, f
        assert np.array_equal(both[f], alone[f]), f
    assert np.isnan(rates_of(sim, ("conduction",))["ax"]).all()  # a conduction pass writes no acceleration


def test_a_pass_holds_only_its_terms():
    heat_only = rates.rates_pass(("conduction",))
    hooks = {k: v for k, v in heat_only.copies[2].py_func.__globals__.items() if k in ("LOAD", "PAIR", "FINISH")}
    pair_hook = hooks["PAIR"].py_func.__globals__["TERMS_PAIR"]
    assert pair_hook is conduction.TERM.hooks["PAIR"]
    assert rates.chain([conduction.TERM]) is conduction.TERM.hooks
    composed = rates.fields_of(("momentum", "conduction"))
    assert composed.writes == ("ax", "ay", "dUdt")
    assert composed.halo == ("p", "n", "vx", "vy", "wall_vx", "wall_vy", "T")
    assert (
        rates.fields_of(("conduction",)).halo == ("T", "n")
        and momentum.TERM.scratch_count(2) == 3
        and momentum.TERM.scratch_count(3) == 4
    )
