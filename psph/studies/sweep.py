"""`python -m psph sweep SCENE --set KEY=v1,v2,...`: one scene run once per value of one key.

The sweep axis is the one --set whose value holds commas outside brackets (e.g.
``--set eos.gamma=1,2,4,7``; ``--set physics.gravity=[0,-0.01]`` is an ordinary fixed value),
or --sweep KEY=v1,v2,... ; exactly one axis. Every other --set applies to all variants. The
variants run one after another (on the ranks the sweep was started with), each into
OUT/<key>-<value>/ as an ordinary run; a variant that blows up keeps its last good snapshot and
the sweep goes on. Then rank 0 draws OUT/sweep.png, the last snapshot of every variant side by
side on one colour scale, each panel titled by its parameters (the paper's Figs. 3 and 4), and
writes OUT/sweep.csv and the table below: status, time reached, steps, wall time, and measured
on the fluid of the last good snapshot (at snapshot_t; before the blow-up if there was one):

  max_speed, kinetic_energy    largest |v| and sum m |v|^2 / 2
  rho_err_max, rho_err_mean    max and mean of |rho/rho0 - 1| (compression)
  centre_of_heat               T-weighted mean height of the hotter half (T >= median)
  y_mass                       height of the fluid's centre of mass (lower = compacted)
  rho_bottom_top               mean rho of the lowest fifth of the fluid / of the highest fifth
"""

from __future__ import annotations

import csv
import os
import re
import sys
import time

import numpy as np

from psph.errors import BlowUp, PsphError, SceneError
from psph.particles import FLUID

METRICS = ("max_speed", "kinetic_energy", "rho_err_max", "rho_err_mean", "centre_of_heat", "y_mass", "rho_bottom_top")
SHORT_NAMES = {"p_background": "p_b"}  # in panel titles
RUN_COLUMNS = ("status", "time", "steps", "wall_s", "snapshot_t")


# --------------------------------------------------------------------------- measures
def centre_of_heat(y, T):
    """T-weighted mean height of the hotter half of the fluid (all of it if T is uniform)."""
    if len(T) == 0:
        return float("nan")
    hot = T >= np.median(T)
    return float(np.sum(T[hot] * y[hot]) / np.sum(T[hot]))


def fluid_measures(fields) -> dict:
    """The METRICS of one snapshot's fields (dict of arrays with kind, x, y, vx, vy, m, rho, T
    and rho0 if present, else 1000)."""
    fluid = np.asarray(fields["kind"]) == FLUID
    y, T, m = fields["y"][fluid], fields["T"][fluid], fields["m"][fluid]
    speed2 = fields["vx"][fluid] ** 2 + fields["vy"][fluid] ** 2
    rho0 = fields["rho0"][fluid] if "rho0" in fields else np.full(len(y), 1000.0)
    ratio = fields["rho"][fluid] / rho0
    err = np.abs(ratio - 1.0)
    order = np.argsort(y, kind="stable")
    fifth = max(1, len(y) // 5)
    bottom, top = ratio[order[:fifth]], ratio[order[-fifth:]]
    return dict(
        max_speed=float(np.sqrt(speed2.max(initial=0.0))),
        kinetic_energy=float(0.5 * np.sum(m * speed2)),
        rho_err_max=float(err.max(initial=0.0)),
        rho_err_mean=float(err.mean()) if len(err) else 0.0,
        centre_of_heat=centre_of_heat(y, T),
        y_mass=float(np.sum(m * y) / np.sum(m)) if len(y) else float("nan"),
        rho_bottom_top=float(bottom.mean() / top.mean()) if len(y) else float("nan"),
    )


def snapshot_measures(h5path, index=-1) -> dict:
    from psph.io.snapshots import read_snapshot

    fields, attrs = read_snapshot(h5path, index)
    return dict(fluid_measures(fields), time=float(attrs["time"]), step=int(attrs["step"]))


# --------------------------------------------------------------------------- the axis
def split_values(text: str) -> list[str]:
    """'1,2,[0,1]' -> ['1', '2', '[0,1]'] (commas at the top level only)."""
    items, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur.strip())
            cur = ""
            continue
        cur += ch
    items.append(cur.strip())
    return items


