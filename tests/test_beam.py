"""Beam theory against closed forms and published roots."""

import math

import numpy as np
import pytest
from scipy import integrate

from mjflex import beam

L = 10.0


def _sigma(bl: float) -> float:
    return (math.sin(bl) + math.sinh(bl)) / (math.cos(bl) + math.cosh(bl))


def test_cantilever_roots_match_published_values():
    # Blevins Table 8-1 / any vibration text: 1.87510, 4.69409, 7.85476 (5 decimals given).
    roots = beam.beta_l_roots(3)
    np.testing.assert_allclose(roots, [1.875104, 4.694091, 7.854757], atol=1e-6)


@pytest.mark.parametrize(("payload", "omega"), [(0.0, 51.40), (400.0, 24.23), (600.0, 20.54)],
                         ids=["mp0", "mp400", "mp600"])
def test_tip_mass_frequency_matches_reference(payload, omega):
    # ERRATA reference numbers, printed to 4 significant figures -> rel 2e-4.
    assert beam.exact_frequency(L, 468.0, 1e8, payload) == pytest.approx(omega, rel=2e-4)


def test_tip_mass_lowers_every_root_monotonically():
    r0, r1, r2 = (beam.beta_l_roots(3, mu) for mu in (0.0, 0.5, 2.0))
    assert np.all(r1 < r0) and np.all(r2 < r1)


def test_mode_integrals_match_closed_forms_mode1():
    # Printed normalisation = standard shape (tip 2, ∫φ² = l) times σ; closed forms of the
    # standard clamped-free shape: A = l, B = 2l²/(βl)², C = 2, D = β⁴ l, ∫φ = 2 l /((βl) σ).
    bl = beam.beta_l_roots(1)[0]
    s = _sigma(bl)
    mi = beam.mode_integrals(L)
    assert s == pytest.approx(1.3622, abs=1e-4)  # ERRATA: "times ≈ 1.362"
    assert mi.A == pytest.approx(s**2 * L, rel=1e-10)
    assert mi.B == pytest.approx(s * 2 * L**2 / bl**2, rel=1e-10)
    assert mi.C == pytest.approx(2 * s, rel=1e-10)
    assert mi.D == pytest.approx(s**2 * (bl / L) ** 4 * L, rel=1e-10)
    assert mi.E == pytest.approx(2 * L / bl, rel=1e-10)
    assert mi.C == pytest.approx(2.724, abs=1e-3) and mi.A == pytest.approx(18.55, abs=0.01)


@pytest.mark.parametrize("mode", [2, 3])
def test_higher_mode_integrals_and_orthogonality(mode):
    bl = beam.beta_l_roots(mode)[mode - 1]
    s = _sigma(bl)
    mi = beam.mode_integrals(L, mode)
    assert mi.A == pytest.approx(s**2 * L, rel=1e-8)
    assert mi.D == pytest.approx(s**2 * (bl / L) ** 4 * L, rel=1e-8)
    assert abs(mi.C) == pytest.approx(2 * abs(s), rel=1e-8)
    # Orthogonality of distinct eigenfunctions, relative to the norms.
    cross = integrate.quad(lambda x: float(beam.mode_shape(x, L, 1) * beam.mode_shape(x, L, mode)),
                           0, L, epsrel=1e-12)[0]
    assert abs(cross) < 1e-8 * math.sqrt(mi.A * beam.mode_integrals(L, 1).A)


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_mode_shape_satisfies_clamped_free_boundary_conditions(mode):
    scale = float(np.max(np.abs(beam.mode_shape(np.linspace(0, L, 201), L, mode))))
    beta = beam.beta_l_roots(mode)[mode - 1] / L
    assert abs(beam.mode_shape(0.0, L, mode)) < 1e-12 * scale
    assert abs(beam.mode_shape_d1(0.0, L, mode)) < 1e-12 * scale * beta
    assert abs(beam.mode_shape_d2(L, L, mode)) < 1e-9 * scale * beta**2
    # zero shear at the free end: φ''' by central difference of φ'' (h = 1e-4 l)
    h = 1e-4 * L
    d3 = (beam.mode_shape_d2(L, L, mode) - beam.mode_shape_d2(L - h, L, mode)) / h
    assert abs(d3) < 1e-3 * scale * beta**3


def test_derivatives_match_finite_differences():
    x = np.linspace(0.5, 9.5, 19)
    h = 1e-5
    fd1 = (beam.mode_shape(x + h, L) - beam.mode_shape(x - h, L)) / (2 * h)
    fd2 = (beam.mode_shape_d1(x + h, L) - beam.mode_shape_d1(x - h, L)) / (2 * h)
    np.testing.assert_allclose(beam.mode_shape_d1(x, L), fd1, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(beam.mode_shape_d2(x, L), fd2, rtol=1e-7, atol=1e-9)


def test_bad_arguments():
    with pytest.raises(ValueError, match="n must be >= 1"):
        beam.beta_l_roots(0)
    with pytest.raises(ValueError, match="mass_ratio"):
        beam.beta_l_roots(1, -0.1)
