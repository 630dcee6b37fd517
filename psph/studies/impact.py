"""The first impact of a dam-break surge on the downstream wall against Lobovsky et al. (2014)
(`python -m psph measure OUT impact`).

Their tank: a water column H = 0.3 m high and 2H wide against the left wall of a tank 1.61 m long;
pressure sensors on the downstream (right) wall at 3, 15, 30 and 80 mm above the floor. The table
below is the first impact of sensors 1 (3 mm) and 3 (30 mm): the time T = t sqrt(g / H) and the
level p / (rho0 g H) of the first pressure peak, read off the record digitised in PySPH's
examples/db_exp_data.py (get_lobovsky_data).

A run's probes (the scene's [[probes]], OUT/probes.csv) are read the same way: the first peak is
the largest pressure within RISE_WINDOW (in T) after the probe first reads WET_LEVEL rho0 g H
(the surge has reached it). A probe with a `diameter` records the mean over its face
(psph.physics.probes), one with a `sample_rate` is read as the means over its sampling intervals
(`sampled`). `mean` is the first impact's mean pressure over MEAN_WINDOW from the rise (its
impulse over that window), read the same way off the experiment's record and the run's: a peak
of the run's is one draw of a ringing contact (docs/FREE_SURFACE.md), its mean is not. H is the
height of the first snapshot's fluid, g the scene's |gravity|. Errors are run / experiment - 1
of the peak's time and level and of the mean, for each probe at a sensor's height (to 1 mm) on
the tank's right wall.
"""

from __future__ import annotations

import math
import os

import numpy as np

from psph.particles import FLUID

LOBOVSKY_2014 = dict(
    source="Lobovsky et al. (2014), J. Fluids Struct. 48, H = 300 mm, downstream-wall sensors "
    "(digitised in PySPH's examples/db_exp_data.py)",
    # sensor height [m]: (T of the first peak, p / (rho0 g H) there, the mean p / (rho0 g H) over the
    # MEAN_WINDOW after the rise: the same record's trapezoidal mean from its first point >= WET_LEVEL)
    sensors={0.003: (2.450, 2.843, 2.005), 0.03: (2.774, 1.518, 1.164)},
)
WET_LEVEL = 0.1  # p / (rho0 g H) from which the surge has reached a probe
RISE_WINDOW = 0.3  # in T: the experiment's sensor 1 peaks 0.02 after its rise, and is down to 40 % by 0.4
MEAN_WINDOW = 0.2  # in T: the first impact's mean pressure (its impulse / MEAN_WINDOW)
SENSOR_TOLERANCE = 1e-3  # m


def first_peak(t, p, g, H, rho0) -> tuple:
    """(T of the rise, T of the first peak, p_peak / (rho0 g H)) of one probe's record; nan if dry."""
    T = np.asarray(t) * math.sqrt(g / H)
    level = np.asarray(p) / (rho0 * g * H)
    wet = np.flatnonzero(level >= WET_LEVEL)
    if not len(wet):
        return math.nan, math.nan, math.nan
    rise = T[wet[0]]
    window = np.flatnonzero((T >= rise) & (T <= rise + RISE_WINDOW))
    k = window[np.argmax(level[window])]
    return float(rise), float(T[k]), float(level[k])


def impact_mean(t, p, g, H, rho0, T_rise) -> float:
    """The mean p / (rho0 g H) over MEAN_WINDOW (in T) from T_rise: the first impact's pressure
    impulse over that window divided by it (trapezoidal on the record's own samples); nan if dry."""
    if not math.isfinite(T_rise):
        return math.nan
    T = np.asarray(t) * math.sqrt(g / H)
    level = np.asarray(p) / (rho0 * g * H)
    ends = (T_rise, T_rise + MEAN_WINDOW)
    inside = (T > ends[0]) & (T < ends[1])
    grid = np.concatenate([[ends[0]], T[inside], [ends[1]]])
    return float(np.trapezoid(np.interp(grid, T, level), grid) / MEAN_WINDOW)


