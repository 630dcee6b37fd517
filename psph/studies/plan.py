"""`python -m psph plan SCENE --target E`: the cheapest setting predicted to reach an accuracy, and its bill.

A small ladder of coarse settings (dx x kernel x dt-safety, run as `study` runs them, or read from a
`study.csv` with --from-study) gives one error per run. Per (kernel, dt-safety) group:

  scored scenes (a reference in psph.studies.references, or the de Vahl Davis cavity): the error the
      study reports is fitted as error = C dx^p by least squares in log space; p is the observed order,
      its standard error comes from the residuals (n - 2 degrees of freedom; none with two runs).
  any scene, a scalar measure (max or mean of T, max speed): Richardson extrapolation through the three
      finest runs, f(dx) = f* + C dx^p, so the error of a run is estimated as |C| dx^p (no reference
      needed, and no uncertainty: three points fit exactly).

The planned spacing is dx = L / n with L the shorter side of the domain and n the fewest whole cells
whose predicted error, at the upper edge of the fit's 68 % confidence band, is within the target. Its cost:
particles from the layout, steps from the time-step limits at the start (as `check` computes them)
times the ladder's measured ratio of steps taken to that estimate, wall time as particles x steps
times the wall time per particle-step of the ladder's run with the most particle-steps (its CPU time
per particle-step gives the wall time on cores nothing else runs on; the per-step overhead of a
small ladder puts both on the safe side when the plan is much larger), memory per rank from this
process's baseline plus the benchmark's measured bytes per particle, and
snapshot disk from the ladder's measured bytes per particle per snapshot. The ladder runs on the
ranks the plan runs on (--np N), so its rates are N-rank rates; a --from-study ladder timed on other
ranks is scaled by --efficiency (an assumption, printed). --budget caps the wall time: past it the
plan says so and what the budget buys. --verify runs the planned setting and reports the achieved
error and wall time against the prediction.

Outputs (rank 0): OUT/study.csv (the ladder, reusable with --from-study), OUT/plan.json, the report.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from dataclasses import dataclass

import numpy as np

from psph.errors import PsphError
from psph.particles import FLUID
from psph.scene import load_scene
from psph.scene.layout import build_layout
from psph.studies import study
from psph.studies.measures import cavity_reference
from psph.studies.references import find_reference
from psph import timestep

# the error columns of a study row each measure plans on, for scored scenes
REFERENCE_MEASURES = {"max": "err_max", "l2": "err_l2", "centre-line": "err_centre_line"}
CAVITY_MEASURES = {"nusselt": "err_max", "velocity": "err_l2"}
# scalar measures of the last snapshot's fluid particles, planned by Richardson extrapolation
RICHARDSON_MEASURES = ("T-max", "T-mean", "speed-max")
# peak memory above the interpreter + Numba baseline, per owned particle: psph bench, 640 000 particles
# on 1 and 2 ranks (273-295 B, README Performance); rounded up
BYTES_PER_PARTICLE = 300.0
DEFAULT_LADDER = (2.0, 1.6, 1.25)  # ladder spacings, times the scene's dx, when --dx is not given
ASSUMED_EFFICIENCY = 0.9  # N-rank efficiency assumed when the ladder ran on other ranks
MAX_CELLS = 1 << 16  # the search for a spacing stops here (a 4-billion particle run)
SHORT_RUN = 1.0  # s: ladder runs shorter than this time the cost poorly
BUILD_LIMIT = 3_000_000  # above this many particles the steps are scaled, not computed


# --------------------------------------------------------------------------- options
def parse_target(text):
    """'1%' -> (0.01, True); '0.05' -> (0.05, False). The error must be > 0."""
    s = str(text).strip()
    percent = s.endswith("%")
    try:
        value = float(s[:-1] if percent else s)
    except ValueError:
        raise PsphError(f"--target: expected a number, or a number with % (got {text!r})") from None
    if not (value > 0 and math.isfinite(value)):
        raise PsphError(f"--target: must be > 0 (got {text!r})")
    return (value / 100.0 if percent else value), percent


def parse_duration(text):
    """'2h', '30m', '90s' or '90' (seconds) -> seconds."""
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*([smhd]?)\s*", str(text))
    try:
        value = float(m.group(1)) if m else math.nan
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise PsphError(f"--budget: expected a duration such as 90s, 30m or 2h (got {text!r})")
    return value * {"": 1, "s": 1, "m": 60, "h": 3600, "d": 86400}[m.group(2)]


def format_duration(seconds):
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


# --------------------------------------------------------------------------- error models
ONE_SIGMA = 0.5 * (1.0 + math.erf(1.0 / math.sqrt(2.0)))  # 0.8413: the one-sided level of +-1 sigma


def student_t_quantile(q, dof):
    """t with P(T <= t) = q for Student's t with `dof` degrees of freedom (q > 0.5), by bisection on the
    density integrated with the trapezoid rule (5e-6 accurate: enough for a confidence band)."""
    norm = math.gamma((dof + 1) / 2) / (math.sqrt(dof * math.pi) * math.gamma(dof / 2))

    def cdf(t):
        x = np.linspace(0.0, t, 4001)
        return 0.5 + float(np.trapezoid(norm * (1 + x * x / dof) ** (-(dof + 1) / 2), x))

    lo, hi = 0.0, 1e3
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < q else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass
class PowerLaw:
    """error(dx) = C dx^p, with the covariance of (log C, p) when the fit has residual freedom."""

    C: float
    p: float
    se_p: float = math.nan
    cov: np.ndarray | None = None  # of (log C, p)
    n: int = 0
    method: str = "least squares"
    extrapolated: float = math.nan  # Richardson: the extrapolated value f*

    def error(self, dx):
        return self.C * dx**self.p

    def log_band(self, dx):
        """Half-width in log(error) of the 68 % (one-sigma) confidence band of the fit at dx: the
        standard error of the prediction times Student's t at n - 2 degrees of freedom (0 without
        residual freedom)."""
        if self.cov is None:
            return 0.0
        g = np.array([1.0, math.log(dx)])
        return float(math.sqrt(max(g @ self.cov @ g, 0.0))) * student_t_quantile(ONE_SIGMA, self.n - 2)

    def upper(self, dx):
        """The upper edge of the one-sigma band."""
        return self.error(dx) * math.exp(self.log_band(dx))


def fit_power_law(dxs, errors):
    """Least squares of log(error) = log C + p log(dx). Standard errors from the residuals with n - 2
    degrees of freedom (none, and cov None, for two points)."""
    lx, le = np.log(np.asarray(dxs, dtype=float)), np.log(np.asarray(errors, dtype=float))
    n = len(lx)
    if n < 2 or np.ptp(lx) == 0:
        raise PsphError("the fit needs errors at two or more different dx")
    X = np.column_stack([np.ones(n), lx])
    coef, *_ = np.linalg.lstsq(X, le, rcond=None)
    cov, se = None, math.nan
    if n > 2:
        resid = le - X @ coef
        s2 = float(resid @ resid) / (n - 2)
        cov = s2 * np.linalg.inv(X.T @ X)
        se = float(math.sqrt(cov[1, 1]))
    return PowerLaw(C=float(math.exp(coef[0])), p=float(coef[1]), se_p=se, cov=cov, n=n)


def richardson(dxs, values):
    """f(dx) = f* + C dx^p through three (dx, f) points: (f*, C, p). p > 0 is found from
    (f1 - f2) / (f2 - f3) = (d1^p - d2^p) / (d2^p - d3^p), d1 > d2 > d3, by bisection."""
    (d1, f1), (d2, f2), (d3, f3) = sorted(zip(dxs, values), reverse=True)
    if not d1 > d2 > d3 > 0:
        raise PsphError("Richardson extrapolation needs three different dx")
    if f1 == f2 or f2 == f3 or (f1 - f2) / (f2 - f3) <= 0:
        raise PsphError(
            f"Richardson extrapolation: the measure does not change monotonically with dx "
            f"({f1:.6g}, {f2:.6g}, {f3:.6g} from coarse to fine), so the ladder is not in the "
            f"asymptotic range; try finer or more widely spaced --dx"
        )
    ratio = (f1 - f2) / (f2 - f3)

    def g(p):
        return (d1**p - d2**p) / (d2**p - d3**p)

    lo, hi = 1e-6, 30.0
    if not g(lo) < ratio < g(hi):
        raise PsphError(
            f"Richardson extrapolation: the measure's changes ({f1:.6g}, {f2:.6g}, {f3:.6g}) "
            f"imply no convergence order between 0 and 30; try other --dx"
        )
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < ratio else (lo, mid)
    p = 0.5 * (lo + hi)
    C = (f1 - f2) / (d1**p - d2**p)
    return f3 - C * d3**p, C, p


# --------------------------------------------------------------------------- what is measured
@dataclass
class Measure:
    name: str
    column: str  # the study row key (a Richardson measure: filled in from the snapshots)
    label: str
    units: str
    scale: float  # reference scale of a percentage target
    scale_text: str
    richardson: bool = False


def _reference_scale(name, comparison):
    P = comparison.params
    if name == "erf-half-planes":
        dT = abs(P["T_region"] - P["T_background"])
        return dT, f"the temperature step {dT:g} C"
    if name == "plate-fixed-walls":
        dT = abs(P["T_initial"] - P["T_wall"])
        return dT, f"the initial temperature difference {dT:g} C"
    if name == "poiseuille":
        return P["u0"], f"the steady peak speed u0 = {P['u0']:.4g} m/s"
    return math.nan, ""


def choose_measure(name, scene):
    """The Measure of --measure `name` (None: the scene's first) for this scene."""
    found = find_reference(scene, build_layout(scene))
    cavity = cavity_reference(scene)
    if found:
        own = REFERENCE_MEASURES
    elif cavity is not None:
        own = CAVITY_MEASURES
    else:
        own = {}
    name = name or (next(iter(own)) if own else RICHARDSON_MEASURES[0])
    if name in RICHARDSON_MEASURES:
        quantity, kind = name.split("-")
        return Measure(
            name,
            name,
            f"{kind} {quantity} of the fluid (Richardson-estimated error)",
            "C" if quantity == "T" else "m/s",
            math.nan,
            "",
            richardson=True,
        )
    if name not in own:
        have = ", ".join(list(own) + list(RICHARDSON_MEASURES))
        raise PsphError(f"--measure: {name!r} is not measured for this scene; choose from {have}")
    if found:
        ref, comparison = found
        labels = study.measure_labels(comparison.quantity)
        scale, text = _reference_scale(ref, comparison)
        return Measure(name, own[name], labels[own[name]], comparison.units, scale, text)
    return Measure(
        name, own[name], study.CAVITY_LABELS[own[name]] + " (relative)", "", 1.0, "the de Vahl Davis (1983) value"
    )


def scalar_measure(run_dir, name):
    """max T, mean T or max speed of the fluid particles in a run's last snapshot."""
    from psph.io.snapshots import read_snapshot

    fields, _ = read_snapshot(os.path.join(run_dir, "snapshots.h5"))
    fl = fields["kind"] == FLUID
    if name == "T-max":
        return float(fields["T"][fl].max())
    if name == "T-mean":
        return float(fields["T"][fl].mean())
    return float(np.hypot(fields["vx"][fl], fields["vy"][fl]).max())


# --------------------------------------------------------------------------- the ladder
def read_study_csv(path):
    if not os.path.isfile(path):
        raise PsphError(f"--from-study: no such file {path}; run `python -m psph study` (or plan) first")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"dx", "kernel", "dt_safety", "particles", "steps", "wall_s", "ranks", "end_time", "status"}
    if not rows or not need <= set(rows[0]):
        raise PsphError(f"--from-study: {path} is not a study.csv (needs the columns {', '.join(sorted(need))})")
    ints = ("particles", "material_particles", "ranks", "steps", "n_measured", "run")
    for r in rows:
        for k, v in r.items():
            if k in ints:
                r[k] = int(float(v)) if v not in ("", None) else 0
            elif k not in ("kernel", "status", "reference", "pareto"):
                try:
                    r[k] = float(v) if v not in ("", None) else math.nan
                except ValueError:
                    pass
    return rows


