"""2-rank tests of the [stabilisers]: particle shifting and continuity + delta-SPH give the same
bits on 1 and 2 ranks (gather sums in the global neighbour order; their halo reads declared).
The sloshing box sends ~100 particles across the strip edge in 400 steps, so the integrated n
of continuity density travels with them and the shifted positions rebuild the halo.

Run: mpiexec -n 2 python -m pytest -q --with-mpi tests/mpi
"""

from pathlib import Path

import pytest

from test_parallel import one_vs_two_ranks, owned_counts, rank_dir, shared_dir  # noqa: F401 (fixtures)

# closed box, fluid sloshing across the strip edge (tests/scenes/slosh-small.toml)
SLOSH = str(Path(__file__).resolve().parents[1] / "scenes" / "slosh-small.toml")
STEPS = ["time.max_steps=400", "time.output_interval=0.25"]


@pytest.mark.mpi(min_size=2)
@pytest.mark.parametrize(
    "overrides, stage",
    [
        (["stabilisers.shifting=0.5"], "shifting"),
        (['particles.density="continuity"', "stabilisers.delta_sph=0.1"], "continuity+delta_sph"),
    ],
    ids=["shifting", "delta-sph"],
)
def test_stabilised_slosh_bitwise_equal_on_one_and_two_ranks(overrides, stage, shared_dir, rank_dir):
    ref, par, diffs = one_vs_two_ranks((SLOSH, STEPS + overrides), shared_dir, rank_dir)
    counts = owned_counts(par)
    migrated = par.comm.sum_int(par.domain.migrated)
    assert stage in par.pipeline.names() and stage in ref.pipeline.names()
    assert ref.steps_run == par.steps_run == 400
    assert not diffs, "\n".join(diffs[:10])
    assert counts.min() > 0 and migrated > 50, f"too little migration to test it: {migrated}"
