"""The dam-break impact on the downstream wall against Lobovsky et al. (2014): the `lobovsky` scene at
H/30, its coarsest study rung (docs/FREE_SURFACE.md, "The scene now"; about 50 CPU s).

The first impact's time within 5 % at sensors 1 and 3, sensor 3's peak level within 15 % on its own
6 mm face, and sensor 1's level read the peers' way within 25 % (it is -21.6 % at H/30, -15.2 % at
H/40 and +7.4 % at H/60, rising with resolution). The scene before, with no-slip walls and the cubic
spline at h = 1.3 dx, read sensor 1 at 3-7 times the experiment's level and would fail.
"""

import pytest

from psph.scene import load_scene
from psph.studies.impact import impacts

from sphcase import simulation


@pytest.mark.slow
def test_the_first_impact_on_the_wall_sensors(tmp_path):
    sim = simulation(load_scene("lobovsky", ["particles.dx=0.01", "time.end=0.48"]), tmp_path)
    sim.run()
    rows = {r["probe"]: r for r in impacts(str(tmp_path))}
    for name in ("p1", "p3"):
        assert abs(rows[name]["err_time"]) < 0.05, rows[name]
    assert abs(rows["p3"]["err_level"]) < 0.15, rows["p3"]
    assert abs(rows["p1"]["err_level"]) < 0.25, rows["p1"]


@pytest.mark.slow
def test_the_3d_tank_follows_the_2d_column(tmp_path):
    """lobovsky-3d: the column spans the tank's width between free-slip walls, so the flow is the 2D scene's
    until the impact: at H/10 (about 50 CPU s) its surge front is the 2D scene's (same dx and h/dx) within 3 %
    at every snapshot before the impact, and the sensors see the surge arrive within 2 % of the same time.
    A tank 1.5 m long (its surge arrives 8.8 % early) or a column 0.25 m high (fronts 5.3 % apart) fails it;
    no-slip front and back walls do not (1.7 %: at Re 1e4 their hold on the front is below the band).
    Its probes stand at the experiment's sensors, so `study` and `measure impact` score it (and draw it)."""
    from psph.scene.layout import build_layout
    from psph.studies.impact import impact_reference, sensor_of
    from psph.studies.surge import history

    # both at h = 1.3 dx (the scene's is 2 dx): the test checks the tank, and the narrower support costs 2.8 times less
    cheap = ["particles.dx=0.03", "particles.h_over_dx=1.3", "time.end=0.48", "time.output_interval=0.04"]
    tank = load_scene("lobovsky-3d", cheap)
    assert build_layout(tank).dim == 3 and impact_reference(tank) is not None
    assert [sensor_of(tank, p["at"]) for p in tank["probes"]] == [0.003, 0.003, 0.03]
    assert all(p["at"][2] == 0.5 * tank["domain"]["size"][2] for p in tank["probes"])  # the centre line
    column = load_scene("lobovsky", cheap)
    runs = {}
    for name, sc in (("3d", tank), ("2d", column)):
        simulation(sc, tmp_path / name).run()
        runs[name] = (history(str(tmp_path / name)), {r["probe"]: r for r in impacts(str(tmp_path / name))})
    fronts = {name: [r["z_over_a"] for r in rows if r["time"] < 0.44] for name, (rows, _) in runs.items()}
    assert len(fronts["3d"]) == len(fronts["2d"]) == 11
    for z3, z2 in zip(fronts["3d"], fronts["2d"]):
        assert abs(z3 / z2 - 1.0) < 0.03, (fronts["3d"], fronts["2d"])
    assert fronts["3d"][-1] > 1.4 / 0.6  # the surge is near the far wall (x = 1.61 m) by t = 0.4 s
    for probe in ("p1", "p3"):
        rise3, rise2 = runs["3d"][1][probe]["T_rise"], runs["2d"][1][probe]["T_rise"]
        assert abs(rise3 / rise2 - 1.0) < 0.02, (probe, rise3, rise2)
    # `measure OUT... impact --png`: both runs' records at the two sensors, one PNG
    from psph.studies.impact import plot_impacts

    png = plot_impacts(str(tmp_path / "impact.png"), [str(tmp_path / "3d"), str(tmp_path / "2d")])
    assert (tmp_path / "impact.png").stat().st_size > 20_000 and png.endswith("impact.png")