def add_scalar_measures(rows, runs_dir, measure):
    for r in rows:
        path = os.path.join(runs_dir, study.Setting(r["dx"], r["kernel"], r["dt_safety"]).tag())
        if r["status"] == "ok" and not os.path.isfile(os.path.join(path, "snapshots.h5")):
            raise PsphError(
                f"--measure {measure.name}: the ladder's run {path} has no snapshots.h5 (Richardson "
                f"reads the measure from each run's last snapshot)"
            )
        r[measure.column] = scalar_measure(path, measure.name) if r["status"] == "ok" else math.nan


def default_ladder(base):
    L = min(float(s) for s in base["domain"]["size"])
    cells = L / float(base["particles"]["dx"])
    return [L / max(3, round(cells / f)) for f in DEFAULT_LADDER]


def load_load():
    try:
        return os.getloadavg()[0]
    except OSError:
        return math.nan


# --------------------------------------------------------------------------- cost
@dataclass
class CostModel:
    per_particle_step: float  # wall s per particle-step, of the ladder's largest run
    ladder_ranks: int
    ranks: int
    efficiency: float  # applied when ranks != ladder_ranks
    steps_ratio: float  # measured steps / the check estimate, from the ladder
    bytes_per_particle_snapshot: float
    baseline_mb: float
    cpu_per_particle_step: float = math.nan  # the same in CPU s of one rank (nan: not in the ladder)

    def _scaled(self, rate, particles, steps):
        t = rate * steps * particles
        if self.ranks != self.ladder_ranks:
            t *= self.ladder_ranks / (self.ranks * self.efficiency)
        return t

    def wall(self, particles, steps):
        return self._scaled(self.per_particle_step, particles, steps)

    def cpu_time(self, particles, steps):
        """CPU seconds of one rank: the wall time on cores nothing else runs on."""
        return self._scaled(self.cpu_per_particle_step, particles, steps)


