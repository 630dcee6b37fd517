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
    importers = sorted(
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if any(m == "mpi4py" or m.startswith("mpi4py.") for m in imported_modules(p))
    )
    assert importers, "no module imports mpi4py: the scan is not looking at the package"
    outside = [p for p in importers if not (PACKAGE / p).is_relative_to(parallel)]
    assert outside == [], f"mpi4py imported outside psph/parallel/: {outside}"


def test_kernels_unpack_their_fields_in_the_declared_order():
    """A kernel's tuple of particle arrays is unpacked in the order its Fields declaration gives
    (the stage builds the tuple from the declaration): a kernel edited without its declaration fails."""
    import inspect
    import textwrap

    from psph.physics import boundaries, conduction, density, integrate, momentum, rates, stabilisers

    kernels = {
        integrate.check_state: integrate.CHECKED,
        density.number_density: density.SUMMATION,
        density.number_density_rate: density.CONTINUITY,
        boundaries.wall_pressure: boundaries.WALL_CONDITION,
        stabilisers.shift_positions: stabilisers.SHIFTING,
    }
    for kernel, declared in kernels.items():
        tree = ast.parse(textwrap.dedent(inspect.getsource(kernel.py_func)))
        unpacked = [
            tuple(e.id for e in node.targets[0].elts)
            for node in ast.walk(tree)
            if isinstance(node, ast.Assign) and isinstance(node.value, ast.Name) and node.value.id == "fields"
        ]
        assert unpacked == [declared.order], kernel.__name__
    # a pair term's hooks unpack its arrays, data[0], whole and in the declared order
    for term in rates.TERMS.values():
        for hook in (term.prepare, term.complete, *term.hooks.values()):
            tree = ast.parse(textwrap.dedent(inspect.getsource(hook.py_func)))
            reads = [
                node for node in ast.walk(tree) if isinstance(node, ast.Subscript) and ast.unparse(node) == "data[0]"
            ]
            unpacks = [
                tuple(e.id for e in node.targets[0].elts)
                for node in ast.walk(tree)
                if isinstance(node, ast.Assign) and ast.unparse(node.value) == "data[0]"
            ]
            assert unpacks == [term.fields.order] * len(reads), (term.name, hook.__name__)
    assert momentum.TERM.fields.halo and conduction.TERM.fields.halo
