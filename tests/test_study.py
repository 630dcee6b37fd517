"""`python -m psph study` and the analytic references it scores runs against."""

import csv
import math

import numpy as np
import pytest

from psph.cli import main
from psph.scene import load_scene
from psph.scene.layout import build_layout
from psph.studies import references as refs
from psph.studies.study import COLUMNS, observed_orders, pareto_front

ALPHA = 52.0 / (1000.0 * 460.0)  # the paper's solid
SOLID_DX = 0.004638461538461538  # solid-conduction's own spacing

PLATE_TOML = """
name = "study-plate"
[domain]
size = [0.1, 0.1]
[particles]
dx = 0.005
[material]
rho0 = 1000.0
cp = 460.0
kappa = 52.0
mu = 0.0
[initial]
T = 80.0
[walls]
left = { type = "fixed", T = 40.0 }
right = { type = "fixed", T = 40.0 }
bottom = { type = "fixed", T = 40.0 }
top = { type = "fixed", T = 40.0 }
[eos]
law = "morris"
c0 = 1.0
[physics]
motion = false
[time]
end = 2.0
"""


def heat_equation_residual(T, x, y, t, alpha, hx=1e-4, ht=1e-4):
    """(dT/dt - alpha lap T) / max(|dT/dt|, |alpha lap T|) by central differences."""
    dTdt = (T(x, y, t + ht) - T(x, y, t - ht)) / (2 * ht)
    lap = (
        (T(x + hx, y, t) - 2 * T(x, y, t) + T(x - hx, y, t)) + (T(x, y + hx, t) - 2 * T(x, y, t) + T(x, y - hx, t))
    ) / hx**2
    scale = np.maximum(np.abs(dTdt), np.abs(alpha * lap))
    return np.abs(dTdt - alpha * lap) / scale


def test_erf_reference_solves_the_heat_equation():
    normal = (-1.0, 0.5)  # oblique: both directions take part
    point = (0.1, 0.03)

    def T(x, y, t):
        return refs.erf_half_planes(x, y, t, point, normal, 80.0, 40.0, ALPHA)

    x = np.array([0.08, 0.095, 0.1, 0.11, 0.125])
    y = np.array([0.02, 0.05, 0.035, 0.01, 0.04])
    assert np.all(heat_equation_residual(T, x, y, 3.0, ALPHA) < 1e-4)
    # initial step, far-field values and the mean on the interface
    assert np.allclose(T(x, y, 0.0), np.where((x - 0.1) * -1 + (y - 0.03) * 0.5 > 0, 80.0, 40.0))
    assert T(np.array([-1.0]), np.array([0.03]), 3.0)[0] == pytest.approx(80.0)
    assert T(np.array([1.0]), np.array([0.03]), 3.0)[0] == pytest.approx(40.0)
    assert T(np.array([0.1]), np.array([0.03]), 3.0)[0] == pytest.approx(60.0)


def test_plate_series_solves_the_heat_equation_with_fixed_edges():
    a, b = 0.1, 0.06

    def T(x, y, t):
        return refs.plate_series(x, y, t, a, b, 80.0, 40.0, ALPHA)

    x = np.array([0.01, 0.05, 0.07, 0.09])
    y = np.array([0.03, 0.01, 0.05, 0.02])
    assert np.all(heat_equation_residual(T, x, y, 2.0, ALPHA) < 1e-4)
    edge = np.linspace(0.0, a, 7)
    assert np.allclose(T(edge, 0 * edge, 2.0), 40.0) and np.allclose(T(0 * edge + a, edge * b / a, 2.0), 40.0)
    assert T(np.array([a / 2]), np.array([b / 2]), 1e-3)[0] == pytest.approx(80.0, abs=1e-6)
    # the factored evaluation equals the double series summed term by term
    t, xs, ys = 2.0, 0.03, 0.02
    direct = sum(
        16
        / (math.pi**2 * m * n)
        * math.sin(m * math.pi * xs / a)
        * math.sin(n * math.pi * ys / b)
        * math.exp(-ALPHA * math.pi**2 * (m * m / a**2 + n * n / b**2) * t)
        for m in range(1, 200, 2)
        for n in range(1, 200, 2)
    )
    assert T(np.array([xs]), np.array([ys]), t)[0] == pytest.approx(40.0 + 40.0 * direct, rel=1e-12)


