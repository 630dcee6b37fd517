"""Smoothing kernels W(r, h) and their gradient factor F(r) = (1/r) dW/dr.

The gradient of W_ij with respect to r_i is r_ij * F(r_ij), so pair loops never divide
by r (F is finite at r -> 0 for both kernels). Both kernels have compact support 2h.
Normalisation and the lattice calibrations depend on the dimension, which is a parameter here.
"""

import functools
import itertools
import math

import numpy as np
from numba import njit

CUBIC = 0
WENDLAND = 1
KERNELS = {"cubic": CUBIC, "wendland": WENDLAND}
SUPPORT = 2.0  # support radius in units of h, for every kernel here


def normalisation(kernel: int, dim: int, h: float) -> float:
    """sigma such that W integrates to one in `dim` dimensions."""
    if kernel == CUBIC:
        return {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}[dim] / h**dim
    if kernel == WENDLAND:
        if dim == 1:
            raise ValueError("Wendland C2 is defined here for 2D and 3D only")
        return {2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}[dim] / h**dim
    raise ValueError(f"unknown kernel id {kernel}")


@njit(cache=True)
def kernel_w(kernel, q, sigma):
    """W at q = r/h (sigma includes 1/h^dim)."""
    if q >= 2.0:
        return 0.0
    if kernel == CUBIC:
        if q < 1.0:
            return sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
        t = 2.0 - q
        return sigma * 0.25 * t * t * t
    t = 1.0 - 0.5 * q
    t2 = t * t
    return sigma * t2 * t2 * (2.0 * q + 1.0)


@njit(cache=True)
def kernel_f(kernel, q, sigma, h):
    """F = (1/r) dW/dr at q = r/h; negative inside the support."""
    if q >= 2.0:
        return 0.0
    inv_h2 = 1.0 / (h * h)
    if kernel == CUBIC:
        if q < 1.0:
            return sigma * inv_h2 * (-3.0 + 2.25 * q)
        t = 2.0 - q
        return -sigma * inv_h2 * 0.75 * t * t / q
    t = 1.0 - 0.5 * q
    return -5.0 * sigma * inv_h2 * t * t * t


def lattice_number_density(kernel: int, h_over_dx: float, dim: int = 2) -> float:
    """n0 = sum_j W(r_ij) over an infinite square lattice of spacing dx = 1.

    Particle mass is rho0 / n0, so a particle inside a perfect lattice has rho = rho0 exactly.
    """
    h = h_over_dx
    reach = int(math.ceil(SUPPORT * h)) + 1
    axis = np.arange(-reach, reach + 1, dtype=np.float64)
    grids = np.meshgrid(*([axis] * dim), indexing="ij")
    r = np.sqrt(sum(g * g for g in grids)).ravel()
    sigma = normalisation(kernel, dim, h)
    return float(sum(kernel_w(kernel, ri / h, sigma) for ri in np.sort(r)))


def lattice_laplacian_ratio(kernel: int, h_over_dx: float, eta2_over_h2: float, dim: int = 2) -> float:
    """What the SPH (Brookshaw) Laplacian 2 sum_j V_j (f_i - f_j) r_ij.grad W_ij / (r^2 + eta^2)
    returns for f = x^2 (exact value 2) on a perfect square (cubic, dim = 3) lattice, divided by 2.

    The truncated kernel sum makes the operator a few per cent weak for some kernels (Wendland C2
    at h/dx = 1.3: 0.953); conduction divides by this ratio so the lattice diffuses at the true rate,
    just as the particle mass is calibrated by the lattice number density.
    """
    h = h_over_dx
    reach = int(math.ceil(SUPPORT * h)) + 1
    sigma = normalisation(kernel, dim, h)
    total = 0.0
    for offset in itertools.product(range(-reach, reach + 1), repeat=dim):
        i = offset[0]
        r2 = float(sum(c * c for c in offset))
        if r2 == 0.0:
            continue
        F = kernel_f(kernel, math.sqrt(r2) / h, sigma, h)
        total += -(i * i) * r2 * F / (r2 + eta2_over_h2 * h * h)
    return total / lattice_number_density(kernel, h_over_dx, dim)


