"""The step pipeline, assembled from the scene's physics.

Each physical effect is one small Stage that calls its Numba kernel on the owned particles.
A stage declares the neighbour fields it reads (`halo_reads`) and the fields it writes;
the Pipeline refreshes exactly the halo fields that are stale before a stage needs them,
so a field crosses the strip edges only when it changed and a kernel is about to read it.
Only the stages a scene calls for are in its pipeline:
  motion off   -> no density update, EOS, wall pressure, momentum, drift (positions are fixed);
  no heat      -> no temperature update and no conduction;
  no boundary  -> no wall-pressure stage.
  continuity   -> "continuity[+delta_sph]" in place of "density" (particles.density, stabilisers.delta_sph);
  shifting     -> a "shifting" stage after the last kick (stabilisers.shifting > 0).
"""

import math
import time

import numpy as np

from psph.particles import DERIVED, FLUID, GrowingBuffers
from psph.physics import boundaries, conduction, density, eos, integrate, momentum, rates, stabilisers
from psph.sph.kernels import KERNELS, kernel_w, lattice_laplacian_ratio, normalisation
from psph import timestep
from psph.physics import buoyancy, relaxation
from psph.scene.layout import NO_WALL_PARTICLES


class State:
    """Everything a stage needs: local particles, owned range, cell list and parameters."""

    def __init__(self, scene, layout, domain, kernel_params, law, law_par):
        self.scene, self.layout, self.domain = scene, layout, domain
        self.P = None
        self.i0 = self.i1 = 0
        self.nb = None
        self.kp = kernel_params
        self.law, self.par = law, law_par
        self.gravity = buoyancy.uniform_gravity(scene)  # none when a Boussinesq force absorbs it
        self.h = layout.h
        self.t = 0.0
        self.step = 0
        self.dt = 0.0
        self.limits = {}
        self.static_limits = {}
        self.failure = (0, -1)
        self.stop_requested = 0  # signal number this rank caught (psph.simulation), 0: none
        self.stop = 0  # the largest one any rank caught, agreed in the timestep reduce
        self.c_max = 0.0  # largest sound speed on owned fluid, from the EOS stage
        kernel, h_over_dx = kernel_params[0], scene["particles"]["h_over_dx"]
        self.conduction_scale = 1.0 / lattice_laplacian_ratio(kernel, h_over_dx, conduction.ETA2_OVER_H2)
        self.viscous_scale = 1.0 / lattice_laplacian_ratio(kernel, h_over_dx, 0.0)  # psph.physics.momentum

    def owned(self):
        return slice(self.i0, self.i1)


class Stage:
    name = "stage"
    halo_reads = ()
    writes = ()
    rebuilds_halo = False

    def run(self, s: State):
        raise NotImplementedError


class Neighbours(Stage):
    """Migrate particles to their strip's rank, sort by cell, rebuild the halo (and rebalance)."""

    name = "neighbours"
    rebuilds_halo = True

    def __init__(self, rebalance_every=50, threshold=1.05):
        self.rebalance_every, self.threshold = rebalance_every, threshold

    def run(self, s):
        d = s.domain
        owned = s.P.take(s.owned())
        if d.size > 1 and s.step % self.rebalance_every == 0 and d.imbalance(len(owned)) > self.threshold:
            s.P, s.i0, s.i1, s.nb = d.rebalance(owned)
        else:
            s.P, s.i0, s.i1, s.nb = d.redistribute(owned)


class Density(Stage):
    name = "density"
    halo_reads = density.SUMMATION.halo
    writes = density.SUMMATION.writes + ("rho",)

    def run(self, s):
        density.number_density(s.i0, s.i1, s.nb, s.kp, density.SUMMATION.arrays(s.P))
        density.mass_density(s.i0, s.i1, s.P["m"], s.P["n"], s.P["rho"])


class ContinuityDensity(Stage):
    """particles.density = "continuity": dn/dt = sum (v_i - v_j).grad W (+ delta-SPH diffusion).

    In a step it runs where Density would, after the drift and the cell-list rebuild: the rate at
    the drifted positions with the half-step velocities, then the second half kick of n (the first
    is in Kick, with this same rate from the step before), so the EOS sees n at the new time, as it
    would with summation. In the setup (kick=False) it only evaluates the first rate. Boundary n is
    the wall condition's, from the previous wall_pressure stage (lagged, in the diffusion term only).
    """

    def __init__(self, diffusion: float, kick: bool):
        self.diffusion, self.kick = diffusion, kick  # diffusion = 2 delta h c0
        self.name = "continuity" + ("+delta_sph" if diffusion > 0 else "")
        self.halo_reads = density.CONTINUITY.halo + (("n",) if diffusion > 0 else ())
        self.writes = density.CONTINUITY.writes + (("n", "rho") if kick else ())

    def run(self, s):
        P = s.P
        density.number_density_rate(s.i0, s.i1, s.nb, s.kp, self.diffusion, density.CONTINUITY.arrays(P))
        if self.kick:
            integrate.kick_number_density(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["n"], P["dndt"])
            density.mass_density(s.i0, s.i1, P["m"], P["n"], P["rho"])


