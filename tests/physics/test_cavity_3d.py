"""The differentially heated cube (`cavity-3d`): the [flow] derivation in 3D, the 3D measures on
synthetic snapshots (a linear temperature conducts Nu = 1, a known field has its maxima on the
mid-plane), and a few steps of both buoyancy variants (finite, heat leaving the hot face)."""

import numpy as np
import pytest

from psph.cli import main as cli_main
from psph.parallel import Comm
from psph.scene import load_scene
from psph.scene.layout import build_layout
from psph.simulation import Simulation
from psph.studies.measures import Cavity, cavity_reference, measure

COARSE = ["particles.dx=0.1"]  # 10 across: the synthetic snapshots


def lattice_fields(sc):
    P = build_layout(sc).materialise()
    return {k: P[k].copy() for k in ("x", "y", "z", "vx", "vy", "vz", "T", "rho", "m", "kind")}


def test_flow_derivation_in_3d():
    for variant in ("boussinesq", "expansion"):
        sc = load_scene("cavity-3d", [f"flow.buoyancy={variant}"])
        g = sc["physics"]["gravity"]
        assert len(g) == 3 and g[0] == 0.0 and g[2] == 0.0 and g[1] < 0.0
        # Ra = g beta dT L^3 / (nu alpha) with alpha = 1 (rho0 = cp = kappa = 1), L = dT = 1
        beta = sc["physics"]["boussinesq"]["beta"] if variant == "boussinesq" else sc["eos"]["beta"]
        nu = sc["material"]["mu"]
        assert -g[1] * beta / nu == pytest.approx(1e4, rel=1e-12) and nu == pytest.approx(0.71)
        assert sc["physics"]["hydrostatic_reference"] is (variant == "expansion")
    ref = cavity_reference(load_scene("cavity-3d"))
    assert ref.name == "tric-2000" and ref.ref["Nu_mean"] == 2.054 and ref.ref["Nu_second"] == 2.100
    assert cavity_reference(load_scene("cavity-3d", ["flow.rayleigh=1e5"])).ref["Nu_mean"] == 4.337


def test_linear_temperature_gives_nusselt_one_in_3d():
    sc = load_scene("cavity-3d", COARSE)
    f = lattice_fields(sc)
    # conduction between T = 1 at x = 0 and 0 at x = 1; the wall particles carry what the boundary fit
    # gives them in a run (held faces: the profile's odd extension through the surface; adiabatic faces:
    # its mirror image), which for a linear profile is the profile itself
    f["T"][:] = 1.0 - f["x"]
    nu = Cavity(sc).nusselt(f)
    middle = (nu["local_y"] > 0.2) & (nu["local_y"] < 0.8)
    # measured at 10 across: 1.0027 on the face and on every row away from the adiabatic faces (2D on
    # the same kernel: 1.00005), the rows beside them 0.995 and 1.011 as in 2D
    assert nu["local_Nu"][middle] == pytest.approx(1.0, abs=0.005)
    assert nu["Nu_hot"] == pytest.approx(1.0, abs=0.005) and nu["Nu_cold"] == pytest.approx(nu["Nu_hot"], rel=1e-9)
    f["T"][:] = 1.0 - 0.5 * f["x"]  # half the gradient: half the heat
    assert Cavity(sc).nusselt(f)["Nu_hot"] == pytest.approx(0.5 * nu["Nu_hot"], rel=1e-9)


def test_the_heat_through_a_plane_of_known_fields():
    sc = load_scene("cavity-3d", COARSE)
    f = lattice_fields(sc)
    fluid = f["kind"] == 0
    cav = Cavity(sc)
    # at rest on T = 1 - x only conduction crosses a plane: Nu 1 (the quadratic fit is exact on a
    # linear field); a uniform u = 2 on it adds the advected 2 (T - 1/2) = 0.5 at x = 1/4, 0 at x = 1/2
    f["T"][:] = 1.0 - f["x"]
    f["vx"][:] = 0.0
    at_rest = cav.plane_nusselt(f, 0.25, samples=12)
    assert at_rest["Nu"] == pytest.approx(1.0, rel=1e-9) and at_rest["conv"] == pytest.approx(0.0, abs=1e-12)
    f["vx"][fluid] = 2.0
    for x0, advected in ((0.25, 0.5), (0.5, 0.0)):
        moving = cav.plane_nusselt(f, x0, samples=12)
        assert moving["conv"] == pytest.approx(advected, abs=1e-9)
        assert moving["Nu"] == pytest.approx(1.0 + advected, rel=1e-9)
    # heat flowing the other way counts negative
    f["vx"][fluid] = -2.0
    assert cav.plane_nusselt(f, 0.25, samples=12)["Nu"] == pytest.approx(0.5, rel=1e-9)


