"""Short-run checksums of every built-in and test scene: the bitwise regression reference.

A change that is not meant to change physics must leave every snapshot bitwise as it was. Each case
runs a few steps (and a short settling where the scene settles), writes its snapshots, and the
checksum is a SHA-256 over every dataset of every ``Step#K`` group (name, dtype, bytes; the writer
sorts by id, so the digest does not depend on the number of ranks) and the groups' time and step.

    python -m tests.regression.checksums --update     # rewrite checksums.json (a physics change)
"""

import hashlib
import json
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = Path(__file__).with_name("checksums.json")
STEPS = "time.max_steps=25"
SETTLE = ("initial.settle_time=0.4", "initial.settle_tau=0.02")

_B = ROOT / "psph" / "scene" / "builtin"
_T = ROOT / "tests" / "scenes"
_S = ROOT / "tests" / "stability" / "scenes"

# the 3D channel of tests/scenes/poiseuille-3d.toml turned: plates at x = 0 and x = L, periodic along y
# and z, driven along y (tests/physics/test_periodic_3d.py runs it too)
CHANNEL_ALONG_Y = (
    "walls.left.type=adiabatic",
    "walls.right.type=adiabatic",
    "walls.bottom.type=periodic",
    "walls.top.type=periodic",
    "domain.size=[1.0e-3, 8.0e-4, 8.0e-4]",
    "physics.gravity=[0.0, 2.0e-4, 0.0]",
)

# (case id, scene file, overrides): every shipped and test scene, plus the options that only
# some scenes switch on (stabilisers, the other buoyancy variant, motion off in a flow scene)
CASES = [
    ("builtin/cavity", _B / "cavity.toml", ()),
    ("builtin/cavity-boussinesq", _B / "cavity.toml", ("flow.buoyancy=boussinesq",)),
    ("builtin/cavity-3d", _B / "cavity-3d.toml", ()),
    ("builtin/cavity-3d-expansion", _B / "cavity-3d.toml", ("flow.buoyancy=expansion",)),
    ("builtin/cooling-slab", _B / "cooling-slab.toml", ()),
    ("builtin/cube-conduction", _B / "cube-conduction.toml", ()),
    ("builtin/dam-break", _B / "dam-break.toml", ()),
    ("builtin/dam-break-3d", _B / "dam-break-3d.toml", ()),
    ("builtin/dam-break-3d-walls", _B / "dam-break-3d-walls.toml", ()),
    ("builtin/demo", _B / "demo.toml", ()),
    ("builtin/demo-3d", _B / "demo-3d.toml", ()),
    ("builtin/electronics-3d", _B / "electronics-3d.toml", ()),
    ("builtin/heated-box", _B / "heated-box.toml", SETTLE),
    ("builtin/heated-plate", _B / "heated-plate.toml", ()),
    ("builtin/pipe", _B / "pipe.toml", SETTLE),
    ("builtin/pipe-3d", _B / "pipe-3d.toml", SETTLE),
    ("builtin/poiseuille", _B / "poiseuille.toml", ()),
    ("builtin/rayleigh-benard", _B / "rayleigh-benard.toml", ()),
    ("builtin/solid-conduction", _B / "solid-conduction.toml", ()),
    ("builtin/taylor-green", _B / "taylor-green.toml", ()),
    ("builtin/still-pool", _B / "still-pool.toml", ()),
    ("builtin/lobovsky", _B / "lobovsky.toml", ()),
    ("builtin/lobovsky-3d", _B / "lobovsky-3d.toml", ("particles.dx=0.02",)),  # H/15: 25 steps of 3 375 fluid
    ("builtin/hot-fill", _B / "hot-fill.toml", ()),
    ("test/buoyant-blob", _T / "buoyant-blob.toml", ()),
    ("test/channel-y", _T / "channel-y.toml", ()),
    ("test/conduction-halfplanes", _T / "conduction-halfplanes.toml", ()),
    ("test/conjugate-flow", _T / "conjugate-flow.toml", ()),
    ("test/conduction-halfspaces-3d", _T / "conduction-halfspaces-3d.toml", ()),
    ("test/conduction-plate", _T / "conduction-plate.toml", ()),
    ("test/conduction-wave", _T / "conduction-wave.toml", ()),
    ("test/hydrostatic-tank", _T / "hydrostatic-tank.toml", ()),
    ("test/hydrostatic-tank-3d", _T / "hydrostatic-tank-3d.toml", ()),
    ("test/insulated-box", _T / "insulated-box.toml", ()),
    ("test/insulated-box-3d", _T / "insulated-box-3d.toml", ()),
    ("test/pipe-small", _T / "pipe-small.toml", ()),
    ("test/poiseuille-3d", _T / "poiseuille-3d.toml", ()),
    ("test/rb-onset", _T / "rb-onset.toml", ()),
    ("test/shapes-2d", _T / "shapes-2d.toml", ()),
    ("test/shapes-nested", _T / "shapes-nested.toml", ()),
    ("test/shear-mode", _T / "shear-mode.toml", ()),
    ("test/slosh-small", _T / "slosh-small.toml", ()),
    ("test/slosh-small-3d", _T / "slosh-small-3d.toml", ()),
    ("test/spill", _T / "spill.toml", ()),
    ("test/stl-body-3d", _T / "stl-body-3d.toml", ()),
    ("test/spill-3d", _T / "spill-3d.toml", ()),
    ("stability/conduction-dt", _S / "conduction-dt.toml", ()),
    ("stability/conductivity-jump", _S / "conductivity-jump.toml", ()),
    ("stability/gamma7-energy", _S / "gamma7-energy.toml", ()),
    ("stability/gamma7-tait", _S / "gamma7-tait.toml", ()),
    ("stability/tension-tank", _S / "tension-tank.toml", ()),
    ("option/shifting", _S / "tension-tank.toml", ("stabilisers.shifting=0.5",)),
    ("option/delta-sph", _S / "tension-tank.toml", ("particles.density=continuity", "stabilisers.delta_sph=0.1")),
    ("option/artificial-viscosity", _B / "lobovsky.toml", ("stabilisers.artificial_viscosity=0.05",)),
    ("option/hydrostatic-reference", _B / "demo.toml", ("physics.hydrostatic_reference=true",)),
    ("option/motion-off", _B / "demo.toml", ("physics.motion=false",)),
    # 3D: the y seam (plates at x = 0 and L, periodic y and z), a symmetry plane, the hydrostatic
    # reference, an initial velocity (constant and per region)
    ("option/periodic-y-z-3d", _T / "poiseuille-3d.toml", CHANNEL_ALONG_Y),
    ("option/symmetry-3d", _T / "poiseuille-3d.toml", ("walls.top.type=symmetry",)),
    ("option/hydrostatic-reference-3d", _T / "hydrostatic-tank-3d.toml", ("physics.hydrostatic_reference=true",)),
    # 3D conducting solid parts in a moving fluid: a warm solid sphere and a solid floor under the tank's fluid
    (
        "option/solid-3d",
        _T / "hydrostatic-tank-3d.toml",
        (
            "physics.conduction=true",
            "material.kappa=0.6",
            'walls.bottom={type="solid", T=80.0, rho0=7800.0, cp=500.0, kappa=50.0}',
            'bodies=[{shape="sphere", center=[0.1, 0.1, 0.05], radius=0.04, type="solid", T=90.0, rho0=2700.0, '
            "cp=900.0, kappa=200.0, q_volume=1e6}]",
        ),
    ),
    (
        "option/initial-velocity-3d",
        _T / "poiseuille-3d.toml",
        (
            "initial.velocity=[1e-5, 0.0, 2e-5]",
            'initial.regions=[{shape="sphere", center=[4e-4, 5e-4, 4e-4], radius=2.5e-4, T=20.0, '
            "velocity=[0.0, 1e-5, 0.0]}]",
        ),
    ),
    ("option/transport-velocity", _T / "rb-onset.toml", ("stabilisers.transport_velocity=true",)),
    (
        "option/transport-velocity-periodic",
        _B / "taylor-green.toml",
        ("stabilisers.shifting=0", "eos.p_background=1000", "stabilisers.transport_velocity=true"),
    ),
    (
        "option/surface-shifting",
        _B / "still-pool.toml",
        (
            "particles.density=summation",
            "stabilisers.delta_sph=0",
            "stabilisers.shifting=0.5",
            "checks.density_band=[0.3,2.0]",  # a summed n is short at the surface
        ),
    ),
    # the stabilisers in 3D: shifting along a 3D free surface, delta-SPH in the closed 3D tank, the
    # transport velocity on a triply periodic shear wave
    (
        "option/surface-shifting-3d",
        _T / "still-pool-3d.toml",
        (
            "particles.density=summation",
            "stabilisers.delta_sph=0",
            "stabilisers.shifting=0.5",
            "checks.density_band=[0.3,2.0]",
        ),
    ),
    (
        "option/delta-sph-3d",
        _T / "hydrostatic-tank-3d.toml",
        ("particles.density=continuity", "stabilisers.delta_sph=0.1"),
    ),
    ("option/transport-velocity-3d", _T / "shear-wave-3d.toml", ("stabilisers.transport_velocity=true",)),
]


