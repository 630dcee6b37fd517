"""Command line: `python -m psph CASE` (= `python -m psph case CASE`), list, check, plot, bench."""

import argparse
import math
import os
import sys

from psph.errors import BlowUp, Interrupted, PsphError, UsageError

COMMANDS = ("case", "list", "check", "plot", "bench", "study", "sweep", "compare-eos", "dtconst", "measure", "plan")
EXIT_INPUT, EXIT_BLOWUP, EXIT_CRASH = 2, 3, 1
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: what a shell reports for a tool whose reader went away


DEMO = "demo"


class _Parser(argparse.ArgumentParser):
    """argparse that raises UsageError instead of printing and exiting, so a bad command line is
    reported once (rank 0) with exit code 2 like any other bad input; help prints on rank 0 only."""

    speaks = True

    def error(self, message):
        raise UsageError(f"{message} (see `{self.prog} --help`)")

    def _print_message(self, message, file=None):
        if _Parser.speaks:
            super()._print_message(message, file)


def _count(minimum):
    """argparse type: an integer >= minimum (a count of ranks, steps, snapshots...)."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum} (got {value})")
        return value

    return parse


def _positive_number(text):
    """argparse type: a finite number > 0 (no nan, inf, zero or negative times and tolerances)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text})")
    return value


def _ranks_grid(text):
    """argparse type: a grid of ranks, PXxPY or PXxPYxPZ (psph.parallel.ranks_grid)."""
    from psph.parallel.ranks_grid import parse_ranks_grid

    try:
        return parse_ranks_grid(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _add_scene_args(p, default=None, what="built-in scene name (see `list`) or path to a scene .toml file"):
    """The scene argument (optional when it has a default) and --set."""
    if default:
        p.add_argument("scene", nargs="?", default=default, help=f"{what} (default: {default})")
    else:
        p.add_argument("scene", help=what)
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene value, e.g. --set eos.gamma=4 (repeatable)",
    )


def _add_side_by_side_args(p, end_time_help):
    """The options of the commands that run a scene several times and draw the runs side by side."""
    p.add_argument("--end-time", type=_positive_number, help=end_time_help)
    p.add_argument("--field", default="T", choices=["T", "speed", "p", "rho"], help="field drawn (default T)")
    p.add_argument(
        "--plot-only", action="store_true", help="do not run: redraw the figure and table from the runs already in OUT"
    )
    p.add_argument("--no-progress", action="store_true", help="do not show progress")


