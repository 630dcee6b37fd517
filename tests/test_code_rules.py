"""Rules of the code base that a reader relies on: MPI lives in psph.parallel only."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "psph"


def imported_modules(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_mpi4py_is_imported_only_in_psph_parallel():
    parallel = PACKAGE / "parallel"
    importers = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                       if any(m == "mpi4py" or m.startswith("mpi4py.") for m in imported_modules(p)))
    assert importers, "no module imports mpi4py: the scan is not looking at the package"
    outside = [p for p in importers if not (PACKAGE / p).is_relative_to(parallel)]
    assert outside == [], f"mpi4py imported outside psph/parallel/: {outside}"
