"""`python -m psph bench`: throughput of the heated-box step on 1 and 2 ranks.

A heated-box scene of about N particles (dx chosen from N) runs a few warm-up steps (so
Numba's compile or cache load is not timed), then S timed steps. Run as a plain process,
the bench times 1 rank, then re-runs itself under `mpiexec -n 2` (the mpiexec next to the
Python executable) and reports both with the strong-scaling efficiency t1 / (2 t2). Started
under mpiexec it times that many ranks only. A baseline times the density pass written as a
plain all-pairs NumPy computation on a small box against psph's cell-list kernel.
"""
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from psph.errors import BlowUp, PsphError
from psph.physics import density
from psph.scene import load_scene
from psph.scene.layout import wall_layers

SCENE = "heated-box"
WARMUP_STEPS = 5
BASELINE_PARTICLES = 2000
CHILD_ENV = "PSPH_BENCH_CHILD"   # set in the re-launched mpiexec job: bench only, no re-launch


def bench_scene(n_particles: int) -> dict:
    """heated-box (1 m x 1 m) with dx such that lattice + walls hold about n_particles."""
    base = load_scene(SCENE)
    layers = wall_layers(base)
    side = max(8, int(round(math.sqrt(max(n_particles, 1)))) - 2 * layers)
    Lx = float(base["domain"]["size"][0])
    return load_scene(SCENE, [f"particles.dx={Lx / side!r}", "time.max_steps=0"])


def advance(sim):
    """One step exactly as Simulation.run takes it (automatic dt, no output)."""
    s = sim.state
    s.dt = sim.next_dt(math.inf)
    sim.pipeline.run(sim.pipeline.step, s)
    s.step += 1
    s.t += s.dt
    if s.failure[0]:
        raise BlowUp(f"bench: blow-up at step {s.step}", s.step, s.t, str(s.failure[0]))


def peak_memory_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # Linux: kB


def measure(n_particles: int, steps: int, comm) -> dict:
    """Time `steps` steps on comm's ranks (collective). Returns the summary on rank 0, None elsewhere."""
    from psph.simulation import Simulation
    scene = bench_scene(n_particles)
    t_setup = time.perf_counter()
    sim = Simulation(scene, comm)
    for _ in range(WARMUP_STEPS):
        advance(sim)
    setup_seconds = time.perf_counter() - t_setup
    sim.pipeline.timers.clear()
    comm.seconds, comm.bytes_sent = 0.0, 0
    migrated0 = sim.domain.migrated
    comm.barrier()
    t0 = time.perf_counter()
    step_seconds = []
    for _ in range(steps):
        t = time.perf_counter()
        advance(sim)
        step_seconds.append(time.perf_counter() - t)
    comm.barrier()
    elapsed = time.perf_counter() - t0
    elapsed = float(comm.max_array([elapsed])[0])
    s = sim.state
    pairs = sim.pair_count()
    per_rank = comm.gather(dict(
        rank=comm.rank, owned=s.i1 - s.i0, halo=list(sim.domain.halo_sizes),
        kernels_ms={k: 1e3 * v[1] / steps for k, v in sim.pipeline.timers.items()},
        comm_ms=1e3 * comm.seconds / steps, bytes_per_step=comm.bytes_sent / steps,
        migrated_per_step=(sim.domain.migrated - migrated0) / steps, peak_memory_mb=peak_memory_mb()))
    if comm.rank != 0:
        return None
    names = list(per_rank[0]["kernels_ms"])
    return dict(
        scene=SCENE, ranks=comm.size, particles=sim.n_total, dx=sim.layout.dx, steps=steps,
        warmup_steps=WARMUP_STEPS, setup_seconds=setup_seconds, seconds=elapsed,
        step_ms=1e3 * elapsed / steps,
        # the median resists the steps slowed down by other processes on a shared machine
        median_step_ms=1e3 * float(np.median(step_seconds)),
        particle_steps_per_second=sim.n_total * steps / elapsed,
        pairs_per_step=pairs, pairs_per_second=pairs * steps / elapsed,
        # mean over ranks; the comm time is spent inside the neighbours, halo and timestep stages
        kernels_ms={k: float(np.mean([r["kernels_ms"].get(k, 0.0) for r in per_rank])) for k in names},
        comm_ms=float(np.mean([r["comm_ms"] for r in per_rank])),
        bytes_per_step=float(sum(r["bytes_per_step"] for r in per_rank)),
        per_rank=per_rank)


