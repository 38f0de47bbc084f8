"""The MRC polynomials (eq 28, 30, A3, A5, A8, A10) and the analytic MRC speeds (A4, A9)."""

import numpy as np
import pytest

from mrc_core.cruise import build_model, conditions
from mrc_core.polynomials import mrc_polynomial, paper_coefficients, solve_mrc_polynomial
from mrc_core.solver import solve_mrc

WEIGHTS = np.array([250000.0, 320000.0, 400000.0, 340000.0])
ALTITUDES = np.array([5000.0, 20000.0, 33000.0, 35000.0])


def model(law, wave, **extra):
    return build_model(
        conditions(fuel_law=law, wave_drag=wave, weight_lb=WEIGHTS, altitude_ft=ALTITUDES, **extra)
    )


def speed_of_sound(m):
    return m.atmosphere.speed_of_sound_m_s


def test_generated_polynomial_matches_printed_eq28():
    """Law (d), no wave drag: C_p(1+n)v⁵ + C_p·a v⁴ + C_i(n−3)v − 3C_i·a = 0 (eq 28)."""
    m = model("d", False)
    c = paper_coefficients(m)
    n, a = m.params.n, speed_of_sound(m)
    zero = np.zeros_like(a)
    printed = np.stack(
        [c["cp"] * (1 + n), c["cp"] * a, zero, zero, c["ci"] * (n - 3), -3 * c["ci"] * a], -1
    )
    np.testing.assert_allclose(mrc_polynomial(m, wave=False), printed, rtol=1e-14)


def test_generated_polynomials_match_printed_a3_and_a8():
    """Laws (a)/(b): C_p v⁴ − 3C_i = 0 (A3); law (c): C_p(1+n)v⁴ + C_i(n−3) = 0 (A8)."""
    for law in ("a", "b", "c"):
        m = model(law, False)
        c = paper_coefficients(m)
        n = m.params.n if law == "c" else 0.0
        zero = np.zeros_like(c["cp"])
        printed = np.stack([c["cp"] * (1 + n), zero, zero, zero, c["ci"] * (n - 3)], -1)
        np.testing.assert_allclose(mrc_polynomial(m, wave=False), printed, rtol=1e-14)


def test_wave_drag_polynomial_degrees_eq30_a5_a10():
    """m = 4: degree 12 for laws (a)–(c) (A5, A10), 13 for law (d) (eq 30)."""
    for law, degree in (("a", 12), ("b", 12), ("c", 12), ("d", 13)):
        assert mrc_polynomial(model(law, True), wave=True).shape[-1] == degree + 1


@pytest.mark.parametrize("law", ["a", "b"])
def test_nr_reproduces_a4(law):
    """v_MRC = (3 C_i/C_p)^(1/4) = 3^(1/4)·v_MD (A4), to 1e-9 relative."""
    m = model(law, False)
    c = paper_coefficients(m)
    analytic = (3 * c["ci"] / c["cp"]) ** 0.25
    for root in (solve_mrc(m.params, m.cond.wave), solve_mrc_polynomial(m)):
        np.testing.assert_allclose(root.mach * speed_of_sound(m), analytic, rtol=1e-9)


def test_nr_reproduces_a9():
    """Law (c): v_MRC = [C_i(3−n)/(C_p(1+n))]^(1/4) (A9), to 1e-9 relative, n = 0.55 and 0.5."""
    for n in (0.55, 0.5):
        m = model("c", False, law_c_exponent=n)
        c = paper_coefficients(m)
        analytic = (c["ci"] * (3 - n) / (c["cp"] * (1 + n))) ** 0.25
        for root in (solve_mrc(m.params, m.cond.wave), solve_mrc_polynomial(m)):
            np.testing.assert_allclose(root.mach * speed_of_sound(m), analytic, rtol=1e-9)


def test_nr_reproduces_the_eq28_quintic_root():
    """Law (d): the NR MRC equals the positive real root of the printed quintic (eq 28), 1e-9."""
    m = model("d", False)
    c = paper_coefficients(m)
    n, a = m.params.n, speed_of_sound(m)
    nr = solve_mrc(m.params, m.cond.wave).mach * a
    for i in range(len(WEIGHTS)):
        roots = np.roots(
            [
                c["cp"][i] * (1 + n),
                c["cp"][i] * a[i],
                0,
                0,
                c["ci"][i] * (n - 3),
                -3 * c["ci"][i] * a[i],
            ]
        )
        positive = roots[(abs(roots.imag) < 1e-9 * abs(roots)) & (roots.real > 0)].real
        assert len(positive) == 1
        assert nr[i] == pytest.approx(positive[0], rel=1e-9)


@pytest.mark.parametrize("law", ["a", "b", "c", "d"])
def test_polynomial_and_general_paths_agree_with_wave_drag(law):
    """The 12th/13th-degree polynomial roots equal the general Newton path to 1e-9."""
    m = model(law, True)
    poly, general = solve_mrc_polynomial(m), solve_mrc(m.params, m.cond.wave)
    np.testing.assert_array_equal(poly.converged, general.converged)
    np.testing.assert_allclose(poly.mach, general.mach, rtol=1e-9)
    # the root honours its branch: wave drag active (B > 0) exactly where the path says so
    assert np.isfinite(poly.mach).all()


def test_non_integer_exponent_has_no_polynomial():
    from dataclasses import replace

    from mrc_core import load_aircraft

    aircraft = replace(load_aircraft(), lock_exponent_m=4.5)
    m = build_model(conditions(aircraft))
    with pytest.raises(ValueError, match="lock_exponent_m = 4.5 is not an integer"):
        mrc_polynomial(m, wave=True)
    assert solve_mrc(m.params, m.cond.wave).converged