def parser(prog="psph"):
    """prog: the name the user typed, "psph" (console script) or "python -m psph" (psph/__main__.py)."""
    ap = _Parser(
        prog=prog,
        description="psph: parallel SPH for heat-driven flow. Without a command, this "
        f"help; `{prog} case` with no scene runs the small demo scene into out/demo.",
    )
    sub = ap.add_subparsers(dest="command")
    p = sub.add_parser("case", help=f"run a scene (the default command: `{prog} CASE`; no scene: the demo)")
    _add_scene_args(p, default=DEMO)
    p.add_argument(
        "--out", help="output directory, created with its parents (default out/<scene name made a safe directory name>)"
    )
    p.add_argument("--end-time", type=_positive_number, help="simulated end time in s (overrides time.end)")
    p.add_argument("--no-progress", action="store_true", help="do not show progress")
    p.add_argument(
        "--no-plot",
        action="store_true",
        help="do not draw the final field PNG (T_final.png; speed_final.png for a flow at uniform temperature)",
    )
    p.add_argument(
        "--restart",
        metavar="OUT",
        help="continue the run in OUT from its last complete snapshot "
        "(any number of ranks) and append to OUT (or OUT/snapshots.h5); use the same scene and --set values",
    )
    p.add_argument("--overwrite", action="store_true", help="replace the run already in the output directory")
    p.add_argument(
        "--ranks-grid",
        type=_ranks_grid,
        metavar="PXxPY[xPZ]",
        help="ranks along each axis, their product the rank count (default: strips while they need the least "
        "halo, else the grid that does; see README, Parallel runs)",
    )
    sub.add_parser("list", help="list the built-in scenes")
    p = sub.add_parser("check", help="validate a scene and show particles, physics, time-step limits and cost")
    _add_scene_args(p, default=DEMO)
    p.add_argument(
        "--np",
        type=_count(1),
        default=1,
        help="ranks the run will use (for the memory and wall-time estimates; default 1)",
    )
    p = sub.add_parser("plot", help="draw a snapshot as a PNG")
    p.add_argument("out", help="a run's output directory (or its snapshots.h5)")
    p.add_argument("--field", default="T", choices=["T", "speed", "p", "rho"])
    p.add_argument("--step", type=int, default=-1, help="output index (default: last)")
    p.add_argument("--png", help="PNG path (default OUT/<field>_<step>.png); missing directories are created")
    p.add_argument(
        "--slice",
        default=None,
        help="a 3D run's plane to draw, AXIS=FRACTION of the material's extent (default z=0.5: the mid-plane)",
    )
    p = sub.add_parser("bench", help="benchmark the heated-box step")
    p.add_argument(
        "--particles", default="40000", help="fluid particles; several sizes comma-separated print the O(N) table"
    )
    p.add_argument("--scaling", action="store_true", help="the O(N) table at 10000,40000,160000,640000")
    p.add_argument("--steps", type=_count(1), default=50)
    p.add_argument("--repeat", type=_count(1), default=3, help="timed blocks of STEPS steps; the fastest counts")
    p.add_argument("--json", help="write the results as JSON here")
    p.add_argument("--np", type=_count(1), default=2, help="also run on this many ranks (1: one rank only)")
    p.add_argument(
        "--ranks-grid",
        type=_ranks_grid,
        metavar="PXxPY[xPZ]",
        help="the grid of ranks of the --np run (default: as a run chooses it)",
    )
    p.add_argument(
        "--halo-table",
        action="store_true",
        help="instead of timing: the halo bytes per step of strips and of the cheapest grid of ranks at 2, 4, 8 "
        "ranks, for the bench scene in 2D and in 3D (PARTICLES = side^3)",
    )
    p.add_argument(
        "--dim",
        type=int,
        choices=[2, 3],
        default=2,
        help="2: the heated-box step; 3: the same physics in a heated cube (demo-3d), PARTICLES = side^3",
    )
    p.add_argument(
        "--scene",
        choices=["heated-box", "dam-break"],
        default="heated-box",
        help="heated-box: the closed heated box (default); dam-break: the free-surface dam break from its "
        "release, PARTICLES in its column (with --peer pysph: against PySPH's dam_break_2d)",
    )
    p.add_argument(
        "--peer",
        choices=["pysph"],
        help="also measure this code in the same run (its own example at the "
        "same size, one core) and print the two side by side",
    )
    p = sub.add_parser("study", help="convergence/cost study of a scene over dx x kernel x dt-safety")
    _add_scene_args(p)
    p.add_argument("--dx", help="particle spacings, comma-separated (default: the scene's)")
    p.add_argument("--kernel", help="kernels, comma-separated: cubic,wendland (default: the scene's)")
    p.add_argument(
        "--dt-safety",
        help="time-step safety constants, comma-separated: time.conduction with "
        "motion off, time.cfl and time.force with motion (default: the scene's)",
    )
    p.add_argument(
        "--end-time",
        type=_positive_number,
        help="simulated end time in s (default: time.end, cut to the reference's limit)",
    )
    p.add_argument("--out", help="output directory (default out/study-<scene name>)")
    p.add_argument("--np", type=_count(1), default=1, help="ranks for every run (re-runs the study under mpiexec)")
    p = sub.add_parser(
        "plan",
        help="the cheapest setting predicted to reach an accuracy, with its cost",
        description="Run a small ladder of coarse settings (or read a study.csv), fit error = C dx^p "
        "(or Richardson-extrapolate a scalar measure where no reference exists) and print the "
        "cheapest dx, kernel and dt-safety predicted to reach --target, with particles, steps, wall "
        "time on the ranks it runs on, memory and snapshot disk (psph.studies.plan).",
    )
    _add_scene_args(p)
    p.add_argument(
        "--target",
        required=True,
        help="the error to reach: in the error's units (0.05), or with %% in percent of the reference scale (1%%)",
    )
    p.add_argument(
        "--measure",
        help="what the target is for: max, l2, centre-line (scenes with a reference), "
        "nusselt, velocity (the cavity), T-max, T-mean, speed-max (any scene, by Richardson extrapolation)",
    )
    p.add_argument("--dx", help="ladder spacings, comma-separated (default: 2, 1.6, 1.25 times the scene's dx)")
    p.add_argument("--kernel", help="ladder kernels, comma-separated (default: the scene's)")
    p.add_argument("--dt-safety", help="ladder time-step safety constants, comma-separated (as in study)")
    p.add_argument("--from-study", metavar="CSV", help="take the ladder from this study.csv instead of running it")
    p.add_argument("--end-time", type=_positive_number, help="simulated end time in s (default as in study)")
    p.add_argument("--budget", help="wall-time budget, e.g. 90s, 30m, 2h (default: none)")
    p.add_argument(
        "--efficiency",
        type=float,
        help="parallel efficiency assumed when a --from-study ladder was timed on other ranks than --np (default 0.9)",
    )
    p.add_argument("--verify", action="store_true", help="run the planned setting and report error and wall time")
    p.add_argument("--out", help="output directory (default out/plan-<scene name>)")
    p.add_argument("--np", type=_count(1), default=1, help="ranks for the ladder, the prediction and --verify")
    p = sub.add_parser(
        "sweep",
        help="run a scene once per value of one key and draw the runs side by side",
        description="Run SCENE once per value of one key (the sweep axis), each into "
        "OUT/<key>-<value>/, then draw OUT/sweep.png (last snapshots on one colour scale, titled "
        "by their parameters) and write OUT/sweep.csv. The axis is the --set whose value has "
        "commas (--set eos.gamma=1,2,4,7), or --sweep KEY=v1,v2; exactly one axis. Other --set "
        "values apply to every run. A run that blows up keeps its last good snapshot; the "
        "sweep goes on (and exits 0).",
    )
    _add_scene_args(p)
    p.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="the sweep axis, e.g. --sweep eos.c0_sq=0.005,0.01,0.05 (or give it as --set)",
    )
    p.add_argument("--out", help="output directory (default out/sweep-<scene>-<key>)")
    _add_side_by_side_args(p, "simulated end time in s for every run (overrides time.end)")
    p = sub.add_parser(
        "compare-eos",
        help="run a scene under several equations of state, side by side",
        description="Run SCENE once per EOS law into OUT/<law>/ and compare them (table, "
        "OUT/compare-eos.csv, OUT/compare-eos.png). Each law's keys come from --set eos.KEY, else the "
        "scene's (c0 and p_background also from a scene under another law), else the law's defaults "
        "(energy: the paper's c0_sq 0.05, gamma 4; tait: gamma 7); a missing c0 is the scene law's sound "
        "speed at rho0 and the initial T (energy: sqrt(gamma c0_sq T0 / rho0)). A --set eos.KEY applies to "
        "every law that uses KEY.",
    )
    _add_scene_args(p)
    p.add_argument("--laws", default="morris,tait,energy", help="comma-separated EOS laws (default morris,tait,energy)")
    p.add_argument("--out", help="output directory (default out/compare-eos-<scene>)")
    _add_side_by_side_args(p, "simulated end time in s (overrides time.end)")
    p = sub.add_parser(
        "dtconst",
        help="search the constant of the conduction time-step limit (eq. 4)",
        description="Run a motionless conduction scene with time.conduction = each --constants "
        "value and against a small-constant reference; report stability and error per constant "
        "(table, OUT/dtconst.csv, OUT/dtconst.png), as the paper did to find 0.5.",
    )
    _add_scene_args(p, "solid-conduction", "scene with physics.motion = false")
    p.add_argument(
        "--constants",
        default="0.1,0.2,0.25,0.3,0.35,0.4,0.5,0.75,1.0",
        help="constants C to try, comma-separated (default 0.1,0.2,0.25,0.3,0.35,0.4,0.5,0.75,1.0)",
    )
    p.add_argument("--reference", type=_positive_number, default=0.02, help="C of the reference run (default 0.02)")
    p.add_argument(
        "--tolerance",
        type=_positive_number,
        default=0.01,
        help="converged if max |T - T_ref| <= this fraction of the T range (default 0.01)",
    )
    p.add_argument("--out", help="output directory (default out/dtconst-<scene>)")
    p.add_argument("--end-time", type=_positive_number, help="simulated end time in s (overrides time.end)")
    p.add_argument("--no-progress", action="store_true", help="do not show progress")
    p = sub.add_parser(
        "measure",
        help="measures of a run: Nusselt number, mid-line velocity maxima (cavity), decay rate (initial vortex), "
        "surge front (dam break), wall-pressure impact (probes)",
        description="Measure heated-cavity runs from their snapshots (psph.studies.measures): the "
        "Nusselt number at the hot and cold walls (heat flow of the SPH conduction pair term) and "
        "the velocity maxima on the mid-lines (kernel interpolation) in alpha/L, against de Vahl "
        "Davis (1983) when the scene has a tabulated flow.rayleigh and Pr = 0.71; or the decay rate of the "
        "initial Taylor-Green vortex or shear wave against the exact one (psph.studies.decay); or the "
        "surge front of a dam-break run at every snapshot against Martin & Moyce (1952); or the first "
        "impact peak at each pressure probe against Lobovsky et al. (2014).",
    )
    p.add_argument("out", nargs="+", help="run output directories (or their snapshots.h5)")
    p.add_argument("quantity", choices=["nusselt", "velocity", "all", "decay", "front", "impact"])
    p.add_argument("--step", type=int, default=-1, help="output index (default: last complete)")
    p.add_argument("--average", type=_count(1), default=1, help="average over this many snapshots ending at --step")
    p.add_argument("--history", action="store_true", help="one line per snapshot instead (is it steady?)")
    p.add_argument("--csv", help="write the table here")
    p.add_argument(
        "--png", help="draw the errors against de Vahl Davis here (impact: the probes' pressure records at the sensors)"
    )
    p.add_argument("--json", help="write the measures as JSON here")
    return ap