def particle_step_rate(rows, key="wall_s"):
    """Seconds (column `key`) per particle-step of the run with the most particle-steps: the one closest
    to the planned setting, and the least affected by per-step overhead and start-up."""
    big = max((r for r in rows if r["status"] == "ok"), key=lambda r: r["steps"] * r["particles"])
    return float(big[key]) / max(1, big["steps"] * big["particles"])


def check_dt(scene):
    """(limit name, dt) at the start, as `check` computes them (settling off: the limits at t = 0)."""
    from psph.parallel import Comm
    from psph.simulation import Simulation

    quick = dict(scene, initial=dict(scene["initial"], settle_time=0.0))
    fixed = float(scene["time"].get("dt", 0.0) or 0.0)
    name, value = timestep.binding(Simulation(quick, Comm.local()).state.limits)
    return ("fixed", fixed) if fixed > 0 else (name, value)


H_POWER = {"viscous": 2.0, "conduction": 2.0, "cfl": 1.0, "force": 0.5, "fixed": 0.0}


class Planner:
    """Setting -> particles, steps, wall, memory, disk, for one (kernel, dt-safety) group."""

    def __init__(self, case, overrides, keys, end_time, cost):
        self.case, self.overrides, self.keys, self.end_time, self.cost = case, overrides, keys, end_time, cost
        self._cache = {}

    def scene(self, setting):
        return study.load_scene_with(self.case, self.overrides, setting, self.keys, self.end_time)

    def check(self, setting):
        """(particles, fluid particles, limit, dt) of a setting; built for real up to BUILD_LIMIT particles."""
        key = (round(setting.dx, 15), setting.kernel, setting.safety)
        if key not in self._cache:
            scene = self.scene(setting)
            lay = build_layout(scene)
            total, fluid = lay.n_total, lay.count(FLUID)
            lay.release()
            if total <= BUILD_LIMIT:
                name, dt = check_dt(scene)
                self._cache[key] = (total, fluid, name, dt, True)
            else:
                # scaled from a coarser setting's limit by the power of h that limit goes with
                ref = study.Setting(setting.dx * (total / BUILD_LIMIT) ** 0.5 * 1.01, setting.kernel, setting.safety)
                _, _, name, dt_ref, _ = self.check(ref)
                self._cache[key] = (total, fluid, name, dt_ref * (setting.dx / ref.dx) ** H_POWER[name], False)
        return self._cache[key]

    def bill(self, setting, snapshots):
        total, fluid, name, dt, computed = self.check(setting)
        steps = max(1, math.ceil(self.end_time / dt * self.cost.steps_ratio))
        wall = self.cost.wall(total, steps)
        ranks = self.cost.ranks
        memory = self.cost.baseline_mb + total / ranks * BYTES_PER_PARTICLE / 2**20
        disk = total * snapshots * self.cost.bytes_per_particle_snapshot
        return dict(
            dx=setting.dx,
            kernel=setting.kernel,
            dt_safety=setting.safety,
            particles=total,
            fluid_particles=fluid,
            limit=name,
            dt=dt,
            dt_computed=computed,
            steps=steps,
            wall_s=wall,
            cpu_s=self.cost.cpu_time(total, steps),
            ranks=ranks,
            memory_mb_per_rank=memory,
            snapshots=snapshots,
            disk_bytes=disk,
        )