def test_references_and_cavity_table():
    assert set(refs.REFERENCES) >= {"erf-half-planes", "plate-fixed-walls", "poiseuille"}
    assert refs.de_vahl_davis(1e5)["Nu_mean"] == 4.519
    assert refs.DE_VAHL_DAVIS_1983["Pr"] == 0.71 and "de Vahl Davis" in refs.DE_VAHL_DAVIS_1983["source"]
    # Poiseuille: at rest at t = 0, the parabola F y (L - y) / (2 nu) at late times
    y = np.linspace(0, 1e-3, 5)
    assert np.allclose(refs.poiseuille_transient(y, 0.0, 1e-3, 1e-4, 1e-6, terms=2000), 0.0, atol=1e-7)
    steady = 1e-4 / 2e-6 * y * (1e-3 - y)
    assert np.allclose(refs.poiseuille_transient(y, 10.0, 1e-3, 1e-4, 1e-6), steady)


def test_reference_detection(tmp_path):
    plate = tmp_path / "plate.toml"
    plate.write_text(PLATE_TOML)
    cases = {
        "solid-conduction": "erf-half-planes",
        str(plate): "plate-fixed-walls",
        "demo": None,
        "poiseuille": "poiseuille",
        "cavity": None,
    }
    for case, expected in cases.items():
        scene = load_scene(case)
        found = refs.find_reference(scene, build_layout(scene))
        assert (found[0] if found else None) == expected, case
    # the erf interface sits on the lattice's cell edge between the two particle columns
    scene = load_scene("solid-conduction")
    name, comparison = refs.find_reference(scene, build_layout(scene))
    assert comparison.params["point"][0] == pytest.approx(22 * SOLID_DX)
    # solid-conduction's time.end (20 s) lets the walls reach the measured region: the limit is shorter
    assert 1.0 < comparison.max_end_time < scene["time"]["end"]