def main(argv=None, prog="psph"):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in COMMANDS and not argv[0].startswith("-"):
        argv = ["case"] + argv
    comm = args = None
    try:
        from psph.parallel import Comm

        comm = Comm()
        _Parser.speaks = comm.rank == 0
        args = parser(prog).parse_args(argv)
        if args.command is None:
            parser(prog).print_help()
            return 0
        # check takes --np for its estimates only; bench launches its own multi-rank job
        ranks = getattr(args, "np", 1) if args.command not in ("bench", "check") else 1
        if ranks > 1 and comm.size == 1:
            from psph.parallel import launch

            return launch.rerun(ranks, argv)
        comm.root_verdict(_prepare_output_files, args)
        return COMMAND_FUNCS[args.command](args, comm)
    except Interrupted as e:
        again = f"; continue with: {_continue_command(args, e.out)}" if e.out and args.command == "case" else ""
        _say(comm, f"psph: {e}{again}")
        return 128 + e.signal_number
    except BlowUp as e:
        _say(comm, f"psph: {e}")
        return EXIT_BLOWUP
    except PsphError as e:
        _say(comm, f"psph: error: {e}")
        return EXIT_INPUT
    except KeyboardInterrupt:
        # outside a run's steps (or a second Ctrl-C): the other ranks may be waiting in a collective
        _say(comm, "psph: interrupted")
        if comm is not None and comm.size > 1:
            comm.abort(130)
        return 130
    except BrokenPipeError:
        # whoever read the output has gone (`| head`): stop quietly, as a tool ended by SIGPIPE does; the
        # output that cannot be flushed goes nowhere instead of raising again at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        if comm is not None and comm.size > 1:
            comm.abort(EXIT_BROKEN_PIPE)
        return EXIT_BROKEN_PIPE
    except ArithmeticError as e:
        # values each in range whose combination still overflows or divides by zero on some rank
        # (the rest may be waiting in a collective call: end the job)
        sys.stderr.write(
            f"psph: error: a quantity derived from the scene's values is out of range ({e}); "
            "use values of a physical size\n"
        )
        if comm is not None and comm.size > 1:
            comm.abort(EXIT_INPUT)
        return EXIT_INPUT
    except Exception:
        import traceback

        rank = comm.rank if comm else 0
        # one write: the message and its traceback reach the launcher together
        sys.stderr.write(
            f"psph: rank {rank} failed with an unexpected error; ending the whole job\n" + traceback.format_exc()
        )
        if comm is not None and comm.size > 1:
            comm.abort(EXIT_CRASH)
        return EXIT_CRASH