def sampled(t, p, rate):
    """The record as a sensor sampling at `rate` [Hz] reports it: the mean of p over each interval
    [k, k + 1) / rate, at the interval's middle (the run's steps are shorter than 1/rate); the
    record itself for rate 0."""
    t, p = np.asarray(t, dtype=float), np.asarray(p, dtype=float)
    if rate <= 0.0:
        return t, p
    interval = np.floor(t * rate).astype(np.int64)
    bins, index = np.unique(interval, return_inverse=True)
    return (bins + 0.5) / rate, np.bincount(index, weights=p) / np.bincount(index)


def sensor_of(scene, at):
    """The Lobovsky sensor height a probe stands at (on the right wall), or None."""
    x_wall = float(scene["domain"]["size"][0])
    if abs(float(at[0]) - x_wall) > SENSOR_TOLERANCE:
        return None
    return next((y for y in LOBOVSKY_2014["sensors"] if abs(float(at[1]) - y) <= SENSOR_TOLERANCE), None)


def probe_records(out) -> tuple:
    """(scene, H, g, rho0, {probe name: (t, p)}) of a run: each probe's record as its sensor reports it
    (`sampled` at the probe's sample_rate). H is the height of the first snapshot's fluid."""
    from psph.io.diagnostics import read_diagnostics
    from psph.io.snapshots import read_snapshot
    from psph.studies.measures import _h5_path, complete_indices, read_state

    h5 = _h5_path(out)
    _, _, scene = read_state(out, complete_indices(out)[0])
    fields, _ = read_snapshot(h5, complete_indices(out)[0])
    fluid = fields["kind"] == FLUID
    dx = float(scene["particles"]["dx"])
    H = float(fields["y"][fluid].max()) + 0.5 * dx
    g = math.hypot(*(float(v) for v in scene["physics"]["gravity"]))
    rho0 = float(scene["material"]["rho0"])
    record = read_diagnostics(os.path.join(os.path.dirname(h5), "probes.csv"))
    series = {
        probe["name"]: sampled(record["time"], record[probe["name"]], float(probe.get("sample_rate") or 0.0))
        for probe in scene.get("probes", [])
    }
    return scene, H, g, rho0, series


def impacts(out) -> list:
    """One row per probe of a run: its first peak and the errors against the sensor it stands at."""
    scene, H, g, rho0, series = probe_records(out)
    rows = []
    for probe in scene.get("probes", []):
        t, p = series[probe["name"]]
        rise, T_peak, level = first_peak(t, p, g, H, rho0)
        mean = impact_mean(t, p, g, H, rho0, rise)
        sensor = sensor_of(scene, probe["at"])
        ref = LOBOVSKY_2014["sensors"].get(sensor, (math.nan, math.nan, math.nan))
        rows.append(
            dict(
                probe=probe["name"],
                y=float(probe["at"][1]),
                diameter=float(probe.get("diameter") or 0.0),
                sample_rate=float(probe.get("sample_rate") or 0.0),
                T_rise=rise,
                T_peak=T_peak,
                level=level,
                T_ref=ref[0],
                level_ref=ref[1],
                err_time=T_peak / ref[0] - 1.0,
                err_level=level / ref[1] - 1.0,
                mean=mean,
                mean_ref=ref[2],
                err_mean=mean / ref[2] - 1.0,
            )
        )
    return rows


