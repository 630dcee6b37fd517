"""`python -m psph compare-eos SCENE --laws morris,tait,energy`: one scene under several EOS laws.

Each law gets the parameters it needs, and only those (validation rejects the others):
  energy  c0_sq and gamma: --set eos.c0_sq / eos.gamma, else the scene's (if it uses the energy
          law), else the paper's c0_sq = 0.05, gamma = 4;
  morris  c0: --set eos.c0, else the scene's (if it uses morris or tait), else the energy law's
          sound speed at the initial temperature, c = sqrt(gamma c0_sq T0 / rho0), so both
          laws see the same stiffness at the start; p_background: --set or the scene's, else 0;
  tait    c0 as morris; gamma: --set eos.gamma, else the scene's tait gamma, else 7.
A --set eos.KEY applies to every compared law that uses KEY. Other --set values apply to all.

Each law runs (one after another) into OUT/<law>/; rank 0 then prints a table side by side
and writes OUT/compare-eos.csv (values at the last snapshot, fluid only: max speed, kinetic
energy, max and mean |rho/rho0 - 1|, centre of heat; plus status, steps and wall time) and
OUT/compare-eos.png, the temperature of each law on one colour scale.
"""

from __future__ import annotations

import copy
import math
import os
import time

from psph.errors import PsphError, SceneError
from psph.studies.sweep import (
    METRICS,
    RUN_COLUMNS,
    apply_end_time,
    eos_title,
    figure_name,
    format_table,
    previous_run,
    run_variant,
    snapshot_measures,
    write_csv,
)

LAWS = ("morris", "tait", "energy")
LAW_KEYS = {"morris": ("c0", "p_background"), "tait": ("c0", "gamma", "p_background"), "energy": ("c0_sq", "gamma")}
PAPER_ENERGY = {"c0_sq": 0.05, "gamma": 4.0}  # Figs. 1 and 2 of the paper
TAIT_GAMMA = 7.0


def parse_laws(text) -> list[str]:
    laws = [w.strip() for w in str(text).split(",") if w.strip()]
    unknown = [w for w in laws if w not in LAWS]
    if unknown or not laws:
        raise PsphError(
            f"--laws: unknown law {', '.join(map(repr, unknown)) or '(none)'}; choose from {', '.join(LAWS)}"
        )
    if len(set(laws)) != len(laws):
        raise PsphError(f"--laws: laws repeat ({text})")
    return laws


def energy_sound_speed(c0_sq, gamma, T, rho0) -> float:
    """c = sqrt(dp/drho) of eq. 7 at rho = rho0: sqrt(gamma c0_sq T / rho0)."""
    return math.sqrt(gamma * c0_sq * T / rho0)


def law_parameters(base_scene, user_eos: dict, laws) -> dict:
    """{law: eos table} for each law (see the module docstring for where each value comes from)."""
    base = base_scene["eos"]
    base_law = base["law"]
    T0, rho0 = float(base_scene["initial"]["T"]), float(base_scene["material"]["rho0"])
    energy = {
        k: float(user_eos.get(k, base[k] if base_law == "energy" else PAPER_ENERGY[k])) for k in ("c0_sq", "gamma")
    }
    if T0 <= 0:
        raise PsphError(
            f"initial.T = {T0:g} C: the energy law needs T > 0 for its sound speed; "
            "give --set eos.c0=... for morris/tait"
        )
    if "c0" in user_eos:
        c0 = float(user_eos["c0"])
    elif base_law in ("morris", "tait"):
        c0 = float(base["c0"])
    else:
        c0 = energy_sound_speed(energy["c0_sq"], energy["gamma"], T0, rho0)
    p_b = float(user_eos.get("p_background", base.get("p_background", 0.0) or 0.0))
    tables = {}
    for law in laws:
        if law == "energy":
            tables[law] = dict(law=law, **energy)
        elif law == "morris":
            tables[law] = dict(law=law, c0=c0, p_background=p_b)
        else:
            gamma = user_eos.get("gamma", base["gamma"] if base_law == "tait" else TAIT_GAMMA)
            tables[law] = dict(law=law, c0=c0, gamma=float(gamma), p_background=p_b)
    return tables


