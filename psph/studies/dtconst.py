"""`python -m psph dtconst [SCENE]`: the paper's trial-and-error search for the constant of eq. (4).

    dt <= C rho cp h^2 / kappa                                          (4)

Peacock & Holmes ran their solid conduction problem (motion off) with several C and found
convergence up to C = 0.5, then used 0.25 for a factor of safety. This runs SCENE (default
`solid-conduction`; motion must be off so eq. 4 is the only limit) once per --constants value
with time.conduction = C and automatic steps, plus a reference run with a small C, and reports
for each C (table, OUT/dtconst.csv, OUT/dtconst.png):

  status       ok, or blow-up (the run's own checks, e.g. the maximum principle)
  overshoot    how far T left the range of the initial and boundary temperatures, over all
               outputs (conduction obeys a maximum principle, so > 0 means an unstable step)
  err_max      max |T - T_reference| over the material at the end, in degrees C
  verdict      converged (ok, no overshoot, err_max <= --tolerance of the T range),
               inaccurate (stable but not converged) or unstable
and the largest converged C, to set beside the paper's 0.5.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from psph.errors import PsphError
from psph.studies.study import parse_numbers
from psph.studies.sweep import apply_end_time, format_table, run_variant, write_csv

COLUMNS = ("constant", "status", "steps", "dt", "wall_s", "overshoot", "err_max", "verdict")
UNITS = {"dt": "s", "overshoot": "C", "err_max": "C"}  # temperatures in degrees C, as in the scene
PAPER_CONVERGED, PAPER_USED = 0.5, 0.25


def parse_constants(text) -> list[float]:
    return sorted(parse_numbers(text, "--constants"))


def run_dtconst(args, comm) -> int:
    from psph.io.diagnostics import read_diagnostics
    from psph.io.snapshots import read_snapshot
    from psph.particles import FLUID
    from psph.scene import load_scene
    from psph.scene.layout import build_layout

    constants = parse_constants(args.constants)
    if not args.reference > 0:
        raise PsphError(f"--reference: must be > 0 (got {args.reference})")
    if args.reference >= min(constants):
        raise PsphError(
            f"--reference {args.reference:g}: must be smaller than every constant tried (smallest {min(constants):g})"
        )
    base = apply_end_time(load_scene(args.scene, args.overrides), args.end_time)
    if base["physics"]["motion"]:
        raise PsphError(
            f"{args.scene}: dtconst studies eq. 4 alone, so the scene must not move; "
            "--set physics.motion=false (or use solid-conduction)"
        )
    if not base["physics"]["conduction"]:
        raise PsphError(f"{args.scene}: physics.conduction is off; nothing to time-step")
    T_lo, T_hi = build_layout(base).T_range
    from psph.io.paths import output_root

    out = comm.root_verdict(output_root, args.out, base["name"], "dtconst-")
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        print(
            f"dtconst {base['name']}: time.conduction = {', '.join(f'{c:g}' for c in constants)} "
            f"(reference {args.reference:g}) to t = {base['time']['end']:g} s on {comm.size} rank(s) -> {out}",
            flush=True,
        )
    t0 = time.perf_counter()
    runs = [("reference", args.reference)] + [(f"C-{c:g}", c) for c in constants]
    results = {}
    for tag, c in runs:
        scene = {**base, "time": dict(base["time"], conduction=float(c), dt=0.0)}
        run_dir = os.path.join(out, tag)
        results[tag] = (c, run_dir, run_variant(scene, comm, run_dir, progress=not args.no_progress))
        if comm.rank == 0:
            r = results[tag][2]
            print(
                f"  C = {c:g}: {r['status']} at t = {r['time']:.4g} s, {r['steps']} steps, {r['wall_s']:.1f} s",
                flush=True,
            )
    if comm.rank != 0:
        return 0
    ref_dir = results["reference"][1]
    if results["reference"][2]["status"] != "ok":
        raise PsphError(f"the reference run (C = {args.reference:g}) blew up; use a smaller --reference")
    ref, _ = read_snapshot(os.path.join(ref_dir, "snapshots.h5"))
    material = ref["kind"] == FLUID
    span = max(T_hi - T_lo, 1e-300)
    rows = []
    for tag, (c, run_dir, r) in results.items():
        if tag == "reference":
            continue
        diag = read_diagnostics(os.path.join(run_dir, "diagnostics.csv"))
        overshoot = max(float(np.max(diag["T_max"])) - T_hi, T_lo - float(np.min(diag["T_min"])), 0.0)
        err = float("nan")
        if r["status"] == "ok":
            fields, _ = read_snapshot(os.path.join(run_dir, "snapshots.h5"))
            err = float(np.max(np.abs(fields["T"][material] - ref["T"][material])))
        if r["status"] != "ok" or overshoot > 1e-9 * span:
            verdict = "unstable"
        elif err <= args.tolerance * span:
            verdict = "converged"
        else:
            verdict = "inaccurate"
        dt = r["time"] / r["steps"] if r["steps"] else float("nan")  # mean step
        rows.append(
            dict(
                constant=c,
                status=r["status"],
                steps=r["steps"],
                dt=dt,
                wall_s=r["wall_s"],
                overshoot=overshoot,
                err_max=err,
                verdict=verdict,
            )
        )
    write_csv(os.path.join(out, "dtconst.csv"), rows, COLUMNS)
    png = plot_dtconst(rows, os.path.join(out, "dtconst.png"), args.tolerance * span, base["name"])
    print(format_table(rows, COLUMNS, UNITS))
    good = [r["constant"] for r in rows if r["verdict"] == "converged"]
    best = f"{max(good):g}" if good else "none"
    print(
        f"dtconst: largest converged constant {best} (paper: converged up to {PAPER_CONVERGED:g}, "
        f"uses {PAPER_USED:g}); tolerance {args.tolerance:g} of the T range = {args.tolerance * span:.3g} C; "
        f"{time.perf_counter() - t0:.1f} s; {out}/dtconst.csv, {png}"
    )
    return 0


def plot_dtconst(rows, png_path, tolerance, name) -> str:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = {"converged": "tab:green", "inaccurate": "tab:orange", "unstable": "tab:red"}
    floor = tolerance * 1e-3
    for verdict, colour in colours.items():
        pts = [(r["constant"], r["err_max"]) for r in rows if r["verdict"] == verdict]
        if pts:
            xs = [p[0] for p in pts]
            ys = [p[1] if math.isfinite(p[1]) else 0.0 for p in pts]
            ys = [max(y, floor) for y in ys]
            marker = "x" if verdict == "unstable" else "o"
            ax.scatter(xs, ys, c=colour, marker=marker, label=verdict, zorder=3)
    ax.axhline(tolerance, color="0.5", ls=":", label="tolerance")
    ax.axvline(PAPER_CONVERGED, color="tab:blue", ls="--", lw=1, label="paper: converged (0.5)")
    ax.axvline(PAPER_USED, color="tab:blue", ls=":", lw=1, label="paper: used (0.25)")
    ax.set_yscale("log")
    ax.set_xlabel("constant C in dt = C rho cp h^2 / kappa (eq. 4)")
    ax.set_ylabel("max |T - T_reference| [°C] at the end")
    ax.set_title(f"{name}: time-step constant of eq. 4 (unstable runs at the floor)", fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(png_path, dpi=100)
    return png_path