def plot_impacts(path, outs, labels=None) -> str:
    """The runs' pressure records at the Lobovsky sensors, p / (rho0 g H) against T = t sqrt(g / H): one
    panel per sensor (3 mm, 30 mm), one line per probe standing at it (as its face and sample rate read
    it; labels: the scene, dx and h unless given), each run's first peak marked; the experiment's first
    peak as a star inside the box of the targets (time within 5 %, level within 15 %)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    sensors = sorted(LOBOVSKY_2014["sensors"])
    fig = Figure(figsize=(6.0 * len(sensors), 5.8), dpi=110)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, len(sensors), k + 1) for k in range(len(sensors))]
    for ax, sensor in zip(axes, sensors):
        T_ref, level_ref, _ = LOBOVSKY_2014["sensors"][sensor]
        ax.add_patch(
            Rectangle((0.95 * T_ref, 0.85 * level_ref), 0.1 * T_ref, 0.3 * level_ref, color="0.85", zorder=0, lw=0)
        )
        ax.plot([T_ref], [level_ref], "*", color="black", ms=14, zorder=5, label="Lobovsky et al. (2014), first peak")
    for k, out in enumerate(outs):
        scene, H, g, rho0, series = probe_records(out)
        particles = scene["particles"]
        name = (
            labels[k]
            if labels
            else f"{scene['name']}, dx {1e3 * float(particles['dx']):g} mm, h {particles['h_over_dx']:g} dx"
        )
        for probe in scene.get("probes", []):
            sensor = sensor_of(scene, probe["at"])
            if sensor is None:
                continue
            ax = axes[sensors.index(sensor)]
            t, p = series[probe["name"]]
            T, level = np.asarray(t) * math.sqrt(g / H), np.asarray(p) / (rho0 * g * H)
            line = ax.plot(T, level, lw=1.0, label=f"{name}: {probe['name']}")[0]
            _, T_peak, peak = first_peak(t, p, g, H, rho0)
            if math.isfinite(T_peak):
                ax.plot([T_peak], [peak], "o", color=line.get_color(), ms=6, markeredgecolor="black", mew=0.6)
    for ax, sensor in zip(axes, sensors):
        T_ref = LOBOVSKY_2014["sensors"][sensor][0]
        ax.set_xlim(T_ref - 0.5, T_ref + 0.5)
        ax.set_xlabel("T = t sqrt(g / H)")
        ax.set_ylabel("p / (rho0 g H)")
        ax.set_title(f"sensor at {1e3 * sensor:g} mm (grey: time within 5 %, level within 15 %)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)  # below: off the peaks
    fig.suptitle("wall pressure at the Lobovsky sensors; " + LOBOVSKY_2014["source"], fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path)
    return path


def format_impacts(rows) -> str:
    lines = [
        f"{'probe':>6} {'y [m]':>7} {'D [mm]':>6} {'f [kHz]':>7} {'T rise':>7} {'T peak':>7} {'p/rho g H':>9} "
        f"{'exp T':>6} {'exp p':>6} {'err T':>7} {'err p':>7} {'mean':>6} {'exp':>6} {'err':>7}"
    ]

    def pct(v):
        return f"{100 * v:+6.1f}%" if math.isfinite(v) else f"{'-':>7}"

    for r in rows:
        lines.append(
            f"{r['probe']:>6} {r['y']:7.4f} {1e3 * r['diameter']:6.1f} {1e-3 * r['sample_rate']:7.1f} "
            f"{r['T_rise']:7.3f} {r['T_peak']:7.3f} {r['level']:9.3f} "
            f"{r['T_ref']:6.3f} {r['level_ref']:6.3f} {pct(r['err_time'])} {pct(r['err_level'])} "
            f"{r['mean']:6.3f} {r['mean_ref']:6.3f} {pct(r['err_mean'])}"
        )
    return "\n".join(lines)


class ImpactReference:
    """Scores a study run by its first probe at a Lobovsky sensor (psph.studies.study)."""

    name = "lobovsky"
    description = LOBOVSKY_2014["source"] + "; first impact peak at the lowest sensor"

    def score(self, h5path) -> dict:
        rows = [r for r in impacts(h5path) if math.isfinite(r["T_ref"])]
        first = min(rows, key=lambda r: r["y"])
        return {k: first[k] for k in ("err_time", "err_level", "T_peak", "level")}


def impact_reference(scene) -> ImpactReference | None:
    """An ImpactReference when a probe of the scene stands at a Lobovsky sensor on its right wall."""
    if any(sensor_of(scene, p["at"]) is not None for p in scene.get("probes", [])):
        return ImpactReference()
    return None


def run_impact(args) -> int:
    """`psph measure OUT impact`: the first impact peak at each probe of each run."""
    for out in args.out:
        print(f"{out}:")
        print(format_impacts(impacts(out)))
        print(
            f"T = t sqrt(g/H), p / (rho0 g H); mean: over {MEAN_WINDOW} in T from the rise; reference: "
            + LOBOVSKY_2014["source"]
        )
    if args.png:
        print(f"wrote {plot_impacts(args.png, args.out)}")
    return 0