def _continue_command(args, out) -> str:
    """The command line that continues a stopped run in ``out``."""
    import shlex

    words = ["python", "-m", "psph", getattr(args, "scene", "") or ""]
    for item in getattr(args, "overrides", []) or []:
        words += ["--set", item]
    if getattr(args, "end_time", None) is not None:
        words += ["--end-time", repr(args.end_time)]
    return shlex.join(words + ["--restart", str(out)])


OUTPUT_FILE_OPTIONS = ("png", "csv", "json")  # options naming a file a command writes


def _prepare_output_files(args):
    """Every --png/--csv/--json file can be written: its directory is created, or a clear refusal."""
    from psph.io import paths

    for name in OUTPUT_FILE_OPTIONS:
        value = getattr(args, name, None)
        if value is not None:
            paths.make_parent(paths.check_output_file(value, f"--{name}"))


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


def _say_all(kind, lines):
    for line in lines:
        print(f"psph: {kind}: {line}", file=sys.stderr, flush=True)


def _load_checked(args, ranks):
    """Rank 0's judgement of a scene before any rank builds it: the scene with --set (and
    --end-time) applied, its notes said, refused if it cannot fit in memory; its particle estimate."""
    from psph.scene import load_scene
    from psph.scene.budget import check_geometry, check_memory

    notes = []
    scene = load_scene(args.scene, args.overrides, notes)
    if getattr(args, "end_time", None) is not None:
        scene["time"]["end"] = args.end_time
        scene["time"]["output_interval"] = min(scene["time"]["output_interval"], args.end_time)
    _say_all("note", notes)
    counts = check_memory(scene, ranks)
    _say_all("warning", check_geometry(scene))
    return scene, counts


