"""THE neighbour walk: every pair pass of psph is one of the two loops below, given its pair terms.

Both walk the cell list of psph.sph.neighbours in its fixed (column, row, id) order, so a particle's
terms arrive in an order that depends only on the global grid and the particle ids: the same bits on
any number of ranks. The owned/halo rules are written here once:

each_pair_once   every unordered pair inside the support is visited once (pairs that need an owned
                 particle: i runs over the left halo and the owned range, j over the upper segments of
                 psph.sph.neighbours.upper_segments); the pair's contribution c goes to i if i is owned
                 and `active`, and to j if j is owned and active. For antisymmetric terms (momentum,
                 conduction) add_j subtracts c, for symmetric ones (W_ij) it adds it.
gather           each owned `active` particle sums over all its neighbours j != i that it `accepts`;
                 `skip` runs on the owned particles that are not active; the loop returns the
                 `reduce` of what `finish` returns (a largest shift, a pair count).

Across a periodic y seam (psph.sph.neighbours.wrapped_row) both loops also walk the row on the other
side of the seam, with r_i shifted by one period (SHIFTED), so d is the displacement to the image of j:
the same rules, each pair still once. Without a periodic y those segments are empty.

A pass is made from njit hook functions (the term's pair function and its per-particle set-up and
finish) by pair_loop, which compiles a copy of the loop with the hooks in its globals
(psph.jit.specialise): Numba inlines them as it would in a hand-written loop. Each copy is compiled
once per combination and cached on disk like every other kernel.

Dimension is a parameter: the loops see positions as a tuple of coordinate arrays and a pair as a
displacement tuple d with r2 = |d|^2 (point/displacement below), and a neighbourhood of cells
(the segments of psph.sph.neighbours). 2D is what the cell list provides today; 3D needs the third
component here and the 3D cell neighbourhood, not new loops.
"""

from dataclasses import dataclass
from typing import Callable

from numba import njit

from psph.jit import specialise
from psph.physics.fields import Fields
from psph.sph.neighbours import neighbour_segment, upper_segments, upper_wrapped_segments, wrapped_segment

SUPPORT2 = 3  # index of support^2 in the kernel parameters kp = (kernel, h, sigma, support2)

# Hooks and loops are compiled without reference counting: the hooks read their arrays out of the
# `data` tuple once per pair, and with counting every read is an atomic increment and decrement
# that LLVM cannot hoist out of the pair loop (measured: 7x slower). They only borrow the arrays of
# their caller and never allocate, which is what makes this safe.
pair_term = njit(cache=True, _nrt=False)


# --------------------------------------------------------------------------- geometry of one dimension
@pair_term
def point2(pos, i):
    return pos[0][i], pos[1][i]


@pair_term
def displacement2(ri, pos, j):
    """d = r_i - r_j and |d|^2."""
    dx = ri[0] - pos[0][j]
    dy = ri[1] - pos[1][j]
    return (dx, dy), dx * dx + dy * dy


@pair_term
def shifted_y2(ri, shift):
    """r_i moved by `shift` along y: where r_j's image across a periodic y seam sees it."""
    return ri[0], ri[1] + shift


GEOMETRY = {
    2: dict(
        POINT=point2,
        DISPLACEMENT=displacement2,
        SHIFTED=shifted_y2,
        UPPER=upper_segments,
        UPPER_WRAPPED=upper_wrapped_segments,
        SEGMENT=neighbour_segment,
        WRAPPED=wrapped_segment,
        SEGMENTS=3,
    )
}


@pair_term
def with_inverse_h(kp):
    """The hooks' kernel parameters: kp = (kernel, h, sigma, support2) and 1/h, divided once per pass."""
    return kp[0], kp[1], kp[2], kp[3], 1.0 / kp[1]


# --------------------------------------------------------------------------- default hooks
@pair_term
def always(i, data):
    return True


@pair_term
def nothing(i, data):
    pass


@pair_term
def no_load(i, data):
    return 0.0