def sweep_axis(overrides, sweeps) -> tuple[list[str], str, list[str]]:
    """(fixed overrides, axis key, axis value texts) from the --set and --sweep options."""
    axes, fixed = [], []
    for item in sweeps:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise PsphError(f"--sweep: expected KEY=v1,v2,..., got {item!r}")
        axes.append((key.strip(), text, "--sweep"))
    for item in overrides:
        key, sep, text = item.partition("=")
        if sep and len(split_values(text)) > 1:
            axes.append((key.strip(), text, "--set"))
        else:
            fixed.append(item)
    if not axes:
        raise PsphError(
            "sweep: no sweep axis; give one key several values, e.g. --set eos.gamma=1,2,4,7 "
            "(or --sweep eos.gamma=1,2,4,7)"
        )
    if len(axes) > 1:
        raise PsphError(
            "sweep: only one key can vary per sweep (got "
            + ", ".join(k for k, _, _ in axes)
            + "); run one sweep per key, or fix the others with single values"
        )
    key, text, _ = axes[0]
    values = split_values(text)
    if any(not v for v in values):
        raise PsphError(f"--set {key}={text}: empty value in the list")
    if len(set(values)) != len(values):
        raise PsphError(f"--set {key}={text}: values repeat")
    return fixed, key, values