class Shifting(Stage):
    """Particle shifting (psph.physics.stabilisers), the last position change of a step.

    It runs after the step's rates and kick, before the blow-up check: the cell list is the one
    built for exactly these positions (nothing moved since Neighbours), so the gather is complete;
    every rate of the step saw the unshifted positions; the next step's Neighbours rebuilds the
    cells and halo from the shifted ones, and the blow-up check sees them.
    """

    name = "shifting"
    halo_reads = stabilisers.SHIFTING.halo
    writes = stabilisers.SHIFTING.writes

    def __init__(self, coefficient: float, w_dx: float, max_shift: float, region):
        self.coefficient, self.w_dx, self.max_shift = coefficient, w_dx, max_shift  # coefficient = A h^2
        self.region = tuple(float(e) for e in region)  # (x0, x1, y0, y1) a shift may not leave
        self.largest = 0.0  # largest shift of the last call on this rank

    def run(self, s):
        P = s.P
        shifting = (self.coefficient, stabilisers.ANTI_CLUMPING, self.w_dx, self.max_shift, self.region)
        self.largest = stabilisers.shift_positions(s.i0, s.i1, s.nb, s.kp, shifting, stabilisers.SHIFTING.arrays(P))


class Temperature(Stage):
    name = "temperature"
    writes = ("T",)

    def run(self, s):
        eos.temperature_from_energy(s.i0, s.i1, s.P["kind"], s.P["U"], s.P["cp"], s.P["T"])


class EquationOfState(Stage):
    name = "eos"
    writes = ("p",)

    def run(self, s):
        P = s.P
        s.c_max = eos.pressure(s.i0, s.i1, s.law, s.par, P["kind"], P["rho"], P["rho0"], P["T"], P["p"])


class WallBoundary(Stage):
    name = "wall_pressure"
    halo_reads = boundaries.WALL_CONDITION.halo
    writes = boundaries.WALL_CONDITION.writes

    def run(self, s):
        boundaries.wall_pressure(s.i0, s.i1, s.nb, s.kp, s.law, s.par, s.gravity, boundaries.WALL_CONDITION.arrays(s.P))


class Rates(Stage):
    """Momentum and/or conduction in one neighbour walk (psph.physics.rates)."""

    def __init__(self, motion: bool, heat: bool, viscous: bool):
        self.motion, self.heat, self.viscous = motion, heat, viscous
        self.name = "+".join(n for n, on in (("momentum", motion), ("conduction", heat)) if on)
        self.halo_reads = tuple(
            dict.fromkeys((rates.MOMENTUM_HALO if motion else ()) + (rates.CONDUCTION_HALO if heat else ()))
        )
        self.writes = (("ax", "ay") if motion else ()) + (("dUdt",) if heat else ())
        self.scratch = GrowingBuffers(3)  # 1/n^2 and the velocity neighbours see, per local particle

    def run(self, s):
        switches = (self.motion, self.heat, s.conduction_scale, s.gravity, s.viscous_scale if self.viscous else 0.0)
        rates.interaction_rates(
            s.i0, s.i1, s.nb, s.kp, switches, rates.RATES.arrays(s.P), tuple(self.scratch.views(len(s.P)))
        )


class Buoyancy(Stage):
    """The Boussinesq body force -beta (T - T0) g (psph.physics.buoyancy), after the rates pass."""

    name = "boussinesq"
    writes = ("ax", "ay")

    def __init__(self, beta: float, T0: float, gravity: tuple):
        self.beta, self.T0, self.gravity = beta, T0, gravity

    def run(self, s):
        P = s.P
        buoyancy.boussinesq_acceleration(
            s.i0, s.i1, P["kind"], self.beta, self.T0, self.gravity, P["T"], P["ax"], P["ay"]
        )