# --------------------------------------------------------------------------- the plan of one group
def group_model(points, measure):
    """The error model of one group's ladder points [(dx, value)]."""
    if measure.richardson:
        pts = sorted(points, reverse=True)[-3:]
        if len(pts) < 3:
            raise PsphError(
                f"--measure {measure.name}: Richardson extrapolation needs three resolutions (give three --dx values)"
            )
        f_star, C, p = richardson([d for d, _ in pts], [v for _, v in pts])
        return PowerLaw(C=abs(C), p=p, n=3, method="Richardson", extrapolated=f_star)
    return fit_power_law([d for d, _ in points], [v for _, v in points])


def cells_for(model, target, L, n_min):
    """The fewest whole cells n >= n_min across L whose upper prediction at dx = L/n is <= target
    (None: not within MAX_CELLS)."""

    def ok(n):
        return model.upper(L / n) <= target

    if ok(n_min):
        return n_min
    hi = n_min
    while not ok(hi):
        hi *= 2
        if hi > MAX_CELLS:
            return None
    lo = hi // 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def budget_cells(planner, kernel, safety, L, n_lo, n_hi, budget, snapshots):
    """The most cells in [n_lo, n_hi] whose predicted wall time is within the budget (None: not n_lo)."""

    def fits(n):
        return planner.bill(study.Setting(L / n, kernel, safety), snapshots)["wall_s"] <= budget

    if not fits(n_lo):
        return None
    lo, hi = n_lo, n_hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


