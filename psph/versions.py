"""The software stack a run ran on, recorded in run.json (``versions``) and as root attributes
``<name>_version`` of snapshots.h5, so a result can be traced to the builds that produced it
(README, "Reproducible installs")."""

import platform


def software_versions() -> dict:
    """Python, numpy, Numba, mpi4py, the MPI library, h5py and HDF5 of this process."""
    import h5py
    import numba
    import numpy

    from psph.parallel import mpi_versions  # the only package that may import mpi4py

    return dict(
        python=platform.python_version(),
        numpy=numpy.__version__,
        numba=numba.__version__,
        **mpi_versions(),
        h5py=h5py.version.version,
        hdf5=h5py.version.hdf5_version,
    )
