"""Everything MPI: the communicator wrapper, strip decomposition, halo exchange, migration
and load balance. This is the only package that imports mpi4py; with one rank every
operation here degenerates to a no-op and the same solver runs serially."""

from psph.parallel.comm import Comm, mpi_versions
from psph.parallel.domain import Domain

__all__ = ["Comm", "Domain", "mpi_versions"]