def _warn_constants(scene, sim):
    from psph.scene.budget import unstable_constants

    if sim.physics["heat"] or sim.physics["motion"]:
        return unstable_constants(scene)
    return []


def cmd_check(args, comm):
    from psph.scene.budget import MAX_STEPS, PARTICLE_STEPS_PER_SECOND, run_cost, snapshot_bytes_per_particle
    from psph.scene.tomlio import dumps
    from psph.simulation import Simulation
    from psph import timestep

    scene, _ = comm.root_verdict(_load_checked, args, args.np)
    sim = Simulation(scene, comm, settle=False)
    if comm.rank == 0:
        print("# resolved scene")
        print(dumps(scene))
        lay = sim.layout
        print("# particles")
        for k, v in sim.counts.items():
            print(f"{k:>8}: {v}")
        print(f"{'total':>8}: {sim.n_total}")
        print(
            f"material region {' x '.join(f'{L:.6g} m' for L in lay.extent)}, dx = {lay.dx:.6g} m, "
            f"h = {lay.h:.6g} m, wall layers = {lay.layers}"
        )
        g = sim.grid
        if lay.periodic_x:
            print(f"periodic in x: period {g.period:.6g} m = {g.ncx} cell columns of {g.cell:.6g} m")
        if lay.periodic_y:
            print(f"periodic in y: period {g.period_y:.6g} m = {g.ncy} cell rows of {g.cell_y:.6g} m")
        print("# physics")
        ph = sim.physics
        print(
            "  effects: "
            + ", ".join(k for k, v in ph.items() if v)
            + "  (off: "
            + (", ".join(k for k, v in ph.items() if not v) or "none")
            + ")"
        )
        print("  setup: " + " -> ".join(st.name for st in sim.pipeline.setup))
        print("  step:  " + " -> ".join(st.name for st in sim.pipeline.step))
        print("# time-step limits (eqs. 3 and 4)")
        name, value = timestep.binding(sim.state.limits)
        for k, v in sim.state.limits.items():
            mark = "  <- binds" if k == name else ""
            print(f"  {k:<11} {v:.6g} s{mark}" if v != float("inf") else f"  {k:<11} (not applicable)")
        for line in _warn_constants(scene, sim):
            print(f"  warning: {line}")
        fixed = float(scene["time"]["dt"])
        dt, source = (fixed, "time.dt, fixed") if fixed > 0 else (value, name)
        cost = run_cost(scene, dt, sim.n_total, args.np)
        print("# cost (estimates)")
        print(
            f"  dt = {dt:.6g} s ({source}); about {cost['steps']:.0f} steps to t = {scene['time']['end']:g} s"
            + (f", cut to time.max_steps = {scene['time']['max_steps']}" if scene["time"]["max_steps"] else "")
        )
        if sim.settle_note():
            print(f"  {sim.settle_note()}")
        print(
            f"  {cost['snapshots']} snapshots of {sim.n_total} particles x {snapshot_bytes_per_particle()} B: "
            f"about {_bytes(cost['output_bytes'])} in snapshots.h5"
        )
        print(
            f"  wall time about {cost['wall_seconds']:.3g} s on {args.np} rank(s): an estimate from "
            f"{PARTICLE_STEPS_PER_SECOND:.3g} particle-steps/s per rank (measured for the heated box; "
            f"scenes differ); a run is refused past {MAX_STEPS:.0e} steps"
        )
        for line in cost["warnings"]:
            print(f"  warning: {line}")
    return 0


