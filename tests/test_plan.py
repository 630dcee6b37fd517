"""`python -m psph plan`: the error fit, Richardson extrapolation, unreachable targets, and the command
lines of the README's plan section (run with smaller arguments, as tests/test_study.py runs the study's)."""

import json
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from psph.cli import main
from psph.errors import PsphError
from psph.studies import plan
from psph.studies import references as refs
from test_study import PLATE_TOML

ROOT = Path(__file__).resolve().parents[1]
SOLID_LY = 0.10204615384615384  # solid-conduction's height: 22 of its own spacings


def solid_dx(*rows):
    return ",".join(repr(SOLID_LY / n) for n in rows)


# ------------------------------------------------------------------ the fit
def test_fit_recovers_a_known_order():
    dx = np.array([0.04, 0.02, 0.01, 0.005])
    fit = plan.fit_power_law(dx, 3.0 * dx**1.7)
    assert fit.p == pytest.approx(1.7, abs=1e-12) and fit.C == pytest.approx(3.0, rel=1e-10)
    assert fit.se_p < 1e-10
    two = plan.fit_power_law(dx[:2], 3.0 * dx[:2] ** 1.7)  # two runs: exact, no uncertainty
    assert two.p == pytest.approx(1.7) and math.isnan(two.se_p) and two.upper(0.001) == two.error(0.001)


def test_fit_standard_error_covers_the_truth_on_noisy_ladders():
    """Log-normal noise of 10 % on six-run ladders: the true order lies within one standard error in
    the fraction Student's t with 4 degrees of freedom gives (0.626) and within the t-scaled band in
    68 % of ladders. A standard error off by a factor 2 either way gives 0.38 or 0.92."""
    rng = np.random.default_rng(20261215)
    dx = 0.05 / 1.5 ** np.arange(6)
    t = plan.student_t_quantile(plan.ONE_SIGMA, 4)
    assert t == pytest.approx(1.1417, abs=1e-3)
    within_se = within_band = 0
    trials = 1000
    for _ in range(trials):
        err = 0.8 * dx**1.3 * np.exp(rng.normal(0.0, 0.1, dx.size))
        fit = plan.fit_power_law(dx, err)
        within_se += abs(fit.p - 1.3) <= fit.se_p
        within_band += abs(fit.p - 1.3) <= t * fit.se_p
    assert 0.58 < within_se / trials < 0.67, within_se
    assert 0.64 < within_band / trials < 0.73, within_band


def test_the_planned_spacing_is_the_coarsest_whose_band_meets_the_target():
    dx = np.array([0.1, 0.05, 0.025])
    fit = plan.fit_power_law(dx, 2.0 * dx**2 * np.array([1.02, 0.97, 1.01]))
    n = plan.cells_for(fit, 1e-4, 1.0, 10)
    assert fit.upper(1.0 / n) <= 1e-4 < fit.upper(1.0 / (n - 1))
    assert fit.error(1.0 / n) < fit.upper(1.0 / n)  # the band adds a margin
    assert plan.cells_for(fit, 1.0, 1.0, 10) == 10  # met by the coarsest ladder setting already


def test_richardson_recovers_order_and_limit():
    dx = [0.1, 0.07, 0.05]  # not a constant ratio
    f = [2.5 + 0.7 * d**1.5 for d in dx]
    f_star, C, p = plan.richardson(dx, f)
    assert p == pytest.approx(1.5, abs=1e-9) and f_star == pytest.approx(2.5, abs=1e-12) and C == pytest.approx(0.7)
    # constant ratio r: the textbook p = ln((f1 - f2) / (f2 - f3)) / ln r
    dx = [0.04, 0.02, 0.01]
    f = [1.0 - 3.0 * d**2.2 for d in dx]
    assert plan.richardson(dx, f)[2] == pytest.approx(math.log((f[0] - f[1]) / (f[1] - f[2])) / math.log(2.0))
    with pytest.raises(PsphError, match="does not change monotonically"):
        plan.richardson([0.1, 0.05, 0.025], [1.0, 1.2, 1.1])


def test_targets_and_budgets_parse():
    assert plan.parse_target("1%") == (0.01, True) and plan.parse_target("0.05") == (0.05, False)
    assert plan.parse_duration("2h") == 7200 and plan.parse_duration("30m") == 1800 and plan.parse_duration("90") == 90
    for bad in ("-1", "abc", "0%"):
        with pytest.raises(PsphError, match="--target"):
            plan.parse_target(bad)
    with pytest.raises(PsphError, match="--budget"):
        plan.parse_duration("2 weeks")