SLAB_ROWS = 16  # lattice rows between the two boundaries of the stability model (16 and 40 agree to 4 digits)
BRILLOUIN_POINTS = 129  # kx samples over [0, pi]


@functools.lru_cache(maxsize=None)
def lattice_diffusion_limit(
    kernel: int, h_over_dx: float, eta2_over_h2: float, boundary_weight: float = 1.0, dim: int = 2
) -> float:
    """Largest constant C of a diffusion time step dt = C h^2 / D (eq. 4 with D = kappa / (rho cp); the
    viscous limit of eq. 3 with D = nu) for which forward Euler on the calibrated lattice Laplacian
    (the operator of lattice_laplacian_ratio, divided by that ratio) is stable: dt lambda_max <= 2.

    The operator is that of a perfect square lattice, periodic along x (a Fourier mode exp(i kx x),
    kx over the Brillouin zone) between two boundaries SLAB_ROWS rows apart, whose particles hold
    their value and couple with boundary_weight times a material pair's weight: 1 is a boundary
    like the material itself (lambda_max is then that of the infinite lattice: the largest of the
    symbol sum_j |F_ij| r_ij^2 / (r_ij^2 + eta^2) (1 - cos(k.r_ij)) over the Brillouin zone), 2 a
    perfect reservoir (pair conductivity 4 kappa, twice the harmonic mean of two equal kappa) or a
    no-slip wall (mirrored velocity). Cubic at h/dx = 1.3: 0.353 in the bulk (as the eigenvalues of
    a whole scene's conduction matrix give), 0.289 beside a reservoir; Wendland at 2.5: 0.296, 0.220.
    In 3D (dim = 3) the slab is periodic along x and z, with a wave vector (kx, kz) over the zone.
    """
    h = h_over_dx
    reach = int(math.ceil(SUPPORT * h)) + 1
    sigma = normalisation(kernel, dim, h)
    if dim == 2:
        kx = np.linspace(0.0, math.pi, BRILLOUIN_POINTS)
        phase = lambda offset: kx * offset[0]  # noqa: E731
    else:
        kx, kz = (k.ravel() for k in np.meshgrid(*[np.linspace(0.0, math.pi, BRILLOUIN_POINTS // 4 + 1)] * 2))
        phase = lambda offset: kx * offset[0] + kz * offset[2]  # noqa: E731
    rows = SLAB_ROWS
    coupling = {}  # row offset dj -> sum_i w_ij exp(i k.r_ij), per wave vector
    reach_weight = {}  # row offset dj -> sum_i w_ij
    for offset in itertools.product(range(-reach, reach + 1), repeat=dim):
        j = offset[1]
        r2 = float(sum(c * c for c in offset))
        F = kernel_f(kernel, math.sqrt(r2) / h, sigma, h) if r2 > 0 else 0.0
        if F == 0.0:
            continue
        w = -F * r2 / (r2 + eta2_over_h2 * h * h)
        coupling[j] = coupling.get(j, 0.0) + w * np.exp(1j * phase(offset))
        reach_weight[j] = reach_weight.get(j, 0.0) + w
    total = sum(reach_weight.values())
    A = np.zeros((len(kx), rows, rows), dtype=np.complex128)
    for a in range(rows):
        diagonal = total
        for j, g in coupling.items():
            if 0 <= a + j < rows:
                A[:, a, a + j] -= g
            else:
                diagonal += (boundary_weight - 1.0) * reach_weight[j]
        A[:, a, a] += diagonal
    lam = float(np.linalg.eigvalsh(A).max())
    ratio = lattice_laplacian_ratio(kernel, h_over_dx, eta2_over_h2, dim)
    return lattice_number_density(kernel, h_over_dx, dim) * ratio / (h * h * lam)
