"""psph: parallel SPH for heat-driven flow (Peacock & Holmes 2014 and beyond)."""

import hashlib
import os
import pathlib

__version__ = "0.1.0"


def _numba_cache_dir() -> str:
    """Numba's on-disk cache keyed by a hash of all psph sources.

    Numba checks only the timestamp of a cached function's own file, so a kernel that
    calls a changed function in another module would keep running the old code. Keying
    the cache by every source file makes any edit recompile, and an unchanged tree reuse it.
    """
    root = pathlib.Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "psph-numba", digest.hexdigest()[:16])


os.environ.setdefault("NUMBA_CACHE_DIR", _numba_cache_dir())