def _bytes(n) -> str:
    return f"{n / 1e6:.4g} MB" if n < 1e9 else f"{n / 1e9:.4g} GB"


def _plan_case(args, ranks):
    """Everything about a run that can be refused, judged on rank 0 before any rank starts work:
    the scene, the output directory (a file, a system path, unwritable: refused; missing parents
    are created when the run starts), the restart directory, the memory the particles need."""
    from psph.io import paths

    scene, _ = _load_checked(args, ranks)
    if args.restart is not None:
        run_dir = paths.run_directory(args.restart)
        if args.out is not None and os.path.abspath(args.out) != os.path.abspath(run_dir):
            raise PsphError(f"--out {args.out}: a restart appends to the run it continues ({run_dir}); drop --out")
        out = run_dir
    else:
        out = args.out if args.out is not None else paths.default_out(scene["name"])
    paths.check_output_dir(out, "--restart" if args.restart is not None else "--out")
    return scene, out


def cmd_case(args, comm):
    from psph.simulation import Simulation

    scene, out = comm.root_verdict(_plan_case, args, comm.size)
    point = None
    if args.restart:
        from psph.io.restart import load_restart

        point = load_restart(out)
    sim = Simulation(
        scene,
        comm,
        out_dir=out,
        progress=not args.no_progress,
        restart=point,
        overwrite=args.overwrite,
        ranks_grid=args.ranks_grid,
    )
    if comm.rank == 0:
        _say_all("warning", _warn_constants(scene, sim))
        if point is not None:
            print(
                f"restart from {point.path} Step#{point.index}: t = {point.time:.6g} s, step {point.step} "
                f"(written on {point.ranks} rank(s))",
                flush=True,
            )
        print(
            f"psph {scene['name']}: {sim.n_total} particles "
            + ", ".join(f"{v} {k}" for k, v in sim.counts.items() if v)
            + f" on {comm.size} rank(s); step: "
            + " -> ".join(sim.pipeline.names()),
            flush=True,
        )
        if sim.settle_note():
            print(sim.settle_note(), flush=True)
    row = sim.run()
    if comm.rank == 0:
        png = None
        if not args.no_plot:
            from psph.io.plots import plot_snapshot

            # an isothermal flow (Poiseuille) has nothing to show in T: draw its speed
            T_lo, T_hi = sim.layout.T_range
            field = "speed" if sim.physics["motion"] and T_lo == T_hi and not sim.physics["heat"] else "T"
            png = plot_snapshot(os.path.join(out, "snapshots.h5"), os.path.join(out, f"{field}_final.png"), field=field)
        print(
            f"done: t = {row['time']:.6g} s in {sim.steps_run} steps, {sim.wall_seconds:.1f} s wall, "
            f"{sim.n_total * sim.steps_run / max(sim.wall_seconds, 1e-9):.3g} particle-steps/s; "
            f"max speed {row['max_speed']:.3g} m/s, T in [{row['T_min']:.4g}, {row['T_max']:.4g}] C"
        )
        print(f"output: {out}/snapshots.h5, snapshots.xdmf, diagnostics.csv, run.json" + (f", {png}" if png else ""))
    return 0


def cmd_plot(args, comm):
    from psph.io.plots import plot_snapshot

    if comm.rank != 0:
        return 0
    h5 = args.out if args.out.endswith(".h5") else os.path.join(args.out, "snapshots.h5")
    png = args.png or os.path.join(os.path.dirname(h5), f"{args.field}_{'last' if args.step < 0 else args.step}.png")
    print(plot_snapshot(h5, png, field=args.field, index=args.step, slice_spec=args.slice))
    return 0


def _study_command(module, function):
    """A command that lives in psph.studies, imported only when it runs."""

    def run(args, comm):
        import importlib

        return getattr(importlib.import_module(f"psph.studies.{module}"), function)(args, comm)

    return run


COMMAND_FUNCS = {
    "case": cmd_case,
    "list": cmd_list,
    "check": cmd_check,
    "plot": cmd_plot,
    "bench": _study_command("bench", "run_bench"),
    "study": _study_command("study", "run_study"),
    "sweep": _study_command("sweep", "run_sweep"),
    "compare-eos": _study_command("compare", "run_compare"),
    "dtconst": _study_command("dtconst", "run_dtconst"),
    "measure": _study_command("measures", "run_measure"),
    "plan": _study_command("plan", "run_plan"),
}
