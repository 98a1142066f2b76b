"""Kernels: normalised in 1, 2 and 3 D, gradients consistent, compact support."""

import numpy as np
import pytest
from scipy import integrate

from sphastro.core import kernels

NAMES = list(kernels.KERNEL_IDS)


def _norm_integral(name, dim, h=0.7):
    kid = kernels.KERNEL_IDS[name]
    support = kernels.KERNEL_SUPPORT[kid] * h

    def w(r):
        return kernels.evaluate(name, np.array([r]), h, dim)[0][0]

    # Split at the knots (multiples of h) where the piecewise polynomials change form.
    knots = [k * h for k in range(int(kernels.KERNEL_SUPPORT[kid]) + 1)]
    shell = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r**2}[dim]
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        total += integrate.quad(lambda r: w(r) * shell(r), a, min(b, support), epsabs=1e-13,
                                epsrel=1e-13)[0]  # fmt: skip
    return total


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_kernel_integrates_to_one(name, dim):
    # Quadrature of a piecewise polynomial is exact to ~1e-12; 1e-6 is the bound.
    assert abs(_norm_integral(name, dim) - 1.0) < 1e-6


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_gradients_match_finite_differences(name, dim):
    h = 0.9
    kid = kernels.KERNEL_IDS[name]
    r = np.linspace(0.01, kernels.KERNEL_SUPPORT[kid] * h * 0.999, 97)
    _, dwdr, dwdh = kernels.evaluate(name, r, h, dim)
    eps = 1e-6
    fd_r = kernels.evaluate(name, r + eps, h, dim)[0] - kernels.evaluate(name, r - eps, h, dim)[0]
    fd_h = kernels.evaluate(name, r, h + eps, dim)[0] - kernels.evaluate(name, r, h - eps, dim)[0]
    scale = np.max(np.abs(dwdr))
    # Central differences with step 1e-6 are accurate to ~1e-10 relative for these smooth
    # polynomials (truncation eps^2 W''' ~ 1e-12, round-off 1e-16/eps ~ 1e-10).
    np.testing.assert_allclose(fd_r / (2 * eps), dwdr, atol=1e-7 * scale)
    np.testing.assert_allclose(fd_h / (2 * eps), dwdh, atol=1e-7 * np.max(np.abs(dwdh)))


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_compact_support_and_positivity(name, dim):
    h = 1.3
    kid = kernels.KERNEL_IDS[name]
    edge = kernels.KERNEL_SUPPORT[kid] * h
    outside = np.array([edge, edge * 1.0001, 2 * edge, 10 * edge])
    w, dwdr, dwdh = kernels.evaluate(name, outside, h, dim)
    assert np.all(w == 0) and np.all(dwdr == 0) and np.all(dwdh == 0)
    inside = np.linspace(0, edge * 0.999, 200)
    w, dwdr, _ = kernels.evaluate(name, inside, h, dim)
    assert np.all(w > 0)
    assert np.all(dwdr[1:] < 0)  # monotonically decreasing away from the centre
    assert np.all(np.diff(w) < 0)
    # The kernel goes to zero continuously at the edge.
    assert w[-1] < 1e-6 * w[0]


def test_unknown_kernel_is_named_in_the_error():
    with pytest.raises(ValueError, match="kernel: unknown kernel 'gaussian'"):
        kernels.evaluate("gaussian", [0.1], 1.0, 3)
    with pytest.raises(ValueError, match="dim"):
        kernels.evaluate("cubic", [0.1], 1.0, 4)