def test_cost_rate_is_that_of_the_largest_ladder_run():
    rows = [
        dict(steps=s, particles=n, wall_s=s * (2e-4 + 3e-7 * n), cpu_s=1e-7 * s * n, status=st)
        for s, n, st in ((400, 1000, "ok"), (1600, 8000, "ok"), (900, 3000, "ok"), (9000, 9000, "blow-up"))
    ]
    assert plan.particle_step_rate(rows) == pytest.approx(2e-4 / 8000 + 3e-7)
    assert plan.particle_step_rate(rows, "cpu_s") == pytest.approx(1e-7)


# ------------------------------------------------------------------ the command
def run_plan(capsys, *args):
    rc = main(["plan", *map(str, args)])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def test_plan_solid_conduction_predicts_and_verifies(tmp_path, capsys):
    out = tmp_path / "p"
    rc, text, err = run_plan(
        capsys,
        "solid-conduction",
        "--dx",
        solid_dx(33, 38, 44),
        "--measure",
        "centre-line",
        "--target",
        "0.022%",
        "--verify",
        "--out",
        out,
    )
    assert rc == 0, err
    result = json.loads((out / "plan.json").read_text())
    (group,) = result["groups"]
    assert group["method"] == "least squares" and 0.7 < group["order"] < 1.6 and group["order_se"] > 0
    assert group["target"] == pytest.approx(0.00022 * 40.0)  # percent of the 40 C step
    chosen = result["plan"]
    assert chosen["cells"] > 44 and chosen["error_upper"] <= chosen["target"]
    bill = chosen["bill"]
    finest = group["ladder"][-1]
    assert bill["particles"] > finest["particles"] and bill["steps"] > finest["steps"]
    assert bill["wall_s"] > 0 and bill["cpu_s"] > 0
    # the snapshot files hold at least the float64 fields x, y, vx, vy, rho, p, T, U, m of each particle
    assert result["cost"]["bytes_per_particle_snapshot"] > 9 * 8
    per_snapshot = result["cost"]["bytes_per_particle_snapshot"]
    assert bill["disk_bytes"] == pytest.approx(bill["particles"] * bill["snapshots"] * per_snapshot)
    assert "percent of the temperature step 40 C" in text and "observed order" in text
    assert re.search(r"plan: dx = [0-9.e-]+ m \(\d+ cells across 0.102 m\), kernel cubic, dt-safety 0.25", text)
    verified = result["verify"]
    assert verified["status"] == "ok" and verified["within_target"] and verified["error"] <= chosen["target"]
    assert verified["steps"] == pytest.approx(bill["steps"], rel=0.02)
    assert "verify:" in text and "measured / predicted" in text
    # the ladder is reusable: the same plan from its study.csv without running it again
    rc, again, err = run_plan(
        capsys,
        "solid-conduction",
        "--from-study",
        out / "study.csv",
        "--measure",
        "centre-line",
        "--target",
        "0.022%",
        "--out",
        tmp_path / "q",
    )
    assert rc == 0, err
    assert json.loads((tmp_path / "q" / "plan.json").read_text())["plan"]["cells"] == chosen["cells"]


def test_unreachable_targets_get_one_clear_answer(tmp_path, capsys):
    ladder = ("solid-conduction", "--dx", solid_dx(22, 33), "--out", tmp_path / "p")
    rc, text, err = run_plan(capsys, *ladder, "--target", "1e-9")
    assert rc == 0, err
    answers = [line for line in text.splitlines() if line.startswith("plan:")]
    assert len(answers) == 1 and answers[0].startswith("plan: the target is out of reach on this ladder"), text
    assert json.loads((tmp_path / "p" / "plan.json").read_text())["plan"] is None
    # within the budget: reachable, but not in 1 s; the answer names what the budget buys
    rc, text, err = run_plan(
        capsys,
        "solid-conduction",
        "--from-study",
        tmp_path / "p" / "study.csv",
        "--measure",
        "centre-line",
        "--target",
        "0.002",
        "--budget",
        "1s",
        "--out",
        tmp_path / "q",
    )
    assert rc == 0, err
    answers = [line for line in text.splitlines() if line.startswith("plan:")]
    assert len(answers) == 1 and "out of reach within the budget 1 s" in answers[0], text
    assert "the budget buys" in answers[0]