@pair_term
def zero():
    return 0.0


@pair_term
def start_at_zero(i, owned, kp, data):
    return 0.0


@pair_term
def total_of(total, value):
    return total + value


@pair_term
def largest_of(total, value):
    return value if value > total else total


# --------------------------------------------------------------------------- the two loops
def each_pair_once(i0, i1, nb, kernel_params, pos, data):
    kp = with_inverse_h(kernel_params)
    support2 = kp[SUPPORT2]
    for i in range(0, i1):
        b1, a2, b2 = UPPER(nb, i)  # noqa: F821 (hooks: globals of each specialised copy)
        w1, wb1, wa2, wb2, shift = UPPER_WRAPPED(nb, i)  # noqa: F821 (empty without a periodic y)
        owned = i >= i0
        active_i = owned and ACTIVE(i, data)  # noqa: F821
        ri = POINT(pos, i)  # noqa: F821
        ri_wrapped = SHIFTED(ri, shift)  # noqa: F821
        li = LOAD(i, data)  # noqa: F821
        acc = START(i, owned, kp, data)  # noqa: F821
        for s in range(4):
            # own column, next column, then the same two across the periodic y seam
            if s == 0 or s == 2:
                if not owned:  # a pair of two halo particles
                    continue
                a, b, rs = (i + 1, b1, ri) if s == 0 else (w1, wb1, ri_wrapped)
            else:
                a, b, rs = (a2, b2, ri) if s == 1 else (wa2, wb2, ri_wrapped)
            for j in range(a, b):
                active_j = j < i1 and ACTIVE(j, data)  # noqa: F821
                if not (active_i or active_j):
                    continue
                d, r2 = DISPLACEMENT(rs, pos, j)  # noqa: F821
                if not r2 < support2:
                    continue
                c = PAIR(li, j, d, r2, kp, data)  # noqa: F821
                if active_i:
                    acc = ADD_I(acc, c)  # noqa: F821
                if active_j:
                    ADD_J(j, c, data)  # noqa: F821
        if owned:
            FINISH(i, acc, data)  # noqa: F821


def gather(i0, i1, nb, kernel_params, pos, data):
    kp = with_inverse_h(kernel_params)
    support2 = kp[SUPPORT2]
    total = INITIAL()  # noqa: F821
    for i in range(i0, i1):
        if not ACTIVE(i, data):  # noqa: F821
            SKIP(i, data)  # noqa: F821
            continue
        ri = POINT(pos, i)  # noqa: F821
        li = LOAD(i, data)  # noqa: F821
        acc = START(i, True, kp, data)  # noqa: F821
        for s in range(2 * SEGMENTS):  # noqa: F821 (then the rows across a periodic y seam, if any)
            if s < SEGMENTS:  # noqa: F821
                a, b = SEGMENT(nb, i, s)  # noqa: F821
                rs = ri
            else:
                a, b, shift = WRAPPED(nb, i, s - SEGMENTS)  # noqa: F821
                rs = SHIFTED(ri, shift)  # noqa: F821
            for j in range(a, b):
                if j == i or not ACCEPTS(j, data):  # noqa: F821
                    continue
                d, r2 = DISPLACEMENT(rs, pos, j)  # noqa: F821
                if not r2 < support2:
                    continue
                acc = PAIR(acc, li, j, d, r2, kp, data)  # noqa: F821
        total = REDUCE(total, FINISH(i, acc, data))  # noqa: F821
    return total


LOOPS = {
    "each_pair_once": (each_pair_once, dict(ACTIVE=always, LOAD=no_load)),
    "gather": (
        gather,
        dict(
            ACTIVE=always,
            ACCEPTS=always,
            SKIP=nothing,
            LOAD=no_load,
            START=start_at_zero,
            INITIAL=zero,
            REDUCE=total_of,
        ),
    ),
}
_built = {}


