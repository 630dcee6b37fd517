"""The run_scene fixture; everything else is in stability_helpers.py."""

import pytest

from stability_helpers import Run


@pytest.fixture
def run_scene(tmp_path):
    """run_scene(scene, overrides=(), out=True) -> Run; scene is a file in scenes/ or a built-in."""
    counter = iter(range(1000))

    def run(scene, overrides=(), out=True):
        out_dir = tmp_path / f"run{next(counter)}" if out else None
        return Run(scene, overrides, out_dir)

    return run