def test_plan_richardson_extrapolates_a_scalar_to_the_exact_value(tmp_path, capsys):
    """Max T of a plate cooled from its edges: Richardson through 10, 12, 14 cells extrapolates to within
    0.2 C of the Fourier series' centre value at t = 10 s (46.96 C; the finest run is 0.31 C off
    f*), at an order between 1 and 3."""
    scene = tmp_path / "plate.toml"
    scene.write_text(PLATE_TOML)
    rc, text, err = run_plan(
        capsys,
        scene,
        "--measure",
        "T-max",
        "--dx",
        "0.01,0.008333333333333333,0.007142857142857143",
        "--end-time",
        "10",
        "--target",
        "0.1",
        "--out",
        tmp_path / "p",
    )
    assert rc == 0, err
    (group,) = json.loads((tmp_path / "p" / "plan.json").read_text())["groups"]
    exact = float(refs.plate_series(np.array([0.05]), np.array([0.05]), 10.0, 0.1, 0.1, 80.0, 40.0, 52 / 460e3)[0])
    assert group["method"] == "Richardson" and 1.0 < group["order"] < 3.0
    assert abs(group["extrapolated"] - exact) < 0.2
    assert "Richardson extrapolation through the three finest runs (no reference for this measure)" in text


def test_plan_bad_options(capsys):
    assert run_plan(capsys, "solid-conduction", "--target", "abc")[0] == 2
    rc, _, err = run_plan(capsys, "solid-conduction", "--target", "1%", "--measure", "nusselt")
    assert rc == 2 and err.strip() == (
        "psph: error: --measure: 'nusselt' is not measured for this scene; choose "
        "from max, l2, centre-line, T-max, T-mean, speed-max"
    )
    rc, _, err = run_plan(capsys, "solid-conduction", "--target", "1%", "--from-study", "/nonexistent/study.csv")
    assert rc == 2 and "--from-study: no such file" in err


# ------------------------------------------------------------------ the README's command lines
# What each README plan command becomes in a test: smaller ladders, looser targets, shorter runs.
SMALLER = {
    "solid-conduction": {"--dx": solid_dx(22, 28, 33), "--target": ("0.02", "0.015")},
    "poiseuille": {"--dx": "1e-4,8.333333333333333e-05,7.142857142857143e-05", "--target": ("1.5%", "1.2%")},
    "cavity": {"--dx": "0.1,0.08333333333333333,0.07142857142857142", "--end-time": "0.01", "--target": ("60%", "55%")},
}


def readme_plan_commands():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    lines = [line for b in blocks for line in b.replace("\\\n", " ").splitlines()]
    return [shlex.split(line)[4:] for line in lines if line.startswith("python -m psph plan ")]


def test_readme_plan_commands_run_with_smaller_arguments(tmp_path, capsys):
    commands = readme_plan_commands()
    scenes = [c[0] for c in commands]
    assert {"solid-conduction", "poiseuille", "cavity"} <= set(scenes)
    assert all(scenes.count(s) == 2 for s in set(scenes))
    outs, seen = {}, {}
    for args in commands:
        scene = args[0]
        smaller = SMALLER[scene]
        k = seen[scene] = seen.get(scene, -1) + 1
        new = [scene]
        it = iter(args[1:])
        for a in it:
            if a in ("--set", "--measure", "--kernel", "--dt-safety"):
                new += [a, next(it)]
            elif a == "--out":
                outs[next(it)] = str(tmp_path / f"{scene}-{k}")
                new += [a, str(tmp_path / f"{scene}-{k}")]
            elif a == "--from-study":
                path = Path(next(it))
                new += [a, str(Path(outs[str(path.parent)]) / path.name)]
            elif a in ("--dx", "--end-time"):
                next(it)
                new += [a, smaller[a]]
            elif a == "--target":
                next(it)
                new += [a, smaller[a][k]]
            elif a in ("--verify",):
                new.append(a)
            else:
                pytest.fail(f"README plan command with an option this test does not shrink: {a}")
        rc, text, err = run_plan(capsys, *new)
        assert rc == 0, (new, err)
        assert text.count("\nplan: ") == 1 and "target:" in text, text
        assert Path(new[new.index("--out") + 1], "plan.json").is_file()