def pair_loop(loop: str, name: str, module_file: str, dim: int = 2, **hooks):
    """The jitted `loop` ("each_pair_once" or "gather") applying the given hooks, for `dim` dimensions.

    Hooks of each_pair_once: START(i, owned, kp, data) -> acc, PAIR(li, j, d, r2, kp, data) -> c,
    ADD_I(acc, c) -> acc, ADD_J(j, c, data), FINISH(i, acc, data); optional ACTIVE(i, data) -> bool,
    LOAD(i, data) -> li (per-particle values read once, not once per pair).
    Hooks of gather: PAIR(acc, li, j, d, r2, kp, data) -> acc, FINISH(i, acc, data) -> value; optional
    START (default: acc = 0.0), ACTIVE, ACCEPTS(j, data) -> bool, SKIP(i, data), LOAD, INITIAL() and
    REDUCE(total, value).
    name: unique per combination (the cache entry); module_file: the file defining the hooks (__file__).
    Call the result as loop(i0, i1, nb, kp, pos, data), pos a tuple of coordinate arrays; the hooks get
    kp with 1/h appended: (kernel, h, sigma, support2, inv_h).
    """
    key = (loop, name, dim)
    if key in _built:
        return _built[key]
    if dim not in GEOMETRY:
        raise NotImplementedError(f"pair loops in {dim} dimensions need the {dim}D cell neighbourhood")
    template, defaults = LOOPS[loop]
    _built[key] = specialise(
        template, f"{loop}__{name}__{dim}d", module_file, {**GEOMETRY[dim], **defaults, **hooks}, _nrt=False
    )
    return _built[key]


# --------------------------------------------------------------------------- pairs counted (the bench's figure)
@pair_term
def _count_pair(acc, li, j, d, r2, kp, data):
    return acc + 1.0


@pair_term
def _count_finish(i, acc, data):
    return acc


_count = pair_loop("gather", "count_pairs", __file__, PAIR=_count_pair, FINISH=_count_finish)


def count_pairs(nb, i0, i1, pos, kp) -> int:
    """Pairs (i, j != i) within the kernel support, i in [i0, i1): the pair interactions a pass evaluates."""
    return int(_count(i0, i1, nb, kp, pos, ()))


# --------------------------------------------------------------------------- pair terms of a composed pass
@dataclass(frozen=True)
class PairTerm:
    """One antisymmetric pair term of a composed each-pair-once pass (psph.physics.rates): its
    particle arrays, what it writes and reads of the halo (`fields`), and its hooks:

      LOAD(i, data) -> li             per-particle values of i, read once
      PAIR(F, d, r2, li, j, data) -> c   the term of j on i (F = (1/r) dW/dr of the pair)
      ZERO() -> acc, ADD(acc, c) -> acc  the sum over i's pairs
      SUBTRACT_J(j, c, data)          -c to j (the term is antisymmetric)
      FINISH(i, acc, data)            the sum to i
    with data = (fields.arrays(P), scratch arrays, constants(state, physics)); prepare(i0, i1, data)
    and complete(i0, i1, data) (njit) run before and after the pass (zero the owned rates, per-particle
    inputs; divide by the mass, add body forces or calibrations).
    """

    name: str
    fields: Fields
    hooks: dict
    prepare: Callable
    complete: Callable
    constants: Callable  # (state, physics) -> tuple of numbers
    scratch: int = 0  # per-particle work arrays it needs (halo included)
    module_file: str = ""

    HOOKS = ("LOAD", "PAIR", "ZERO", "ADD", "SUBTRACT_J", "FINISH")

    @classmethod
    def of_module(cls, name: str, fields: Fields, namespace: dict, scratch: int = 0):
        """The term a module defines by its functions _load, _pair, _zero, _add, _subtract_j, _finish,
        _prepare, _complete and _constants (pass its globals())."""
        hooks = {hook: namespace["_" + hook.lower()] for hook in cls.HOOKS}
        parts = (namespace["_prepare"], namespace["_complete"], namespace["_constants"])
        return cls(name, fields, hooks, *parts, scratch=scratch, module_file=namespace["__file__"])
