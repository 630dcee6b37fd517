"""Command line: `python -m psph CASE` (= `python -m psph case CASE`), list, check, plot, bench."""
import argparse
import os
import sys

from psph.errors import BlowUp, PsphError

COMMANDS = ("case", "list", "check", "plot", "bench", "study")
EXIT_INPUT, EXIT_BLOWUP, EXIT_CRASH = 2, 3, 1
# Largest eq. (4) constant measured stable (tests/stability): leapfrog with motion off is
# forward Euler in U, stable up to ~0.353 for the cubic kernel at h/dx = 1.3 (the paper: 0.5).
CONDUCTION_STABLE = 0.35


def _add_scene_args(p):
    p.add_argument("scene", help="built-in scene name (see `list`) or path to a scene .toml file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene value, e.g. --set eos.gamma=4 (repeatable)")


def parser():
    ap = argparse.ArgumentParser(prog="python -m psph", description="psph: parallel SPH for heat-driven flow")
    sub = ap.add_subparsers(dest="command")
    p = sub.add_parser("case", help="run a scene (the default command: `python -m psph CASE`)")
    _add_scene_args(p)
    p.add_argument("--out", help="output directory (default out/<scene name>)")
    p.add_argument("--end-time", type=float, help="simulated end time in s (overrides time.end)")
    p.add_argument("--no-progress", action="store_true", help="do not show progress")
    p.add_argument("--no-plot", action="store_true", help="do not draw the final temperature PNG")
    sub.add_parser("list", help="list the built-in scenes")
    p = sub.add_parser("check", help="validate a scene and show particles, physics and time-step limits")
    _add_scene_args(p)
    p = sub.add_parser("plot", help="draw a snapshot as a PNG")
    p.add_argument("out", help="a run's output directory (or its snapshots.h5)")
    p.add_argument("--field", default="T", choices=["T", "speed", "p", "rho"])
    p.add_argument("--step", type=int, default=-1, help="output index (default: last)")
    p.add_argument("--png", help="PNG path (default OUT/<field>_<step>.png)")
    p = sub.add_parser("bench", help="benchmark the heated-box step")
    p.add_argument("--particles", type=int, default=40000)
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--json", help="write the results as JSON here")
    p = sub.add_parser("study", help="convergence/cost study of a scene over dx x kernel x dt-safety")
    _add_scene_args(p)
    p.add_argument("--dx", help="particle spacings, comma-separated (default: the scene's)")
    p.add_argument("--kernel", help="kernels, comma-separated: cubic,wendland (default: the scene's)")
    p.add_argument("--dt-safety", help="time-step safety constants, comma-separated: time.conduction with "
                   "motion off, time.cfl and time.force with motion (default: the scene's)")
    p.add_argument("--end-time", type=float,
                   help="simulated end time in s (default: time.end, cut to the reference's limit)")
    p.add_argument("--out", help="output directory (default out/study-<scene name>)")
    return ap


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in COMMANDS and not argv[0].startswith("-"):
        argv = ["case"] + argv
    args = parser().parse_args(argv)
    if args.command is None:
        parser().print_help()
        return EXIT_INPUT
    comm = None
    try:
        from psph.parallel import Comm
        comm = Comm()
        return COMMAND_FUNCS[args.command](args, comm)
    except BlowUp as e:
        _say(comm, f"psph: {e}")
        return EXIT_BLOWUP
    except PsphError as e:
        _say(comm, f"psph: error: {e}")
        return EXIT_INPUT
    except KeyboardInterrupt:
        return 130
    except Exception:
        import traceback
        rank = comm.rank if comm else 0
        sys.stderr.write(f"psph: rank {rank} failed with an unexpected error; ending the whole job\n")
        traceback.print_exc()
        if comm is not None and comm.size > 1:
            comm.abort(EXIT_CRASH)
        return EXIT_CRASH


def _say(comm, msg):
    if comm is None or comm.rank == 0:
        print(msg, file=sys.stderr, flush=True)


def cmd_list(args, comm):
    from psph.scene import list_builtin
    if comm.rank == 0:
        rows = list_builtin()
        width = max(len(n) for n, _ in rows)
        for name, desc in rows:
            print(f"{name:<{width}}  {desc}")
    return 0