def read_rows(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == COLUMNS
        rows = list(reader)
    for r in rows:
        for k in ("dx", "dt_safety", "wall_s", "err_max", "err_l2", "err_centre_line"):
            r[k] = float(r[k]) if r[k] != "" else math.nan
    return rows


def test_study_solid_conduction_converges(tmp_path, capsys):
    dxs = [SOLID_DX, SOLID_DX / 2]
    rc = main(
        [
            "study",
            "solid-conduction",
            "--dx",
            ",".join(repr(d) for d in dxs),
            "--kernel",
            "cubic",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    rows = read_rows(tmp_path / "study.csv")
    assert [(r["kernel"], r["status"], r["reference"]) for r in rows] == [("cubic", "ok", "erf-half-planes")] * 2
    assert [r["dx"] for r in rows] == pytest.approx(dxs, rel=1e-5)
    assert all(int(r["steps"]) > 0 and float(r["particle_steps_per_s"]) > 0 for r in rows)
    coarse, fine = rows
    assert 0 < fine["err_max"] < coarse["err_max"] and 0 < fine["err_l2"] < coarse["err_l2"]
    order = observed_orders(rows)[("cubic", 0.25)]
    assert order > 0
    assert f"cubic dt-safety 0.25: {order:.2f}" in out
    assert "err max" in out  # the table was printed
    assert pareto_front(rows)  # at least one run is on the front
    png = (tmp_path / "study.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert (tmp_path / "runs").is_dir() and len(list((tmp_path / "runs").iterdir())) == 2


def test_study_plate_converges(tmp_path):
    plate = tmp_path / "plate.toml"
    plate.write_text(PLATE_TOML)
    assert main(["study", str(plate), "--dx", "0.005,0.0025", "--out", str(tmp_path / "s")]) == 0
    rows = read_rows(tmp_path / "s" / "study.csv")
    assert [r["reference"] for r in rows] == ["plate-fixed-walls"] * 2
    assert 0 < rows[1]["err_max"] < rows[0]["err_max"]


@pytest.mark.slow
def test_study_on_two_ranks_gives_the_same_errors(tmp_path):
    """--np 2 re-runs the study under mpiexec: same rows (the solver is rank-independent), ranks = 2."""
    plate = tmp_path / "plate.toml"
    plate.write_text(PLATE_TOML)
    for ranks in (1, 2):
        out = str(tmp_path / f"n{ranks}")
        assert main(["study", str(plate), "--dx", "0.005", "--np", str(ranks), "--out", out]) == 0
    (one,), (two,) = (read_rows(tmp_path / f"n{r}" / "study.csv") for r in (1, 2))
    assert (float(one["ranks"]), float(two["ranks"])) == (1, 2)
    assert two["err_max"] == one["err_max"] and two["err_l2"] == one["err_l2"] and two["steps"] == one["steps"]
    assert main(["study", str(plate), "--np", "0"]) == 2


def test_study_without_reference_reports_cost_only(tmp_path):
    assert main(["study", "demo", "--end-time", "0.03", "--out", str(tmp_path)]) == 0
    (row,) = read_rows(tmp_path / "study.csv")
    assert row["reference"] == "" and math.isnan(row["err_max"]) and float(row["wall_s"]) > 0
    assert (tmp_path / "study.png").exists()


def test_study_bad_options(capsys):
    assert main(["study", "solid-conduction", "--kernel", "quintic"]) == 2
    assert "--kernel: unknown kernel 'quintic'" in capsys.readouterr().err
    assert main(["study", "solid-conduction", "--dx", "0.004,abc"]) == 2
    assert "--dx: expected comma-separated numbers, got 'abc'" in capsys.readouterr().err


def test_poiseuille_series_solves_the_flow_equation():
    """u_t = nu u_yy + F with u = 0 on both plates, from rest: the Morris et al. (1997) series."""
    L, F, nu = 1e-3, 2e-4, 1e-6
    y, t, hy, ht = np.linspace(0.1, 0.9, 9) * L, 0.05, 1e-6, 1e-5
    u = lambda yy, tt: refs.poiseuille_transient(yy, tt, L, F, nu)  # noqa: E731
    u_t = (u(y, t + ht) - u(y, t - ht)) / (2 * ht)
    u_yy = (u(y + hy, t) - 2 * u(y, t) + u(y - hy, t)) / hy**2
    np.testing.assert_allclose(u_t, nu * u_yy + F, rtol=1e-4, atol=1e-4 * F)
    assert np.abs(u(np.array([0.0, L]), 0.3)).max() < 1e-15


@pytest.mark.slow
def test_study_poiseuille_converges(tmp_path, capsys):
    """Plane Poiseuille flow (periodic x, no-slip plates) converges to the series solution: at 10, 20
    and 40 particles across the gap the steady-state velocity error falls at about order 1.5 (measured
    1.9 %, 0.58 %, 0.20 % of u0). A viscous Laplacian left with its lattice error (1 % for the cubic
    spline at h/dx = 1.3) grows to 0.87 % at 40 across and fails the finest bound and the order."""
    assert main(["study", "poiseuille", "--dx", "1e-4,5e-5,2.5e-5", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = read_rows(tmp_path / "study.csv")
    assert [(r["reference"], r["status"]) for r in rows] == [("poiseuille", "ok")] * 3
    u0 = 2e-4 * 1e-3**2 / (8 * 1e-6)
    errors = [r["err_max"] / u0 for r in rows]
    assert errors[0] > errors[1] > errors[2] > 0, errors
    assert errors[2] < 0.003, errors  # 0.2 % of the peak speed at 40 across
    assert observed_orders(rows)[("cubic", 0.125)] > 1.2  # dt-safety: time.viscous, the limit that binds
    assert all(int(r["n_measured"]) == int(r["material_particles"]) for r in rows)  # every fluid particle
    assert "err max [m/s]" in out and "max |vx - vx_exact|" in out


def test_dt_safety_sets_the_constant_of_the_binding_limit():
    from psph.studies.study import safety_keys

    assert safety_keys(load_scene("poiseuille")) == ("viscous",)  # a slow viscous flow
    assert safety_keys(load_scene("demo")) == ("cfl", "force")
    assert safety_keys(load_scene("solid-conduction")) == ("conduction",)