# --------------------------------------------------------------------------- the command
def run_plan(args, comm):
    target_value, percent = parse_target(args.target)
    budget = parse_duration(args.budget) if args.budget else math.inf
    efficiency = float(args.efficiency) if args.efficiency is not None else ASSUMED_EFFICIENCY
    if not 0 < efficiency <= 1.5:
        raise PsphError(f"--efficiency: expected a parallel efficiency in (0, 1.5] (got {args.efficiency})")
    overrides = list(args.overrides or [])
    ranks = comm.size

    def say(msg=""):
        if comm.rank == 0:
            print(msg, flush=True)

    base = load_scene(args.scene, overrides)
    measure = choose_measure(args.measure, base)
    if percent and not measure.richardson and not math.isfinite(measure.scale):
        raise PsphError(
            "--target: a percentage needs a reference scale, which this scene's reference lacks; "
            "give the target in the error's units"
        )
    from psph.io.paths import output_root

    out = comm.root_verdict(output_root, args.out, base["name"], "plan-")
    if args.from_study:
        if args.dx or args.kernel or args.dt_safety or args.end_time is not None:
            raise PsphError(
                "--from-study: the ladder comes from the file; drop --dx, --kernel, --dt-safety and --end-time"
            )
        rows = read_study_csv(args.from_study)
        keys = study.safety_keys(base)
        end_times = sorted({r["end_time"] for r in rows if r["status"] == "ok"})
        end_time = end_times[-1] if end_times else float(base["time"]["end"])
        ladder_ranks = max(r["ranks"] for r in rows)
        runs_dir = os.path.join(os.path.dirname(os.path.abspath(args.from_study)), "runs")
        say(
            f"psph plan {base['name']}: ladder of {len(rows)} runs from {args.from_study} (t = {end_time:.4g} s, "
            f"timed on {ladder_ranks} rank(s))"
        )
        load = (math.nan, math.nan)
    else:
        dxs = study.parse_numbers(args.dx, "--dx") if args.dx else default_ladder(base)
        kernels = study.parse_kernels(args.kernel) if args.kernel else []
        safeties = study.parse_numbers(args.dt_safety, "--dt-safety") if args.dt_safety else []
        base, keys, settings = study.build_ladder(args.scene, overrides, dxs, kernels, safeties)
        # the reference's time limit shrinks with dx (its margin is in h): leave room for finer settings
        finer = [study.Setting(min(dxs) / 4, st.kernel, st.safety) for st in settings[:1]]
        end_time = study.choose_end_time(args.scene, base, keys, settings + finer, overrides, args.end_time, say)
        say(
            f"psph plan {base['name']}: ladder of {len(settings)} runs to t = {end_time:.4g} s on {ranks} rank(s), "
            f"output in {out}"
        )
        study.warm_up(args.scene, keys, overrides, settings, comm)
        rows, load_start = [], load_load()
        for i, st in enumerate(settings):
            row = study.run_one(i, st, args.scene, keys, overrides, end_time, comm, out)
            rows.append(row)
            say(
                f"  [{i + 1}/{len(settings)}] dx {st.dx:.6g} m, {st.kernel}, dt-safety {st.safety:g}: "
                f"{row['particles']} particles, {row['steps']} steps, {row['wall_s']:.3g} s ({row['status']})"
            )
        load = (load_start, load_load())
        rows = comm.bcast(rows if comm.rank == 0 else None)  # the scores live on rank 0
        ladder_ranks = ranks
        runs_dir = os.path.join(out, "runs")
        if comm.rank == 0:
            os.makedirs(out, exist_ok=True)
            study.write_csv(os.path.join(out, "study.csv"), rows)
    if measure.richardson:
        if comm.rank == 0:
            add_scalar_measures(rows, runs_dir, measure)
        rows = comm.bcast(rows if comm.rank == 0 else None)

    ladder = Ladder(rows, keys, end_time, ladder_ranks, runs_dir, load)
    goal = Goal(measure, target_value, percent, budget, efficiency)
    result = plan_from_rows(args, comm, base, ladder, goal)
    chosen = result.get("plan")
    if args.verify and chosen is not None:
        result["verify"] = verify(args, comm, keys, overrides, end_time, out, chosen, measure, result, say)
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        with open(os.path.join(out, "plan.json"), "w") as f:
            json.dump(result, f, indent=1, default=float)
        say(
            f"output: {os.path.join(out, 'plan.json')}"
            + ("" if args.from_study else f", {os.path.join(out, 'study.csv')}")
        )
    return 0


@dataclass
class Ladder:
    """The runs a plan is fitted to: their rows (as in study.csv), the scene keys of the dt safety, the
    end time, the ranks they were timed on, the directory of their runs and the machine load then."""

    rows: list
    keys: dict
    end_time: float
    ranks: int
    runs_dir: str
    load: tuple


@dataclass(frozen=True)
class Goal:
    """What the plan is for: the measure, its target (a value, or a percentage of the measure's
    scale), the wall-time budget in s and the parallel efficiency assumed on other rank counts."""

    measure: Measure
    target_value: float
    percent: bool
    budget: float
    efficiency: float