class HydrostaticReference(Stage):
    """physics.hydrostatic_reference (psph.physics.relaxation): the momentum pass sees p - p_h.

    `subtract` runs just before the rates pass (after the wall condition, which needs the
    absolute p); the restoring stage right after it adds p_h back and the exact -rho_ref g / rho
    that the pair sum of p_h would have given, so every other reader sees the absolute pressure.
    """

    def __init__(self, subtract: bool, p_c: float, rho_ref: float, gravity: tuple, centre: tuple):
        self.subtract = subtract
        self.p_c, self.rho_ref, self.gravity, self.centre = p_c, rho_ref, gravity, centre
        self.name = "hydrostatic_reference" if subtract else "hydrostatic_restore"
        self.writes = ("p",) if subtract else ("p", "ax", "ay")

    def run(self, s):
        P = s.P
        relaxation.shift_pressure(
            s.i0,
            s.i1,
            -1.0 if self.subtract else 1.0,
            self.p_c,
            self.rho_ref,
            self.gravity,
            self.centre,
            P["x"],
            P["y"],
            P["p"],
        )
        if not self.subtract:
            relaxation.restore_hydrostatic_gradient(
                s.i0, s.i1, P["kind"], self.rho_ref, self.gravity, P["rho"], P["ax"], P["ay"]
            )


def hydrostatic_reference_stages(scene, layout, motion):
    """(subtract, restore) stages when the scene asks for physics.hydrostatic_reference, else None."""
    if not (motion and scene["physics"].get("hydrostatic_reference", False)):
        return None
    law, par = eos.law_parameters(scene["eos"])
    rho_ref = float(scene["material"]["rho0"])
    p_c = float(eos.pressure_of(law, par, rho_ref, rho_ref, float(scene["initial"]["T"])))
    g = buoyancy.uniform_gravity(scene)
    centre = tuple(0.5 * float(e) for e in layout.extent)
    return (HydrostaticReference(True, p_c, rho_ref, g, centre), HydrostaticReference(False, p_c, rho_ref, g, centre))


class VelocityDamping(Stage):
    """Settling before t = 0 (initial.settle_time): v *= exp(-dt / tau) after each step's kicks."""

    name = "settle_damping"
    writes = ("vx", "vy")

    def __init__(self, tau: float):
        self.tau = tau

    def run(self, s):
        relaxation.damp_velocity(s.i0, s.i1, s.P["kind"], math.exp(-s.dt / self.tau), s.P["vx"], s.P["vy"])


def build_settle_pipeline(scene, layout, domain) -> "Pipeline":
    """The scene's pipeline with heat off and velocity damping before the blow-up check."""
    quiet = dict(scene, physics=dict(scene["physics"], conduction=False))
    pipe = build_pipeline(quiet, layout, domain)
    pipe.step.insert(len(pipe.step) - 1, VelocityDamping(float(scene["initial"]["settle_tau"])))
    return pipe


class Kick(Stage):
    """Half a leapfrog kick of velocity (motion), internal energy (heat) and, with continuity
    density, number density (number_density: the first kick only, see ContinuityDensity)."""

    name = "kick"

    def __init__(self, motion: bool, heat: bool, number_density: bool = False):
        self.motion, self.heat, self.number_density = motion, heat, number_density
        self.writes = (("vx", "vy") if motion else ()) + (("U",) if heat else ()) + (("n",) if number_density else ())

    def run(self, s):
        P = s.P
        if self.motion:
            integrate.kick_velocity(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["vx"], P["vy"], P["ax"], P["ay"])
        if self.heat:
            integrate.kick_energy(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["U"], P["dUdt"])
        if self.number_density:
            integrate.kick_number_density(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["n"], P["dndt"])


class Drift(Stage):
    name = "drift"
    writes = ("x", "y")

    def run(self, s):
        P = s.P
        integrate.drift(s.i0, s.i1, P["kind"], s.dt, P["x"], P["y"], P["vx"], P["vy"])


class WallReflection(Stage):
    """Impermeable walls and bodies (psph.physics.boundaries.reflect_at_walls), right after the
    drift, so the cell list, halo and blow-up check see the reflected positions. Runs only when
    the scene has closed walls or bodies and motion."""

    name = "wall_reflection"
    writes = ("x", "y", "vx", "vy")

    def __init__(self, faces, bodies):
        self.faces = tuple(float(f) for f in faces)
        self.bodies = np.array(bodies, dtype=np.float64).reshape(-1, 3)
        self.reflected = 0  # particles reflected on this rank so far

    def run(self, s):
        P = s.P
        self.reflected += boundaries.reflect_at_walls(
            s.i0, s.i1, P["kind"], self.faces, self.bodies, P["x"], P["y"], P["vx"], P["vy"]
        )