# --- baseline: the density pass as plain all-pairs NumPy -------------------------------------
def cubic_w_numpy(q, sigma):
    """Cubic spline W(q), vectorised (the textbook form; checked against psph's kernel below)."""
    w = np.zeros_like(q)
    inner = q < 1.0
    outer = (q >= 1.0) & (q < 2.0)
    qi = q[inner]
    w[inner] = 1.0 - qi * qi * (1.5 - 0.75 * qi)
    t = 2.0 - q[outer]
    w[outer] = 0.25 * t * t * t
    return sigma * w


def all_pairs_number_density(x, y, h, sigma):
    """n_i = sum_j W(|r_i - r_j|) over all N^2 pairs, as dense NumPy arrays."""
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    return cubic_w_numpy(np.sqrt(dx * dx + dy * dy) * (1.0 / h), sigma).sum(axis=1)


def best_of(fn, repeats):
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def baseline(n_particles=BASELINE_PARTICLES) -> dict:
    """All-pairs NumPy density vs psph's cell-list density kernel, same particles, one process."""
    from psph.parallel import Comm
    from psph.simulation import Simulation
    scene = bench_scene(n_particles)
    scene["particles"]["kernel"] = "cubic"
    sim = Simulation(scene, Comm.local())
    s = sim.state
    P = s.P
    x, y = P["x"][s.i0:s.i1].copy(), P["y"][s.i0:s.i1].copy()
    kernel, h, sigma, _ = s.kp
    n_numpy = all_pairs_number_density(x, y, h, sigma)
    n_psph = np.empty(len(P))

    def psph_pass():
        density.number_density(s.i0, s.i1, s.nb, s.kp, P["x"], P["y"], n_psph)

    psph_pass()
    t_numpy = best_of(lambda: all_pairs_number_density(x, y, h, sigma), 3)
    t_psph = best_of(psph_pass, 20)
    rel = float(np.max(np.abs(n_numpy - n_psph[s.i0:s.i1]) / n_psph[s.i0:s.i1]))
    if rel > 1e-10:
        raise RuntimeError(f"bench baseline: all-pairs and cell-list densities differ by {rel:.3g}")
    return dict(particles=len(x), numpy_all_pairs_ms=1e3 * t_numpy, psph_cell_list_ms=1e3 * t_psph,
                speedup=t_numpy / t_psph, max_relative_difference=rel)


# --- the 2-rank job ---------------------------------------------------------------------------
def mpiexec_path():
    path = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    return path if os.access(path, os.X_OK) else None


def relaunch(n_particles, steps, ranks):
    """Run the bench under `mpiexec -n ranks` as a subprocess; its JSON summary (or an error)."""
    mpiexec = mpiexec_path()
    if mpiexec is None:
        return None, f"no mpiexec next to {sys.executable}; {ranks}-rank run skipped"
    import psph
    root = os.path.dirname(os.path.dirname(os.path.abspath(psph.__file__)))
    env = dict(os.environ, **{CHILD_ENV: "1", "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"})
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    with tempfile.TemporaryDirectory(prefix="psph-bench-") as tmp:
        out = os.path.join(tmp, "bench.json")
        cmd = [mpiexec, "-n", str(ranks), sys.executable, "-m", "psph", "bench", "--particles", str(n_particles),
               "--steps", str(steps), "--json", out]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0 or not os.path.exists(out):
            return None, (f"{ranks}-rank run failed (exit {proc.returncode}): " + proc.stderr.strip()[-2000:])
        with open(out) as f:
            return json.load(f)["runs"][0], None


