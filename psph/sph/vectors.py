"""Small vectors as tuples of 2 or 3 floats, and vectors of particle arrays as tuples of 2 or 3 arrays.

Pair terms and per-particle kernels are written once with these; Numba compiles the 2D or 3D form
from the tuple length. The arithmetic is that of the components written out (a[0] * b[0] + a[1] * b[1]
in 2D), so a 2D result is bit for bit what the hand-written 2D expression gives.
"""

import numpy as np
from numba import njit
from numba.extending import overload

_opts = dict(cache=True, _nrt=False)


def dot(a, b):
    """a . b"""


def add(a, b):
    """a + b, componentwise"""


def sub(a, b):
    """a - b, componentwise"""


def scaled(s, a):
    """s a"""


def zero(a):
    """The zero vector of a's dimension (a: a vector or a tuple of arrays)."""


def at(arrays, i):
    """The vector (arrays[0][i], arrays[1][i][, arrays[2][i]])."""


def put(arrays, i, v):
    """arrays[k][i] = v[k]"""


def add_at(arrays, i, v):
    """arrays[k][i] += v[k]"""


def sub_at(arrays, i, v):
    """arrays[k][i] -= v[k]"""


@overload(dot, jit_options=_opts)
def _dot(a, b):
    if len(a) == 2:
        return lambda a, b: a[0] * b[0] + a[1] * b[1]
    return lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@overload(add, jit_options=_opts)
def _add(a, b):
    if len(a) == 2:
        return lambda a, b: (a[0] + b[0], a[1] + b[1])
    return lambda a, b: (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@overload(sub, jit_options=_opts)
def _sub(a, b):
    if len(a) == 2:
        return lambda a, b: (a[0] - b[0], a[1] - b[1])
    return lambda a, b: (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@overload(scaled, jit_options=_opts)
def _scaled(s, a):
    if len(a) == 2:
        return lambda s, a: (s * a[0], s * a[1])
    return lambda s, a: (s * a[0], s * a[1], s * a[2])


@overload(zero, jit_options=_opts)
def _zero(a):
    if len(a) == 2:
        return lambda a: (0.0, 0.0)
    return lambda a: (0.0, 0.0, 0.0)


@overload(at, jit_options=_opts)
def _at(arrays, i):
    if len(arrays) == 2:
        return lambda arrays, i: (arrays[0][i], arrays[1][i])
    return lambda arrays, i: (arrays[0][i], arrays[1][i], arrays[2][i])


@overload(put, jit_options=_opts)
def _put(arrays, i, v):
    def put2(arrays, i, v):
        arrays[0][i] = v[0]
        arrays[1][i] = v[1]

    def put3(arrays, i, v):
        arrays[0][i] = v[0]
        arrays[1][i] = v[1]
        arrays[2][i] = v[2]

    return put2 if len(arrays) == 2 else put3


@overload(add_at, jit_options=_opts)
def _add_at(arrays, i, v):
    def add2(arrays, i, v):
        arrays[0][i] += v[0]
        arrays[1][i] += v[1]

    def add3(arrays, i, v):
        arrays[0][i] += v[0]
        arrays[1][i] += v[1]
        arrays[2][i] += v[2]

    return add2 if len(arrays) == 2 else add3


@overload(sub_at, jit_options=_opts)
def _sub_at(arrays, i, v):
    def sub2(arrays, i, v):
        arrays[0][i] -= v[0]
        arrays[1][i] -= v[1]

    def sub3(arrays, i, v):
        arrays[0][i] -= v[0]
        arrays[1][i] -= v[1]
        arrays[2][i] -= v[2]

    return sub2 if len(arrays) == 2 else sub3


@njit(cache=True)
def norm2(a):
    return dot(a, a)


def divided(a, s):
    """a / s, componentwise (a division per component, not a multiplication by 1/s)"""


@overload(divided, jit_options=_opts)
def _divided(a, s):
    if len(a) == 2:
        return lambda a, s: (a[0] / s, a[1] / s)
    return lambda a, s: (a[0] / s, a[1] / s, a[2] / s)


def finite(a):
    """Every component finite."""


def inside(lower, upper, a):
    """lower[k] <= a[k] <= upper[k] for every component."""


@overload(finite, jit_options=_opts)
def _finite(a):
    if len(a) == 2:
        return lambda a: np.isfinite(a[0]) and np.isfinite(a[1])
    return lambda a: np.isfinite(a[0]) and np.isfinite(a[1]) and np.isfinite(a[2])


@overload(inside, jit_options=_opts)
def _inside(lower, upper, a):
    if len(a) == 2:
        return lambda lower, upper, a: not (a[0] < lower[0] or a[0] > upper[0] or a[1] < lower[1] or a[1] > upper[1])
    return lambda lower, upper, a: (
        not (
            a[0] < lower[0]
            or a[0] > upper[0]
            or a[1] < lower[1]
            or a[1] > upper[1]
            or a[2] < lower[2]
            or a[2] > upper[2]
        )
    )


# Kernels that take vectors of particle arrays are compiled without reference counting, like the pair
# loops (psph.sph.pairs): reading an array out of a tuple inside a loop is otherwise an atomic incref and
# decref per read that LLVM cannot hoist. They only borrow their caller's arrays and never allocate.
vector_kernel = njit(cache=True, _nrt=False)