def plan_from_rows(args, comm, base, ladder: Ladder, goal: Goal):
    """The error model of each (kernel, dt-safety) group, its planned setting and bill, and the cheapest
    within the budget (reported on rank 0); every rank computes the same from the same rows."""
    rows, keys, end_time, ladder_ranks, runs_dir, load = (
        ladder.rows,
        ladder.keys,
        ladder.end_time,
        ladder.ranks,
        ladder.runs_dir,
        ladder.load,
    )
    measure, target_value, percent, budget, efficiency = (
        goal.measure,
        goal.target_value,
        goal.percent,
        goal.budget,
        goal.efficiency,
    )
    ranks = comm.size
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(r.get(measure.column, math.nan))]
    if not ok:
        raise PsphError(
            f"the ladder has no finished run with a {measure.name} value: every run "
            f"{'/'.join(sorted({r['status'] for r in rows}))}"
        )
    finest = min(ok, key=lambda r: r["dx"])
    L = min(float(s) for s in base["domain"]["size"])
    timed_cpu = all(math.isfinite(r.get("cpu_s", math.nan)) and r["cpu_s"] > 0 for r in ok)
    cost = CostModel(
        particle_step_rate(ok),
        ladder_ranks,
        ranks,
        efficiency,
        1.0,
        0.0,
        baseline_mb(),
        particle_step_rate(ok, "cpu_s") if timed_cpu else math.nan,
    )
    planner = Planner(args.scene, list(args.overrides or []), keys, end_time, cost)
    # steps: the check estimate of the finest ladder run against the steps it took
    _, _, _, dt0, _ = planner.check(study.Setting(finest["dx"], finest["kernel"], finest["dt_safety"]))
    cost.steps_ratio = finest["steps"] / (end_time / dt0)
    cost.bytes_per_particle_snapshot = snapshot_bytes(runs_dir, finest)
    interval = float(base["time"].get("output_interval") or end_time / 10)
    snapshots = int(math.floor(end_time / interval + 1e-9)) + 1

    groups = {}
    for r in ok:
        groups.setdefault((r["kernel"], r["dt_safety"]), []).append(r)
    plans, lines = [], []
    for (kernel, safety), grp in sorted(groups.items()):
        points = [(r["dx"], r[measure.column]) for r in grp]
        if measure.richardson:
            model = group_model(points, measure)
            ladder_errors = {r["dx"]: abs(r[measure.column] - model.extrapolated) for r in grp}
            scale = abs(model.extrapolated)
        else:
            positive = [(d, v) for d, v in points if v > 0]
            if len({d for d, _ in positive}) < 2:
                raise PsphError(
                    f"{kernel}, dt-safety {safety:g}: the fit needs errors at two or more dx "
                    f"(the ladder has {len(positive)}); give more --dx values"
                )
            model = group_model(positive, measure)
            ladder_errors = dict(positive)
            scale = measure.scale
        target = target_value * scale if percent else target_value
        n_min = max(1, round(L / max(d for d, _ in points)))
        entry = dict(
            kernel=kernel,
            dt_safety=safety,
            method=model.method,
            C=model.C,
            order=model.p,
            order_se=model.se_p,
            points=len(points),
            target=target,
            extrapolated=model.extrapolated,
            scale=scale if percent else None,
            ladder=[
                dict(
                    dx=r["dx"],
                    particles=r["particles"],
                    steps=r["steps"],
                    wall_s=r["wall_s"],
                    cpu_s=r.get("cpu_s", math.nan),
                    error=ladder_errors.get(r["dx"], math.nan),
                )
                for r in sorted(grp, key=lambda r: -r["dx"])
            ],
        )
        if model.p <= 0:
            entry["unreachable"] = (
                f"the error does not fall as dx falls (observed order {model.p:.2f}): "
                f"no spacing reaches it with {kernel}, dt-safety {safety:g}"
            )
        else:
            n = cells_for(model, target, L, n_min)
            if n is None:
                entry["unreachable"] = (
                    f"{kernel}, dt-safety {safety:g} would need more than {MAX_CELLS} cells "
                    f"across {L:.4g} m (order {model.p:.2f})"
                )
            else:
                setting = study.Setting(L / n, kernel, safety)
                entry.update(
                    cells=n,
                    bill=planner.bill(setting, snapshots),
                    error=model.error(setting.dx),
                    error_upper=model.upper(setting.dx),
                    error_lower=model.error(setting.dx) / math.exp(model.log_band(setting.dx)),
                )
                if entry["bill"]["wall_s"] > budget:
                    m = budget_cells(planner, kernel, safety, L, n_min, n, budget, snapshots)
                    if m is not None:
                        st = study.Setting(L / m, kernel, safety)
                        entry["buys"] = dict(
                            cells=m,
                            bill=planner.bill(st, snapshots),
                            error=model.error(st.dx),
                            error_upper=model.upper(st.dx),
                        )
                plans.append(entry)
        lines.append(entry)

    within = [e for e in plans if e["bill"]["wall_s"] <= budget]
    chosen = min(within, key=lambda e: e["bill"]["wall_s"]) if within else None
    result = dict(
        scene=base["name"],
        measure=measure.name,
        label=measure.label,
        units=measure.units,
        target=args.target,
        percent=percent,
        end_time=end_time,
        ranks=ranks,
        ladder_ranks=ladder_ranks,
        load_average=list(load),
        budget_s=budget if math.isfinite(budget) else None,
        cost=dict(
            per_particle_step_s=cost.per_particle_step,
            cpu_per_particle_step_s=cost.cpu_per_particle_step,
            steps_ratio=cost.steps_ratio,
            efficiency=efficiency if ranks != ladder_ranks else None,
            bytes_per_particle_snapshot=cost.bytes_per_particle_snapshot,
            baseline_mb=cost.baseline_mb,
        ),
        groups=lines,
        plan=chosen,
    )
    if comm.rank == 0:
        report(result, measure, L, budget, cost, snapshots)
    return result


def baseline_mb():
    from psph.studies.bench import resident_mb

    return float(resident_mb())