def overrides(case):
    _, _, extra = case
    return [STEPS, *extra]


def digest(snapshots_h5) -> str:
    """SHA-256 over every dataset of every Step#K group of an H5Part file, in step order."""
    h = hashlib.sha256()
    with h5py.File(snapshots_h5, "r") as f:
        steps = sorted((k for k in f if k.startswith("Step#")), key=lambda k: int(k[5:]))
        for name in steps:
            g = f[name]
            h.update(name.encode())
            h.update(np.float64(g.attrs["time"]).tobytes())
            h.update(np.int64(g.attrs["step"]).tobytes())
            for ds in sorted(g):
                a = np.ascontiguousarray(g[ds][...])
                h.update(f"{ds}:{a.dtype.str}:{a.shape}".encode())
                h.update(a.tobytes())
    return h.hexdigest()


def run_case(case, comm, out_dir, ranks_grid=None):
    """Run one case into out_dir (all ranks of comm, on the grid of ranks `ranks_grid`: None for the
    default); return its checksum (on every rank)."""
    from psph.scene import load_scene
    from psph.simulation import Simulation

    _, path, _ = case
    sim = Simulation(load_scene(str(path), overrides(case)), comm, out_dir=str(out_dir), ranks_grid=ranks_grid)
    sim.run()
    comm.barrier()
    return digest(Path(out_dir) / "snapshots.h5")


def reference() -> dict:
    return json.loads(REFERENCE.read_text())


def update():
    import tempfile

    from psph.parallel import Comm

    result = {}
    for case in CASES:
        with tempfile.TemporaryDirectory() as d:
            result[case[0]] = run_case(case, Comm(), d)
            print(f"{case[0]}: {result[case[0]]}")
    REFERENCE.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--update"]:
        sys.exit(__doc__)
    update()
