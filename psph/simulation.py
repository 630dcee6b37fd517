"""A run: layout -> strips -> pipeline -> step loop with outputs, diagnostics and the run log."""
import json
import math
import os
import sys
import time

import numpy as np

import psph
from psph.errors import BlowUp, PsphError
from psph.io.diagnostics import DiagnosticsCSV
from psph.io import restart as restarts
from psph.io.xdmf import write_xdmf
from psph.parallel import Domain
from psph.particles import BODY, FLUID, KIND_NAMES, SNAPSHOT_FIELDS, WALL
from psph.physics import eos
from psph.physics.integrate import CAUSES
from psph.pipeline import State, build_pipeline, build_settle_pipeline, scene_physics
from psph.scene.layout import build_layout, geometry
from psph.scene.tomlio import dumps as scene_to_toml
from psph.versions import software_versions
from psph.sph.kernels import KERNELS, SUPPORT, normalisation
from psph.sph.neighbours import Grid, count_pairs
from psph import timestep


class Simulation:
    def __init__(self, scene, comm, out_dir=None, progress=False, restart=None):
        # restart: a psph.io.restart.RestartPoint to continue from (None: start at t = 0)
        self.scene, self.comm, self.out_dir, self.restart = scene, comm, out_dir, restart
        self.progress = progress and comm.rank == 0
        geo = geometry(scene)
        kernel = KERNELS[scene["particles"]["kernel"]]
        support = SUPPORT * geo.h
        x0, y0, x1, y1 = geo.box
        self.grid = Grid(x0, y0, x1, y1, support, periodic_x=geo.periodic_x)
        self.domain = Domain(comm, self.grid)
        # a fresh start builds only this rank's strip in full; a restart restores every particle first
        self.layout = build_layout(scene, select=self.domain.assign if restart is None else None)
        lay = self.layout
        law, par = eos.law_parameters(scene["eos"])
        kp = (kernel, lay.h, normalisation(kernel, 2, lay.h), support * support)
        self.state = State(scene, lay, self.domain, kp, law, par)
        self.physics = scene_physics(scene, lay)
        self.pipeline = build_pipeline(scene, lay, self.domain)
        s = self.state
        self.settle_log = None
        if restart is None:
            # the strip's particles go straight into the rank's particle store: no second copy
            local = lay.materialise(out=self.domain.store_view(len(lay.initial)))
            lay.release()
            s.P, s.i0, s.i1, s.nb = self.domain.redistribute(local)
            del local
            if float(scene["initial"].get("settle_time", 0.0) or 0.0) > 0:
                self.settle()
            self.pipeline.run(self.pipeline.setup, s)
        else:
            s.P, s.i0, s.i1, s.nb = self.domain.distribute(restarts.restored_particles(restart, lay))
            lay.release()
            s.t, s.step = restart.time, restart.step
            self.pipeline.run(self.pipeline.setup, s)
            restarts.reimpose(restart, s, self.pipeline)
        self.counts = {KIND_NAMES[k]: lay.count(k) for k in (FLUID, WALL, BODY)}
        self.n_total = lay.n_total
        fixed = float(scene["time"].get("dt", 0.0) or 0.0)
        name, value = timestep.binding(s.limits)
        if not math.isfinite(value) and fixed <= 0:
            raise PsphError("physics: nothing evolves in this scene (motion and conduction both off, or no "
                            "conductivity); set physics.motion = true or a material kappa > 0")
        if fixed > 0 and fixed > value:
            raise PsphError(f"time.dt: {fixed:g} s cannot be stable: the {name} limit is {value:.4g} s; "
                            f"use time.dt <= {value:.4g} or time.dt = 0 for automatic steps")

    def settle(self):
        """initial.settle_time: run the scene with heat off and damped velocities before t = 0
        (psph.physics.relaxation), then restart the clock; the settled positions and velocities are
        the initial state. Recorded in run.json under "settle"."""
        s, ini = self.state, self.scene["initial"]
        settle_time, tau = float(ini["settle_time"]), float(ini["settle_tau"])
        if tau <= 0:
            raise PsphError(f"initial.settle_tau: must be > 0 when initial.settle_time > 0 (got {tau:g})")
        pipe = build_settle_pipeline(self.scene, self.layout, self.domain)
        wall0 = time.perf_counter()
        pipe.run(pipe.setup, s)
        while s.t < settle_time * (1 - 1e-14):
            s.dt = self.next_dt(settle_time)
            pipe.run(pipe.step, s)
            s.step += 1
            s.t = settle_time if abs(settle_time - (s.t + s.dt)) < 1e-12 * max(1.0, settle_time) else s.t + s.dt
            if s.failure[0]:
                cause, pid = s.failure
                raise BlowUp(f"blow-up while settling (initial.settle_time) at step {s.step} (t = {s.t:.6g} s "
                             f"before the start): {CAUSES.get(cause, 'unknown cause')} (particle id {pid})",
                             s.step, s.t, CAUSES.get(cause, "unknown cause"))
        self.settle_log = dict(time=settle_time, tau=tau, steps=s.step, pipeline=pipe.names(),
                               max_speed=self.diagnostics()["max_speed"],
                               wall_seconds=time.perf_counter() - wall0,
                               kernels={k: {"calls": v[0], "seconds": v[1]} for k, v in pipe.timers.items()})
        s.t, s.step = 0.0, 0

    # --- time step ------------------------------------------------------------------------
    def next_dt(self, t_target):
        fixed = float(self.scene["time"].get("dt", 0.0) or 0.0)
        dt = fixed if fixed > 0 else min(self.state.limits.values())
        remaining = t_target - self.state.t
        # land exactly on output times; split the last stretch evenly rather than take a sliver
        if remaining <= dt * (1 + 1e-12):
            return remaining
        if remaining < 2 * dt:
            return 0.5 * remaining
        return dt

    # --- observables ------------------------------------------------------------------------
    def diagnostics(self):
        s = self.state
        P, sl = s.P, s.owned()
        fl = P["kind"][sl] == FLUID
        m, vx, vy = P["m"][sl][fl], P["vx"][sl][fl], P["vy"][sl][fl]
        U, T = P["U"][sl][fl], P["T"][sl][fl]
        sums = self.comm.sum_array([0.5 * np.sum(m * (vx * vx + vy * vy)), np.sum(m * U), np.sum(m)])
        maxs = self.comm.max_array([np.sqrt(vx * vx + vy * vy).max(initial=0.0), T.max(initial=-np.inf),
                                    -T.min(initial=np.inf)])
        return dict(time=s.t, step=s.step, dt=s.dt, kinetic_energy=sums[0], internal_energy=sums[1],
                    total_mass=sums[2], max_speed=maxs[0], T_min=-maxs[2], T_max=maxs[1])

    def snapshot_fields(self):
        s = self.state
        return {f: s.P[f][s.owned()].copy() for f in SNAPSHOT_FIELDS + restarts.RESTART_FIELDS}

    def pair_count(self):
        s = self.state
        return self.comm.sum_int(count_pairs(s.nb, s.i0, s.i1, s.P["x"], s.P["y"], s.kp[3]))

    # --- the run --------------------------------------------------------------------------
    def run(self, end_time=None):
        scene, s, comm = self.scene, self.state, self.comm
        end = float(end_time if end_time is not None else scene["time"]["end"])
        interval = float(scene["time"]["output_interval"])
        max_steps = int(scene["time"].get("max_steps", 0) or 0)
        out = self.out_dir
        writer = diag = None
        if out:
            if comm.rank == 0:
                os.makedirs(out, exist_ok=True)
            comm.barrier()
            resume = self.restart.index if self.restart is not None else None
            writer = restarts.SafeSnapshotWriter(os.path.join(out, "snapshots.h5"), comm, scene_to_toml(scene),
                                                 psph.__version__, resume_after=resume, versions=software_versions())
            if comm.rank == 0:
                csv_path = os.path.join(out, "diagnostics.csv")
                diag = DiagnosticsCSV(csv_path) if resume is None else restarts.reopen_diagnostics(csv_path, resume + 1)
        outputs = 0 if self.restart is None else self.restart.index + 1
        status, message = "ok", ""
        wall0 = time.perf_counter()
        steps0 = s.step
        bar = self._progress_bar(end)

        def output():
            nonlocal outputs
            if self.physics["heat"]:
                # the step's temperature stage ran before the last half kick: report T = U/cp of now
                P = s.P
                eos.temperature_from_energy(s.i0, s.i1, P["kind"], P["U"], P["cp"], P["T"])
            row = self.diagnostics()
            if writer is not None:
                writer.write(outputs, s.t, s.step, self.snapshot_fields(),
                             {restarts.LIMITS_ATTR: [s.limits[k] for k in timestep.LIMITS]})
            if diag is not None:
                diag.write_row(row)
            outputs += 1
            return row

        n_out = max(1, int(round(end / interval)))
        first = 1 if self.restart is None else restarts.first_output_slot(self.restart, interval)
        self.last_row = output() if self.restart is None else self.diagnostics()
        try:
            for k in range(first, n_out + 1):
                t_target = end if k == n_out else k * interval
                while s.t < t_target * (1 - 1e-14):
                    s.dt = self.next_dt(t_target)
                    self.pipeline.run(self.pipeline.step, s)
                    s.step += 1
                    s.t = t_target if abs(t_target - (s.t + s.dt)) < 1e-12 * max(1.0, t_target) else s.t + s.dt
                    if s.failure[0]:
                        cause, pid = s.failure
                        raise BlowUp(self._blowup_message(cause, pid, outputs), s.step, s.t, CAUSES.get(cause, "unknown cause"))
                    if max_steps and s.step - steps0 >= max_steps:
                        break
                    if bar:
                        bar.update(s.t)
                self.last_row = output()
                if max_steps and s.step - steps0 >= max_steps:
                    break
        except BlowUp as e:  # detected through the global reduce: every rank is here together
            status, message = "blow-up", str(e)
            raise
        except BaseException:
            # this rank failed alone: no collective call may follow (peers would wait forever);
            # the CLI aborts the job
            status = "error"
            raise
        finally:
            if bar:
                bar.close()
            self.wall_seconds = time.perf_counter() - wall0
            self.steps_run = s.step - steps0
            if out and status != "error":
                self.write_run_log(os.path.join(out, "run.json"), status, message)
                if comm.rank == 0:
                    self._write_xdmf(out)
        return self.last_row

    @staticmethod
    def _write_xdmf(out):
        try:
            write_xdmf(os.path.join(out, "snapshots.h5"), os.path.join(out, "snapshots.xdmf"))
        except Exception as exc:  # an index is a convenience: never hide the run's own outcome
            print(f"psph: warning: could not write {out}/snapshots.xdmf: {exc}", file=sys.stderr)

    def _blowup_message(self, cause, pid, outputs):
        s = self.state
        where = os.path.join(self.out_dir, "snapshots.h5") if self.out_dir else "(no output directory)"
        last = f"last good snapshot Step#{outputs - 1} kept in {where}" if outputs else "no snapshot written"
        return (f"blow-up at step {s.step} (t = {s.t:.6g} s): {CAUSES.get(cause, 'unknown cause')} "
                f"(particle id {pid}); {last}")

    def _progress_bar(self, end):
        if not self.progress:
            return None
        return Progress(end, self.scene["name"])

    def run_log(self, status="ok", message=""):
        comm = self.comm
        timers = {k: {"calls": v[0], "seconds": v[1]} for k, v in self.pipeline.timers.items()}
        per_rank = comm.gather(dict(rank=comm.rank, owned=self.state.i1 - self.state.i0,
                                    kernels=timers, comm_seconds=self.domain.comm.seconds,
                                    bytes_sent=comm.bytes_sent, wall_reflections=self.wall_reflections(),
                                    **self.domain.stats()))
        steps = max(self.steps_run, 1)
        log = dict(scene=self.scene["name"], status=status, message=message, ranks=comm.size,
                   physics=self.physics, pipeline=self.pipeline.names(), particles=dict(self.counts, total=self.n_total),
                   steps=self.steps_run, simulated_time=self.state.t, wall_seconds=self.wall_seconds,
                   particle_steps_per_second=self.n_total * self.steps_run / max(self.wall_seconds, 1e-12),
                   kernels=timers, rebalances=self.domain.rebalances, per_rank=per_rank,
                   bytes_exchanged_per_step=sum(r["bytes_sent"] for r in per_rank) / steps if per_rank else 0,
                   wall_reflections=sum(r["wall_reflections"] for r in per_rank) if per_rank else 0,
                   psph_version=psph.__version__, versions=software_versions())
        if self.settle_log is not None:
            log["settle"] = self.settle_log
        if self.restart is not None:
            r = self.restart
            log["restarted_from"] = dict(path=r.path, index=r.index, time=r.time, step=r.step, ranks=r.ranks)
        return log

    def wall_reflections(self) -> int:
        """Fluid particles this rank has mirrored back through a wall or body so far (walls.reflect):
        0 while the wall pressure alone keeps the fluid in."""
        return sum(getattr(st, "reflected", 0) for st in self.pipeline.step)

    def write_run_log(self, path, status, message):
        log = self.run_log(status, message)
        if self.comm.rank == 0:
            with open(path, "w") as f:
                json.dump(log, f, indent=2, default=float)


class Progress:
    """Progress on rank 0: a tqdm bar on a terminal, a line every 10 % otherwise."""

    def __init__(self, end, name):
        self.end, self.name = end, name
        self.tty = sys.stderr.isatty()
        self.next_mark = 0.1
        self.bar = None
        if self.tty:
            from tqdm import tqdm
            self.bar = tqdm(total=end, desc=name, unit="s", mininterval=0.5, file=sys.stderr,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")
        self.t0 = time.perf_counter()

    def update(self, t):
        if self.bar is not None:
            self.bar.n = min(t, self.end)
            self.bar.refresh() if time.perf_counter() - self.bar.last_print_t > 0.5 else None
        elif t >= self.next_mark * self.end:
            print(f"{self.name}: t = {t:.4g} / {self.end:.4g} s ({100 * t / self.end:.0f} %, "
                  f"{time.perf_counter() - self.t0:.1f} s)", file=sys.stderr, flush=True)
            while self.next_mark * self.end <= t:
                self.next_mark += 0.1

    def close(self):
        if self.bar is not None:
            self.bar.n = self.bar.total if self.bar.n >= self.bar.total * 0.999 else self.bar.n
            self.bar.close()