def snapshot_bytes(runs_dir, row):
    """Bytes per particle per snapshot of a ladder run: its snapshots.h5 and the per-step files it links
    (snapshots.d/), over particles x snapshots."""
    from psph.io.snapshots import list_steps

    run_dir = os.path.join(runs_dir, study.Setting(row["dx"], row["kernel"], row["dt_safety"]).tag())
    path = os.path.join(run_dir, "snapshots.h5")
    try:
        count = len(list_steps(path))
        steps_dir = os.path.join(run_dir, "snapshots.d")
        linked = [os.path.join(steps_dir, f) for f in os.listdir(steps_dir)] if os.path.isdir(steps_dir) else []
        total = os.path.getsize(path) + sum(os.path.getsize(f) for f in linked)
        return total / max(1, count * row["particles"])
    except (OSError, PsphError):
        return 8.0 * 12  # the snapshot fields in float64/int64 (no run to measure)


# --------------------------------------------------------------------------- output
def _units(measure):
    return {"C": " C", "m/s": " m/s", "": ""}[measure.units]


def _err(v, measure, scale=None):
    """An error in the measure's units; with a reference scale, also in percent of it."""
    if measure.units == "":
        return f"{100 * v:.3g} %"
    text = f"{v:.3g}{_units(measure)}"
    return text + (f" ({100 * v / scale:.3g} %)" if scale and math.isfinite(scale) else "")


