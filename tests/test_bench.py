"""Smoke tests of `python -m psph bench` (never of its speed: the machine may be shared)."""
import json
import subprocess
import sys

import pytest

from psph.errors import PsphError
from psph.parallel import Comm
from psph.studies import bench


def test_measure_reports_throughput_pairs_memory_and_stages():
    r = bench.measure(900, 2, Comm.local(), repeat=2)
    assert r["fluid_particles"] == 900 and r["particles"] > 900 and r["steps"] == 2 and r["repeat"] == 2
    assert r["particle_steps_per_second"] > r["fluid_particle_steps_per_second"] > 0
    assert r["pairs_per_step"] > 10 * r["particles"] and r["pairs_per_second_per_core"] > 0
    assert r["min_step_ms"] <= r["median_step_ms"] and r["cpu_ms_per_step"] > 0
    assert r["bytes_per_particle"] > r["increment_bytes_per_particle"]
    assert {"neighbours", "density", "momentum+conduction"} <= set(r["kernels_ms"])


def test_sizes_steps_table_and_targets():
    assert bench.parse_sizes("10000,40000") == [10000, 40000]
    with pytest.raises(PsphError, match="--particles"):
        bench.parse_sizes("10k")
    with pytest.raises(PsphError, match=">= 100"):
        bench.parse_sizes("50")
    assert bench.steps_for(640000, 50, [10000, 640000]) == 5 and bench.steps_for(10000, 50, [10000]) == 50
    runs = [bench.measure(n, 2, Comm.local()) for n in (400, 1600)]
    table = bench.scaling_table(runs, None)
    assert "ns/particle-step" in table and "spread" in table
    checks = bench.targets(runs, None, dict(first_step_seconds=1.0))
    assert any("O(N)" in c for c in checks) and any("cached start" in c for c in checks)


def test_bench_command_with_two_sizes_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "psph", "bench", "--particles", "400,900", "--steps", "2",
                           "--repeat", "1", "--np", "1", "--json", str(out)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "O(N) scaling" in proc.stdout and "issue 6 targets" in proc.stdout
    result = json.loads(out.read_text())
    assert [r["fluid_particles"] for r in result["runs"]] == [400, 900]
    assert result["startup"]["first_step_seconds"] > 0 and result["baseline"]["speedup"] > 1