def short_key(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def variant_dir(key: str, value: str) -> str:
    name = f"{short_key(key)}-{value}"
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", name).strip("_") or "variant"


def apply_end_time(scene, end_time):
    if end_time is None:
        return scene
    if not end_time > 0:
        raise PsphError(f"--end-time: must be > 0 (got {end_time})")
    scene["time"]["end"] = float(end_time)
    scene["time"]["output_interval"] = min(scene["time"]["output_interval"], float(end_time))
    return scene


def eos_title(scene, first=None) -> str:
    """'gamma = 4, c0_sq = 0.01' — the law's parameters, `first` (swept) leading."""
    eos = scene["eos"]
    keys = [k for k in eos if k != "law" and (k != "p_background" or eos[k])]
    if first in keys:
        keys.remove(first)
        keys.insert(0, first)
    return ", ".join(f"{SHORT_NAMES.get(k, k)} = {eos[k]:.3g}" for k in keys)


def panel_title(scene, key, value) -> str:
    if key.startswith("eos."):
        title = eos_title(scene, first=short_key(key))
        return title if key != "eos.law" else f"{scene['eos']['law']}: {title}"
    return f"{short_key(key)} = {value}   ({eos_title(scene)})"


def figure_name(stem: str, field: str) -> str:
    """stem.png for the temperature (the default), stem-<field>.png for another field, so a figure
    of one field never replaces another's."""
    return f"{stem}.png" if field == "T" else f"{stem}-{field}.png"


# --------------------------------------------------------------------------- running
def run_variant(scene, comm, out_dir, progress=False) -> dict:
    """One ordinary run; a blow-up is recorded, not raised (its last good snapshot is kept)."""
    from psph.simulation import Simulation

    sim = Simulation(scene, comm, out_dir=out_dir, progress=progress)
    status, message = "ok", ""
    try:
        sim.run()
    except BlowUp as exc:
        status, message = "blow-up", str(exc)
    return dict(
        status=status,
        message=message,
        time=sim.state.t,
        steps=sim.steps_run,
        wall_s=sim.wall_seconds,
        particles=sim.n_total,
    )


def previous_run(run_dir) -> dict:
    """The result of a run already in run_dir (from its run.json), for --plot-only."""
    import json

    path = os.path.join(run_dir, "run.json")
    try:
        with open(path, encoding="utf-8") as f:
            log = json.load(f)
    except (OSError, ValueError):
        raise PsphError(f"{path}: no finished run here; run the sweep without --plot-only first") from None
    return dict(
        status=log.get("status", "?"),
        message=log.get("message", ""),
        time=float(log["simulated_time"]),
        steps=int(log["steps"]),
        wall_s=float(log["wall_seconds"]),
        particles=int(log.get("particles", {}).get("total", 0)),
    )


def format_table(rows, columns, units=None) -> str:
    """Rows as aligned text; a column named in `units` is headed "name [unit]"."""

    def cell(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    units = units or {}
    header = [f"{c} [{units[c]}]" if c in units else c for c in columns]
    table = [header] + [[cell(r.get(c, "")) for c in columns] for r in rows]
    widths = [max(len(row[j]) for row in table) for j in range(len(columns))]
    return "\n".join("  ".join(v.rjust(w) for v, w in zip(row, widths)) for row in table)


def write_csv(path, rows, columns):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([repr(r[c]) if isinstance(r.get(c), float) else r.get(c, "") for c in columns])


def run_sweep(args, comm) -> int:
    from psph.scene import load_scene

    fixed, key, values = sweep_axis(args.overrides, args.sweep)
    scenes = []
    for value in values:
        try:
            scene = load_scene(args.scene, fixed + [f"{key}={value}"])
        except SceneError as exc:
            raise SceneError(exc.path, f"{exc.message} (sweep value {key}={value})") from None
        scenes.append(apply_end_time(scene, args.end_time))
    from psph.io.paths import output_root

    name = scenes[0]["name"]
    out = comm.root_verdict(output_root, args.out, f"{name}-{short_key(key)}", "sweep-")
    dirs = [os.path.join(out, variant_dir(key, v)) for v in values]
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        print(
            f"sweep {name}: {key} = {', '.join(values)} ({len(values)} runs on {comm.size} rank(s)) -> {out}",
            flush=True,
        )
    rows = []
    t0 = time.perf_counter()
    for value, scene, run_dir in zip(values, scenes, dirs):
        if getattr(args, "plot_only", False):
            result = previous_run(run_dir) if comm.rank == 0 else None
        else:
            result = run_variant(scene, comm, run_dir, progress=not args.no_progress)
        if comm.rank == 0:
            row = dict(variant=os.path.basename(run_dir), key=key, value=value, **result)
            row.update(snapshot_measures(os.path.join(run_dir, "snapshots.h5")))
            row["snapshot_t"], row["time"] = row["time"], result["time"]  # measured at / run reached
            rows.append(row)
            note = f" ({result['message']})" if result["status"] != "ok" else ""
            print(
                f"  {key} = {value}: {result['status']} at t = {result['time']:.4g} s, {result['steps']} steps, "
                f"{result['wall_s']:.1f} s{note}",
                flush=True,
            )
    if comm.rank != 0:
        return 0
    columns = ("variant",) + RUN_COLUMNS + METRICS
    write_csv(os.path.join(out, "sweep.csv"), rows, ("key", "value") + columns)
    from psph.io.plots import plot_grid

    items = []
    for value, scene, run_dir, row in zip(values, scenes, dirs, rows):
        title = panel_title(scene, key, value) + ("  [blow-up]" if row["status"] != "ok" else "")
        items.append((os.path.join(run_dir, "snapshots.h5"), title))
    png = plot_grid(
        items, os.path.join(out, figure_name("sweep", args.field)), field=args.field, ncols=min(len(items), 4)
    )
    print(format_table(rows, columns))
    print(f"sweep: {len(rows)} runs in {time.perf_counter() - t0:.1f} s; {out}/sweep.csv, {png}")
    blown = [r["variant"] for r in rows if r["status"] != "ok"]
    if blown:
        print(f"sweep: blew up (last good snapshot shown): {', '.join(blown)}", file=sys.stderr)
    return 0