def _bytes(n):
    for unit, size in (("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def report(result, measure, L, budget, cost, snapshots):
    first = result["groups"][0]
    how = (
        (
            "percent of "
            + (measure.scale_text or f"the extrapolated value |f*| = {abs(first['extrapolated']):.6g}{_units(measure)}")
        )
        if result["percent"]
        else ("in the error's units" + (f" ({measure.units})" if measure.units else " (relative error)"))
    )
    print(
        f"target: {measure.label} <= {_err(first['target'], measure, first['scale'])} "
        f"(--target {result['target']}: {how})"
    )
    lo, hi = result["load_average"]
    if math.isfinite(lo):
        print(
            f"ladder timed at a load average of {lo:.2f} (start) and {hi:.2f} (end) on a machine of "
            f"{os.cpu_count()} cores"
        )
    for e in result["groups"]:
        print(f"{e['kernel']}, dt-safety {e['dt_safety']:g}:")
        print("      dx [m]  particles     steps   wall [s]    CPU [s]  error")
        for r in e["ladder"]:
            print(
                f"  {r['dx']:10.5g}  {r['particles']:9d}  {r['steps']:8d}  {r['wall_s']:9.3g}  {r['cpu_s']:9.3g}  "
                f"{_err(r['error'], measure, e['scale'])}"
            )
        if e["method"] == "Richardson":
            print(
                f"  Richardson extrapolation through the three finest runs (no reference for this measure): "
                f"f* = {e['extrapolated']:.6g}{_units(measure)}, observed order {e['order']:.2f}, error estimated "
                f"as |f - f*| = {e['C']:.3g} dx^{e['order']:.2f} (three points fit exactly: no uncertainty)"
            )
        else:
            se = (
                f" +- {e['order_se']:.2f} (standard error, {e['points'] - 2} degree(s) of freedom)"
                if math.isfinite(e["order_se"])
                else " (two runs: exact fit, no uncertainty)"
            )
            print(f"  fit error = {e['C']:.3g} dx^{e['order']:.2f}: observed order {e['order']:.2f}{se}")
        if "unreachable" in e:
            print(f"  {e['unreachable']}")
            continue
        print(f"  needs {e['cells']} cells across {L:.4g} m: {_summary(e['bill'], e, measure, e['scale'])}")
        if "buys" in e:
            print(
                f"  the budget {format_duration(budget)} buys {e['buys']['cells']} cells: "
                f"{_summary(e['buys']['bill'], e['buys'], measure, e['scale'])}"
            )
        elif e["bill"]["wall_s"] > budget:
            print(f"  the budget {format_duration(budget)} does not buy even the coarsest ladder setting")
    chosen = result["plan"]
    if chosen is None:
        reachable = [e for e in result["groups"] if "unreachable" not in e]
        if not reachable:
            print(
                "plan: the target is out of reach on this ladder: "
                + "; ".join(e["unreachable"] for e in result["groups"])
            )
        else:
            best = min(reachable, key=lambda e: e["bill"]["wall_s"])
            buys = best.get("buys")
            print(
                f"plan: the target is out of reach within the budget {format_duration(budget)}: the cheapest "
                f"setting that reaches it needs {format_duration(best['bill']['wall_s'])}"
                + (
                    f"; the budget buys dx = {buys['bill']['dx']:.5g} m ({buys['cells']} cells, {best['kernel']}, "
                    f"dt-safety {best['dt_safety']:g}) with a predicted error of "
                    f"{_err(buys['error'], measure, best['scale'])}"
                    if buys
                    else "; the budget buys none of the planned settings"
                )
            )
        return
    bill = chosen["bill"]
    longest = max(r["wall_s"] for e in result["groups"] for r in e["ladder"])
    if longest < SHORT_RUN:
        print(
            f"note: the longest ladder run took {longest:.2g} s: timings that short are mostly noise and "
            f"start-up, so the predicted wall time is rough (a finer ladder times better)"
        )
    print(
        f"plan: dx = {bill['dx']:.6g} m ({chosen['cells']} cells across {L:.4g} m), kernel {bill['kernel']}, "
        f"dt-safety {bill['dt_safety']:g}"
    )
    sc = chosen["scale"]
    print(
        f"  predicted error {_err(chosen['error'], measure, sc)} (68 % band of the fit: "
        f"{_err(chosen['error_lower'], measure, sc)} to {_err(chosen['error_upper'], measure, sc)}; the upper "
        f"value is within the target {_err(chosen['target'], measure, sc)})"
    )
    print(
        f"  {bill['particles']} particles ({bill['fluid_particles']} fluid), {bill['steps']} steps to "
        f"t = {result['end_time']:.4g} s (dt {bill['dt']:.4g} s, {bill['limit']} limit, "
        f"{'as check computes it' if bill['dt_computed'] else 'scaled from a coarser setting'}; the ladder "
        f"took {cost.steps_ratio:.3f} times the steps that estimate gives)"
    )
    scaling = (
        f"; scaled from the ladder's {cost.ladder_ranks} rank(s) at an assumed efficiency {cost.efficiency:g} "
        f"(set --efficiency)"
        if cost.ranks != cost.ladder_ranks
        else ""
    )
    print(
        f"  predicted wall time {format_duration(bill['wall_s'])} on {bill['ranks']} rank(s) (the largest ladder "
        f"run's {cost.per_particle_step:.3g} s per particle-step{scaling})"
    )
    if math.isfinite(cost.cpu_per_particle_step):
        print(
            f"  predicted CPU time {format_duration(bill['cpu_s'])} per rank ({cost.cpu_per_particle_step:.3g} s per "
            f"particle-step): the wall time on cores nothing else runs on"
        )
    print(
        f"  memory about {bill['memory_mb_per_rank']:.0f} MB per rank ({cost.baseline_mb:.0f} MB baseline + "
        f"{BYTES_PER_PARTICLE:.0f} B per particle); snapshots {bill['snapshots']} x "
        f"{_bytes(bill['disk_bytes'] / bill['snapshots'])} = {_bytes(bill['disk_bytes'])} at the scene's "
        f"output interval"
    )


def _summary(bill, e, measure, scale):
    return (
        f"dx = {bill['dx']:.5g} m, {bill['particles']} particles, {bill['steps']} steps, "
        f"{format_duration(bill['wall_s'])} on {bill['ranks']} rank(s), predicted error "
        f"{_err(e['error'], measure, scale)} (68 % band up to {_err(e['error_upper'], measure, scale)})"
    )


# --------------------------------------------------------------------------- --verify
def verify(args, comm, keys, overrides, end_time, out, chosen, measure, result, say):
    bill = chosen["bill"]
    setting = study.Setting(bill["dx"], bill["kernel"], bill["dt_safety"])
    say(
        f"verify: running dx = {setting.dx:.6g} m, {setting.kernel}, dt-safety {setting.safety:g} "
        f"on {comm.size} rank(s)"
    )
    load_start = load_load()
    row = study.run_one(
        len(chosen["ladder"]), setting, args.scene, keys, overrides, end_time, comm, os.path.join(out, "verify")
    )
    load_end = load_load()
    if comm.rank != 0:
        return None
    if measure.richardson:
        value = scalar_measure(os.path.join(out, "verify", "runs", setting.tag()), measure.name)
        error = abs(value - chosen["extrapolated"])
    else:
        error = row[measure.column]
    ratio = row["wall_s"] / bill["wall_s"]
    sc = chosen["scale"]
    within = row["status"] == "ok" and error <= chosen["target"]
    cpu_ratio = row["cpu_s"] / bill["cpu_s"]
    cpu = (
        f"; CPU {format_duration(row['cpu_s'])}, predicted {format_duration(bill['cpu_s'])}: measured / "
        f"predicted = {cpu_ratio:.2f}"
        if math.isfinite(cpu_ratio)
        else ""
    )
    print(
        f"verify: {row['particles']} particles, {row['steps']} steps (predicted {bill['steps']}): "
        f"error {_err(error, measure, sc)}{' (estimated from f*)' if measure.richardson else ''}, "
        f"{'within' if within else 'NOT within'} the target {_err(chosen['target'], measure, sc)} "
        f"(predicted {_err(chosen['error'], measure, sc)}); wall {format_duration(row['wall_s'])}, predicted "
        f"{format_duration(bill['wall_s'])}: measured / predicted = {ratio:.2f}{cpu} (load average "
        f"{load_start:.2f} to {load_end:.2f}); status {row['status']}"
    )
    return dict(
        error=error,
        within_target=within,
        wall_s=row["wall_s"],
        cpu_s=row["cpu_s"],
        steps=row["steps"],
        particles=row["particles"],
        wall_ratio=ratio,
        cpu_ratio=cpu_ratio,
        status=row["status"],
        load_average=[load_start, load_end],
    )
