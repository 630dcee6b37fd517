"""The smoothing kernels themselves (psph.sph.kernels): W integrates to one and F is (1/r) dW/dr.

Neither error would show in the Laplacians, which are divided by their lattice value computed with
the same F, nor in the density, whose particle mass is calibrated by the lattice sum of the same W:
only the pressure gradient would be wrong, by a few per cent."""

import math

import numpy as np
import pytest

from psph.sph.kernels import KERNELS, SUPPORT, kernel_f, kernel_w, normalisation


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_kernel_integrates_to_one_in_2d(name):
    kernel, h = KERNELS[name], 0.7
    sigma = normalisation(kernel, 2, h)
    r = np.linspace(0.0, SUPPORT * h, 20001)
    w = np.array([kernel_w(kernel, ri / h, sigma) for ri in r])
    integral = np.trapezoid(2.0 * math.pi * r * w, r)
    assert integral == pytest.approx(1.0, abs=1e-7)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_gradient_factor_is_the_derivative_of_w_over_r(name):
    """F(q) = (1/r) dW/dr against a central difference of W, through both pieces of the cubic."""
    kernel, h = KERNELS[name], 0.7
    sigma = normalisation(kernel, 2, h)
    eps = 1e-6 * h
    for q in (0.05, 0.3, 0.7, 0.99, 1.01, 1.4, 1.9):
        r = q * h
        dw_dr = (kernel_w(kernel, (r + eps) / h, sigma) - kernel_w(kernel, (r - eps) / h, sigma)) / (2 * eps)
        assert kernel_f(kernel, q, sigma, h) == pytest.approx(dw_dr / r, rel=1e-6), q
    assert kernel_f(kernel, SUPPORT, sigma, h) == 0.0 and kernel_w(kernel, SUPPORT, sigma) == 0.0