def wall_reflection_stage(scene, layout):
    """The WallReflection of the scene's closed walls and bodies, or None if it has neither."""
    walls = scene["walls"]
    if not walls.get("reflect", True):
        return None
    Lx, Ly = layout.extent
    closed = {side: walls[side]["type"] not in NO_WALL_PARTICLES for side in ("left", "right", "bottom", "top")}
    faces = (
        0.0 if closed["left"] else -math.inf,
        Lx if closed["right"] else math.inf,
        0.0 if closed["bottom"] else -math.inf,
        Ly if closed["top"] else math.inf,
    )
    bodies = [(b["center"][0], b["center"][1], b["radius"]) for b in scene.get("bodies", [])]
    if not bodies and not any(closed.values()):
        return None
    return WallReflection(faces, bodies)


class TimeStep(Stage):
    """Limits (3) and (4) on owned particles, the blow-up check, and ONE global MIN reduce.

    A MIN is exact, so dt is the same bit pattern on any number of ranks. The failure code
    travels in the same reduce, encoded as -(cause * 2^40 + id), and so does a stop request
    (a caught signal, as -signum), so every rank stops at the same step boundary.
    """

    name = "timestep"

    def __init__(self, scene, motion: bool, heat: bool, viscous: bool, nu_max: float, T_range: tuple):
        self.nu_max = nu_max  # material constants: the viscous limit never changes
        width = max(T_range[1] - T_range[0], 1.0)
        self.T_band = (T_range[0] - width, T_range[1] + width)
        tm = scene["time"]
        self.const = {k: float(tm[k]) for k in timestep.LIMITS}
        self.motion, self.heat, self.viscous = motion, heat, viscous
        lo, hi = scene["checks"]["density_band"]
        self.band = (float(lo), float(hi))
        self.fixed_dt = float(tm.get("dt", 0.0) or 0.0)

    def local_limits(self, s):
        P, i0, i1, h = s.P, s.i0, s.i1, s.h
        lim = dict.fromkeys(timestep.LIMITS, math.inf)
        if self.motion:
            if self.viscous:
                lim["viscous"] = timestep.viscous_limit(self.const["viscous"], h, self.nu_max)
            lim["cfl"] = timestep.cfl_limit(self.const["cfl"], h, s.c_max)
            a = momentum.max_acceleration(i0, i1, P["kind"], P["ax"], P["ay"])
            lim["force"] = timestep.force_limit(self.const["force"], h, a)
        if self.heat:
            f = timestep.conduction_limit_factor(i0, i1, P["kind"], P["rho"], P["cp"], P["kappa"])
            lim["conduction"] = timestep.conduction_limit(self.const["conduction"], h, f)
        return lim

    def run(self, s):
        P = s.P
        if self.motion or not s.limits:
            s.static_limits = self.local_limits(s)
        limits = (s.layout.bounds, self.band, self.motion, self.T_band)
        cause, pid = integrate.check_state(s.i0, s.i1, limits, integrate.CHECKED.arrays(P))
        code = -(float(cause) * 2.0**40 + float(max(pid, 0))) if cause else 0.0
        values = [s.static_limits[k] for k in timestep.LIMITS] + [code, -float(s.stop_requested)]
        reduced = s.domain.comm.min_array(values)
        s.limits = dict(zip(timestep.LIMITS, (float(v) for v in reduced[:-2])))
        if reduced[-2] < 0:
            v = int(-reduced[-2])
            s.failure = (v >> 40, v & ((1 << 40) - 1))
        else:
            s.failure = (0, -1)
        s.stop = int(-reduced[-1])


class Pipeline:
    """Setup stages (run once) and step stages (run every step), with halo bookkeeping and timers."""

    def __init__(self, setup, step, domain):
        self.setup, self.step, self.domain = setup, step, domain
        self.stale = set(DERIVED)
        self.timers = {}

    def names(self):
        return [st.name for st in self.step]

    def _timed(self, name, fn, *args):
        t = time.perf_counter()
        fn(*args)
        rec = self.timers.setdefault(name, [0, 0.0])
        rec[0] += 1
        rec[1] += time.perf_counter() - t

    def run(self, stages, s):
        for st in stages:
            need = [f for f in st.halo_reads if f in self.stale]
            if need:
                self._timed("halo_exchange", self.domain.update_halo, s.P, need)
                self.stale.difference_update(need)
            self._timed(st.name, st.run, s)
            if st.rebuilds_halo:
                self.stale = set(DERIVED)
            else:
                self.stale.update(st.writes)


