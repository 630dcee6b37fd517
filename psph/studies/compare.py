"""`python -m psph compare-eos SCENE --laws morris,tait,energy`: one scene under several EOS laws.

The laws are those of the EOS registry (psph.physics.eos). Each law gets the keys it declares
(its KEYS), and only those (validation rejects the others); each key's value is, in this order:
  1. --set eos.KEY (a --set eos.KEY applies to every compared law that uses KEY);
  2. the scene's, if its own law is this one, or for the keys that mean the same in every law
     (c0, p_background) if its law has the key;
  3. the law's COMPARE_DEFAULTS (energy: the paper's c0_sq = 0.05, gamma = 4), else its KEYS default
     (tait: gamma = 7; p_background = 0);
  4. for c0: the sound speed of the scene's own law at rho0 and the initial temperature (energy:
     c = sqrt(gamma c0_sq T0 / rho0)), so the laws see the same stiffness at the start.
A key none of these gives is an error naming it (give it with --set). Other --set values apply to all.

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
from psph.physics import eos
from psph.spec import REQUIRED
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

LAWS = tuple(eos.REGISTRY)
LAW_KEYS = {name: tuple(law.KEYS) for name, law in eos.REGISTRY.items()}
SAME_MEANING = ("c0", "p_background")  # keys a law takes over from a scene under another law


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


def scene_sound_speed(base_scene, user_eos: dict) -> float:
    """The sound speed of the scene's own law (with the --set values it uses) at rest density and
    the initial temperature."""
    table = dict(base_scene["eos"])
    table.update({k: v for k, v in user_eos.items() if k in LAW_KEYS[table["law"]]})
    law, par = eos.law_parameters(table)
    T0, rho0 = float(base_scene["initial"]["T"]), float(base_scene["material"]["rho0"])
    c = eos.reference_sound_speed(law, par, rho0, T0)
    if not (math.isfinite(c) and c > 0):
        raise PsphError(
            f"initial.T = {T0:g} C: the {table['law']} law has no sound speed there to give the other laws' c0; "
            "give --set eos.c0=..."
        )
    return c


def law_parameters(base_scene, user_eos: dict, laws) -> dict:
    """{law: eos table} for each law (see the module docstring for where each value comes from)."""
    base = base_scene["eos"]
    tables = {}
    for name in laws:
        law = eos.REGISTRY[name]
        defaults = getattr(law, "COMPARE_DEFAULTS", {})
        table = {"law": name}
        for key, default in law.KEYS.items():
            if key in user_eos:
                value = user_eos[key]
            elif key in base and (base["law"] == name or key in SAME_MEANING):
                value = base[key]
            elif key in defaults:
                value = defaults[key]
            elif default != REQUIRED:
                value = default
            elif key == "c0":
                value = scene_sound_speed(base_scene, user_eos)
            else:
                raise SceneError(
                    f"eos.{key}",
                    f"law {name!r} needs it and the scene's law {base['law']!r} has none; give --set eos.{key}=...",
                )
            table[key] = float(value or 0.0)
        tables[name] = table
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
            known = list(dict.fromkeys(k for keys in LAW_KEYS.values() for k in keys))
            if name not in known:
                raise SceneError(key, f"unknown key; the EOS keys are {', '.join(known)}")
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
