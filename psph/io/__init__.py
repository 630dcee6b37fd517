"""Output: snapshots (HDF5, H5Part layout), XDMF index, diagnostics CSV, PNG plots.

Plotting pulls in matplotlib, so ``plot_snapshot``/``plot_grid`` load on first use.
"""

from psph.io.diagnostics import DiagnosticsCSV, read_diagnostics
from psph.io.snapshots import SerialComm, SnapshotWriter, list_steps, read_snapshot
from psph.io.xdmf import write_xdmf

__all__ = [
    "DiagnosticsCSV",
    "SerialComm",
    "SnapshotWriter",
    "list_steps",
    "plot_grid",
    "plot_snapshot",
    "read_diagnostics",
    "read_snapshot",
    "write_xdmf",
]


def __getattr__(name):
    if name in ("plot_snapshot", "plot_grid"):
        from psph.io import plots

        return getattr(plots, name)
    raise AttributeError(f"module 'psph.io' has no attribute {name!r}")