def law_scenes(scene_name, overrides, laws, end_time=None) -> dict:
    """{law: validated scene}."""
    from psph.scene import apply_overrides, load_raw, parse_value, validate

    raw, _ = load_raw(scene_name)
    eos_items, others = {}, []
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if sep and key.startswith("eos."):
            name = key[4:]
            if name == "law":
                raise PsphError("--set eos.law: compare-eos chooses the law; list the laws with --laws")
            if name not in {k for keys in LAW_KEYS.values() for k in keys}:
                raise SceneError(key, "unknown key; the EOS keys are c0, gamma, p_background, c0_sq")
            eos_items[name] = parse_value(text)
        else:
            others.append(item)
    raw = apply_overrides(raw, others)
    base = validate(raw)
    used = {k for law in laws for k in LAW_KEYS[law]}
    unused = sorted(set(eos_items) - used)
    if unused:
        raise SceneError(f"eos.{unused[0]}", f"not used by any of the compared laws ({', '.join(laws)})")
    for k, v in eos_items.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SceneError(f"eos.{k}", f"expected a number, got {v!r}")
    scenes = {}
    for law, table in law_parameters(base, eos_items, laws).items():
        variant = copy.deepcopy(raw)
        variant["eos"] = table
        try:
            scenes[law] = apply_end_time(validate(variant), end_time)
        except SceneError as exc:
            raise SceneError(exc.path, f"{exc.message} (law {law!r})") from None
    return scenes


def run_compare(args, comm) -> int:
    laws = parse_laws(args.laws)
    scenes = law_scenes(args.scene, args.overrides, laws, args.end_time)
    name = next(iter(scenes.values()))["name"]
    from psph.io.paths import output_root

    out = comm.root_verdict(output_root, args.out, name, "compare-eos-")
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
        print(
            f"compare-eos {name}: "
            + "; ".join(f"{law} ({eos_title(sc)})" for law, sc in scenes.items())
            + f" on {comm.size} rank(s) -> {out}",
            flush=True,
        )
    rows = []
    t0 = time.perf_counter()
    for law, scene in scenes.items():
        run_dir = os.path.join(out, law)
        if getattr(args, "plot_only", False):
            result = previous_run(run_dir) if comm.rank == 0 else None
        else:
            result = run_variant(scene, comm, run_dir, progress=not args.no_progress)
        if comm.rank == 0:
            row = dict(law=law, parameters=eos_title(scene), **result)
            row.update(snapshot_measures(os.path.join(run_dir, "snapshots.h5")))
            row["snapshot_t"], row["time"] = row["time"], result["time"]  # measured at / run reached
            rows.append(row)
            note = f" ({result['message']})" if result["status"] != "ok" else ""
            print(
                f"  {law}: {result['status']} at t = {result['time']:.4g} s, {result['steps']} steps, "
                f"{result['wall_s']:.1f} s{note}",
                flush=True,
            )
    if comm.rank != 0:
        return 0
    columns = ("law",) + RUN_COLUMNS + METRICS[:5]
    write_csv(os.path.join(out, "compare-eos.csv"), rows, ("law", "parameters") + columns[1:])
    from psph.io.plots import plot_grid

    items = [
        (
            os.path.join(out, r["law"], "snapshots.h5"),
            f"{r['law']}{'  [blow-up]' if r['status'] != 'ok' else ''}\n{r['parameters']}",
        )
        for r in rows
    ]
    png = plot_grid(
        items, os.path.join(out, figure_name("compare-eos", args.field)), field=args.field, ncols=len(items)
    )
    print(format_table(rows, columns))
    print(f"compare-eos: {len(rows)} runs in {time.perf_counter() - t0:.1f} s; {out}/compare-eos.csv, {png}")
    return 0