def test_velocity_maxima_on_the_mid_plane_of_a_known_field():
    sc = load_scene("cavity-3d", COARSE)
    f = lattice_fields(sc)
    fluid = f["kind"] == 0
    x, y, z = f["x"][fluid], f["y"][fluid], f["z"][fluid]
    # on the mid-plane z = 1/2: u = 12 sin(2 pi y) on x = 1/2 (max 12 at y = 1/4), v = -7 sin(2 pi x) on
    # y = 1/2 (max 7 at x = 3/4); off it both fall away (8 % at 0.1 from it), so a line off the
    # mid-plane would see less. Measured at 10 across: 11.900 and 6.962 (the fit of these non-quadratic
    # fields over h = 0.13)
    across = 1.0 - 8.0 * (z - 0.5) ** 2
    f["vx"][fluid] = 12.0 * np.sin(2 * np.pi * y) * np.cos(np.pi * (x - 0.5)) * across
    f["vy"][fluid] = -7.0 * np.sin(2 * np.pi * x) * (1.0 + (y - 0.5) ** 2) * across
    v = Cavity(sc).velocity(f)
    assert v["u_max"] == pytest.approx(12.0, rel=0.012) and v["y_u_max"] == pytest.approx(0.25, abs=0.01)
    assert v["v_max"] == pytest.approx(7.0, rel=0.012) and v["x_v_max"] == pytest.approx(0.75, abs=0.01)


@pytest.mark.parametrize("variant", ["boussinesq", "expansion"])
def test_a_few_steps_of_the_cube_are_finite_and_heat_leaves_the_hot_face(tmp_path, variant, capsys):
    sc = load_scene(
        "cavity-3d", COARSE + [f"flow.buoyancy={variant}", "time.max_steps=20", "time.output_interval=1e-4"]
    )
    sim = Simulation(sc, Comm(), out_dir=str(tmp_path))
    sim.run()
    s = sim.state
    P, sl = s.P, s.owned()
    assert all(np.isfinite(P[c][sl]).all() for c in ("x", "y", "z", "vx", "vy", "vz", "p", "T"))
    m = measure(str(tmp_path), "all")
    # early on the fluid next to the hot face is still cold: far more heat than the steady Nu
    assert np.isfinite(m["Nu_hot"]) and m["Nu_hot"] > 1.0 and m["Nu_cold"] > 1.0
    assert m["variant"] == variant and m["ref_Nu"] == 2.054 and np.isfinite(m["err_Nu_2"])
    assert cli_main(["measure", str(tmp_path), "nusselt"]) == 0
    out = capsys.readouterr().out
    assert "Nu_hot" in out and "Tric" in out and "Fusegi" in out


def test_the_laplacians_on_the_cube_lattice_and_on_a_run(tmp_path, capsys):
    """tests/physics/cavity_operators.py (the Laplacians on a run's particles): on the lattice the interior
    rates are exact for quadratics (the lattice calibration) and a linear T between the held faces conducts
    with no rate at any row; on the particles of a run the same pass runs and stays finite."""
    from cavity_operators import OnParticles, report

    sc = load_scene("cavity-3d", COARSE + ["time.max_steps=20", "time.output_interval=1e-4"])
    Simulation(sc, Comm(), out_dir=str(tmp_path)).run()
    run = OnParticles(str(tmp_path), lattice=True)
    x, y, _ = run.r
    inner, uniform = run.away(0, 1, 2), run.rates(0.5 + 0 * x)
    assert inner.sum() == 8  # 10 across: 2 per axis are 2h + dx from every face
    quadratic = run.rates(0.5 + 0.1 * x * x)
    ratio = (quadratic["dUdt"] - uniform["dUdt"]) * quadratic["rho"] / 0.2
    assert ratio[inner] == pytest.approx(1.0, abs=1e-6)  # round-off of the difference
    shear = run.rates(0.5 + 0 * x, {"vx": 1e-3 * y * y})
    ratio = (shear["ax"] - uniform["ax"]) * shear["rho"] / (run.mat["mu"] * 2e-3)
    assert ratio[inner] == pytest.approx(1.0, abs=1e-6)  # round-off of the difference
    linear = run.rates(1.0 - x)
    assert np.abs(linear["dUdt"][run.away(1, 2)]).max() < 1e-9
    report(str(tmp_path))  # the run's own particles
    out = capsys.readouterr().out
    assert out.count("rate / exact") == 14 and "nan" not in out