def scene_physics(scene, layout):
    """Which effects this scene calls for."""
    motion = bool(scene["physics"]["motion"])
    heat = bool(scene["physics"]["conduction"]) and layout.fluid_kappa_max > 0
    viscous = motion and layout.mu_max > 0
    boundaries_present = layout.n_total > layout.count(FLUID)
    uses_T = heat or eos.USES_TEMPERATURE[eos.LAWS[scene["eos"]["law"]]]
    return dict(
        motion=motion,
        heat=heat,
        viscous=viscous,
        boundaries=boundaries_present,
        temperature=uses_T,
        gravity=any(g != 0 for g in scene["physics"]["gravity"]),
    )


def reference_sound_speed(scene, layout) -> float:
    """c0 of the delta-SPH term: the largest sound speed of fluid at rest density over the initial
    temperatures (c0 itself for the Morris and Tait laws). A scene constant: the same on every rank."""
    law, par = eos.law_parameters(scene["eos"])
    return max(eos.reference_sound_speed(law, par, rho0, T) for rho0 in layout.fluid_rho0 for T in layout.T_range)


def stabiliser_stages(scene, layout, motion):
    """(density stage of a step, its setup rate stage or None, shifting stage or None) a scene asks for."""
    stab = scene.get("stabilisers", {})
    continuity = motion and scene["particles"].get("density", "summation") == "continuity"
    delta, shifting = float(stab.get("delta_sph", 0.0)), float(stab.get("shifting", 0.0))
    h = layout.h
    diffusion = 2.0 * delta * h * reference_sound_speed(scene, layout) if continuity and delta > 0 else 0.0
    density_step = ContinuityDensity(diffusion, kick=True) if continuity else Density()
    density_setup = ContinuityDensity(diffusion, kick=False) if continuity else None
    shift = None
    if motion and shifting > 0:
        kernel = KERNELS[scene["particles"]["kernel"]]
        w_dx = float(kernel_w(kernel, layout.dx / h, normalisation(kernel, 2, h)))
        Lx, Ly = layout.extent  # no wall to keep off along a periodic x
        x_range = (-math.inf, math.inf) if layout.periodic_x else (0.0, Lx)
        shift = Shifting(shifting * h * h, w_dx, stabilisers.MAX_SHIFT * layout.dx, x_range + (0.0, Ly))
    return density_step, density_setup, shift


def phases(**named) -> list:
    """The stages of the named phases, in the order given; a phase is a stage, a list of them, or None
    (not in this scene)."""
    stages = []
    for phase in named.values():
        stages += [st for st in (phase if isinstance(phase, list) else [phase]) if st is not None]
    return stages


def build_pipeline(scene, layout, domain) -> Pipeline:
    ph = scene_physics(scene, layout)
    motion, heat = ph["motion"], ph["heat"]
    reference = hydrostatic_reference_stages(scene, layout, motion) or (None, None)
    boussinesq = buoyancy.parameters(scene) if motion else None
    rates_phase = phases(
        eos=EquationOfState() if motion else None,
        wall_condition=WallBoundary() if motion and ph["boundaries"] else None,
        hydrostatic_reference=reference[0] if motion or heat else None,
        pair_rates=Rates(motion, heat, ph["viscous"]) if motion or heat else None,
        hydrostatic_restore=reference[1] if motion or heat else None,
        body_force=Buoyancy(*boussinesq) if boussinesq is not None else None,
    )
    tstep = TimeStep(scene, motion, heat, ph["viscous"], layout.fluid_nu_max, layout.T_range)
    temperature = Temperature() if ph["temperature"] else None
    density_step, density_setup, shift = stabiliser_stages(scene, layout, motion)
    setup = phases(
        neighbours=Neighbours(),
        density=Density(),
        temperature=temperature,
        rates=rates_phase,
        density_rate=density_setup,
        timestep=tstep,
    )
    if motion:
        step = phases(
            first_kick=Kick(motion, heat, number_density=density_setup is not None),
            drift=Drift(),
            reflection=wall_reflection_stage(scene, layout),
            neighbours=Neighbours(),
            density=density_step,
            temperature=temperature if heat else None,
            rates=rates_phase,
            second_kick=Kick(motion, heat),
            shifting=shift,
            timestep=tstep,
        )
    else:
        kick = Kick(motion, heat)
        step = phases(first_kick=kick, temperature=temperature, rates=rates_phase, second_kick=kick, timestep=tstep)
    return Pipeline(setup, step, domain)