def cmd_check(args, comm):
    from psph.scene import load_scene
    from psph.scene.tomlio import dumps
    from psph.simulation import Simulation
    from psph import timestep
    scene = load_scene(args.scene, args.overrides)
    sim = Simulation(scene, comm)
    if comm.rank == 0:
        print("# resolved scene")
        print(dumps(scene))
        lay = sim.layout
        print("# particles")
        for k, v in sim.counts.items():
            print(f"{k:>8}: {v}")
        print(f"{'total':>8}: {sim.n_total}")
        print(f"material region {lay.extent[0]:.6g} m x {lay.extent[1]:.6g} m, dx = {lay.dx:.6g} m, "
              f"h = {lay.h:.6g} m, wall layers = {lay.layers}")
        print("# physics")
        ph = sim.physics
        print("  effects: " + ", ".join(k for k, v in ph.items() if v) + "  (off: " +
              (", ".join(k for k, v in ph.items() if not v) or "none") + ")")
        print("  setup: " + " -> ".join(st.name for st in sim.pipeline.setup))
        print("  step:  " + " -> ".join(st.name for st in sim.pipeline.step))
        print("# time-step limits (eqs. 3 and 4)")
        name, value = timestep.binding(sim.state.limits)
        for k, v in sim.state.limits.items():
            mark = "  <- binds" if k == name else ""
            print(f"  {k:<11} {v:.6g} s{mark}" if v != float("inf") else f"  {k:<11} (not applicable)")
        if sim.physics["heat"] and scene["time"]["conduction"] > CONDUCTION_STABLE:
            print(f"  warning: time.conduction = {scene['time']['conduction']:g} is above "
                  f"{CONDUCTION_STABLE:g}, where the conduction step was measured to become unstable; "
                  "the run will stop with a blow-up message if it does")
        steps = scene["time"]["end"] / value
        print(f"  dt = {value:.6g} s ({name}); about {steps:.0f} steps to t = {scene['time']['end']:g} s")
    return 0


def cmd_case(args, comm):
    from psph.scene import load_scene
    from psph.simulation import Simulation
    scene = load_scene(args.scene, args.overrides)
    if args.end_time is not None:
        if args.end_time <= 0:
            raise PsphError(f"--end-time: must be > 0 (got {args.end_time})")
        scene["time"]["end"] = args.end_time
        scene["time"]["output_interval"] = min(scene["time"]["output_interval"], args.end_time)
    out = args.out or os.path.join("out", scene["name"])
    sim = Simulation(scene, comm, out_dir=out, progress=not args.no_progress)
    if comm.rank == 0:
        print(f"psph {scene['name']}: {sim.n_total} particles " +
              ", ".join(f"{v} {k}" for k, v in sim.counts.items() if v) +
              f" on {comm.size} rank(s); step: " + " -> ".join(sim.pipeline.names()), flush=True)
    row = sim.run()
    if comm.rank == 0:
        png = None
        if not args.no_plot:
            from psph.io.plots import plot_snapshot
            png = plot_snapshot(os.path.join(out, "snapshots.h5"), os.path.join(out, "T_final.png"), field="T")
        print(f"done: t = {row['time']:.6g} s in {sim.steps_run} steps, {sim.wall_seconds:.1f} s wall, "
              f"{sim.n_total * sim.steps_run / max(sim.wall_seconds, 1e-9):.3g} particle-steps/s; "
              f"max speed {row['max_speed']:.3g} m/s, T in [{row['T_min']:.4g}, {row['T_max']:.4g}] C")
        print(f"output: {out}/snapshots.h5, diagnostics.csv, run.json" + (f", {png}" if png else ""))
    return 0


def cmd_plot(args, comm):
    from psph.io.plots import plot_snapshot
    if comm.rank != 0:
        return 0
    h5 = args.out if args.out.endswith(".h5") else os.path.join(args.out, "snapshots.h5")
    png = args.png or os.path.join(os.path.dirname(h5), f"{args.field}_{'last' if args.step < 0 else args.step}.png")
    print(plot_snapshot(h5, png, field=args.field, index=args.step))
    return 0


def cmd_bench(args, comm):
    from psph.studies.bench import run_bench
    return run_bench(args, comm)


def cmd_study(args, comm):
    from psph.studies.study import run_study
    return run_study(args, comm)


COMMAND_FUNCS = {"case": cmd_case, "list": cmd_list, "check": cmd_check, "plot": cmd_plot, "bench": cmd_bench,
                 "study": cmd_study}