# --- report -----------------------------------------------------------------------------------
def _fmt(v):
    if isinstance(v, str):
        return v
    return f"{v:.3g}" if abs(v) >= 1e4 or (0 < abs(v) < 0.01) else f"{v:.2f}"


def report(runs, efficiency, base, note):
    first = runs[0]
    lines = [f"psph bench: {SCENE}, {first['particles']} particles (dx = {first['dx']:.4g} m), "
             f"{first['steps']} timed steps after {WARMUP_STEPS} warm-up steps"]
    head = f"{'':34}" + "".join(f"{str(r['ranks']) + ' rank' + ('s' if r['ranks'] > 1 else ''):>14}" for r in runs)
    lines.append(head)

    def row(label, values):
        lines.append(f"{label:<34}" + "".join(f"{_fmt(v):>14}" for v in values))

    row("step time (ms)", [r["step_ms"] for r in runs])
    row("median step time (ms)", [r["median_step_ms"] for r in runs])
    row("particle-steps / s", [r["particle_steps_per_second"] for r in runs])
    row("pair interactions / step", [r["pairs_per_step"] for r in runs])
    row("pair interactions / s", [r["pairs_per_second"] for r in runs])
    names = list(dict.fromkeys(k for r in runs for k in r["kernels_ms"]))
    lines.append("ms per step by stage (mean over ranks):")
    for k in sorted(names, key=lambda k: -runs[0]["kernels_ms"].get(k, 0.0)):
        row(f"  {k}", [r["kernels_ms"].get(k, 0.0) for r in runs])
    row("communication, inside stages (ms)", [r["comm_ms"] for r in runs])
    row("bytes exchanged / step", [r["bytes_per_step"] for r in runs])
    row("particles per rank", ["/".join(str(p["owned"]) for p in r["per_rank"]) for r in runs])
    row("peak memory per rank (MB)", ["/".join(f"{p['peak_memory_mb']:.0f}" for p in r["per_rank"]) for r in runs])
    if efficiency is not None:
        n = runs[1]["ranks"]
        median = runs[0]["median_step_ms"] / (n * runs[1]["median_step_ms"])
        lines.append(f"strong-scaling efficiency t1 / ({n} t{n}) = {efficiency:.2f} (from median steps: {median:.2f})")
    if base:
        lines.append(f"baseline density pass, {base['particles']} particles: all-pairs NumPy "
                     f"{base['numpy_all_pairs_ms']:.2f} ms, psph cell list {base['psph_cell_list_ms']:.3f} ms "
                     f"-> psph {base['speedup']:.0f}x faster (max rel. difference {base['max_relative_difference']:.1e})")
    if note:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def run_bench(args, comm) -> int:
    n, steps = int(args.particles), int(args.steps)
    if n < 100:
        raise PsphError(f"--particles: must be >= 100 (got {n})")
    if steps < 1:
        raise PsphError(f"--steps: must be >= 1 (got {steps})")
    child = os.environ.get(CHILD_ENV) == "1"
    ranks_wanted = int(getattr(args, "np", None) or 2)
    mine = measure(n, steps, comm)
    runs, note, base, efficiency = [mine], None, None, None
    if not child and comm.size == 1 and ranks_wanted > 1:
        other, note = relaunch(n, steps, ranks_wanted)
        if other is not None:
            runs.append(other)
            efficiency = mine["seconds"] / (other["ranks"] * other["seconds"])
        elif "failed" in note:
            print(f"psph: error: bench: {note}", file=sys.stderr)
            return 1
    if not child and comm.rank == 0:
        base = baseline()
    if comm.rank == 0:
        result = dict(runs=runs, efficiency=efficiency, baseline=base, note=note)
        if not child:
            print(report(runs, efficiency, base, note), flush=True)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(result, f, indent=2)
    return 0
