"""The paper's MRC polynomials (eq 28, 30, A3, A5, A8, A10), generated programmatically.

Eq 30 and Appendix A print the expansions for m = 4, z = 20 only, with typos (model-notes,
"Polynomials"). Here they are built for any integer Lock exponent m from the bracket of eq 16–17,

    B(v) = a·v − b + c·d/v + e·d²/v²,  a = 1/a_∞, c = f, d = √(2nW/(ρS)), e = κ/cos³Λ,

and the drag of eq 14–15, D(v) = C_p v² + C_i v⁻² + K_c·W + ½ρS·z·B^m·v², as Laurent polynomials
in v. The MRC condition (eq 23) multiplied by v is

    (a), (b):  v·D' − D = 0                                     (A2/A3, A5)
    (c):       v·D' + (n − 1)·D = 0                              (A8, A10)
    (d):       (v·D' − D)(v + a_∞) + n·v·D = 0                   (eq 28, 29–30)

and multiplying by the power of v that clears negative exponents gives the polynomial. Its root
is valid only on the branch it was built for: the wave-drag polynomial where B(v) > 0, the
wave-drag-free one where B(v) ≤ 0 (`solve_mrc_polynomial` honours this). Non-integer m has no
polynomial: use the general path in `solver.py`.
"""

import numpy as np

from .solver import Root, solve_mrc


class Laurent:
    """Σ c_j v^(low + j) with coefficient arrays `coeffs[..., j]` (one row per point)."""

    def __init__(self, coeffs, low: int):
        self.coeffs = np.asarray(coeffs, dtype=float)
        self.low = int(low)

    @classmethod
    def monomial(cls, coefficient, power: int) -> "Laurent":
        return cls(np.asarray(coefficient, dtype=float)[..., None], power)

    @property
    def high(self) -> int:
        return self.low + self.coeffs.shape[-1] - 1

    def _padded(self, low: int, high: int) -> np.ndarray:
        before, after = self.low - low, high - self.high
        widths = [(0, 0)] * (self.coeffs.ndim - 1) + [(before, after)]
        return np.pad(self.coeffs, widths)

    def __add__(self, other: "Laurent") -> "Laurent":
        low, high = min(self.low, other.low), max(self.high, other.high)
        a, b = np.broadcast_arrays(self._padded(low, high), other._padded(low, high))
        return Laurent(a + b, low)

    def __mul__(self, other) -> "Laurent":
        if not isinstance(other, Laurent):
            return Laurent(self.coeffs * np.asarray(other, dtype=float)[..., None], self.low)
        n_a, n_b = self.coeffs.shape[-1], other.coeffs.shape[-1]
        shape = np.broadcast_shapes(self.coeffs.shape[:-1], other.coeffs.shape[:-1])
        out = np.zeros((*shape, n_a + n_b - 1))
        for j in range(n_b):
            out[..., j : j + n_a] += self.coeffs * other.coeffs[..., j : j + 1]
        return Laurent(out, self.low + other.low)

    __rmul__ = __mul__

    def __pow__(self, power: int) -> "Laurent":
        result = Laurent.monomial(np.ones(self.coeffs.shape[:-1]), 0)
        for _ in range(power):
            result = result * self
        return result

    def v_times_derivative(self) -> "Laurent":
        """v·dP/dv: each coefficient times its exponent."""
        return Laurent(self.coeffs * np.arange(self.low, self.high + 1), self.low)

    def polynomial(self) -> np.ndarray:
        """Coefficients of v^(−low)·P, highest power first (numpy.roots order)."""
        trimmed = self if self.low <= 0 else Laurent(self._padded(0, self.high), 0)
        return trimmed.coeffs[..., ::-1]


def drag_laurent(cp, ci, camber_drag, wave_scale, a, b, c, d, e, m: int | None) -> Laurent:
    """D(v) of eq 14–15 and 16; `m=None` drops wave drag. `wave_scale` = ½ρS·z."""
    drag = Laurent.monomial(cp, 2) + Laurent.monomial(ci, -2) + Laurent.monomial(camber_drag, 0)
    if m is None:
        return drag
    bracket_v2 = Laurent(np.stack(np.broadcast_arrays(e * d**2, c * d, -b, a), axis=-1), 0)
    return drag + (bracket_v2**m) * wave_scale * Laurent.monomial(np.ones_like(cp), 2 - 2 * m)


def mrc_condition(drag: Laurent, law: int, n, speed_of_sound) -> Laurent:
    """v times the MRC condition of eq 23 for fuel law code `law` (0–3), as a Laurent polynomial."""
    v_drag1 = drag.v_times_derivative()
    if law in (0, 1):
        return v_drag1 + drag * -1.0
    if law == 2:
        return v_drag1 + drag * (np.asarray(n) - 1.0)
    excess = v_drag1 + drag * -1.0
    shift = Laurent(
        np.stack(np.broadcast_arrays(speed_of_sound, 1.0 + 0.0 * speed_of_sound), -1), 0
    )
    return excess * shift + drag * Laurent.monomial(n, 1)


def paper_coefficients(model):
    """C_p, C_i (eq 15), K_c·W, ½ρS·z and a–e (eq 17) of a `cruise.Model`, SI units."""
    cond, atm, ac = model.cond, model.atmosphere, model.cond.aircraft
    rho = atm.density_kg_m3
    half_rho_s = 0.5 * rho * cond.area_m2
    return {
        "cp": half_rho_s * ac.cd0,
        "ci": 2.0 * ac.k_induced * cond.weight_n**2 / (rho * cond.area_m2),
        "camber_drag": ac.k_camber * cond.weight_n,
        "wave_scale": half_rho_s * ac.lock_factor_z,
        "a": 1.0 / atm.speed_of_sound_m_s,
        "b": model.params.c0,
        "c": ac.lift_factor_f,
        "d": np.sqrt(2.0 * cond.weight_n / (rho * cond.area_m2)),
        "e": model.params.e,
    }


def mrc_polynomial(model, wave: bool) -> np.ndarray:
    """Per-point MRC polynomial in v [m/s], highest power first (eq 28/30, A3/A5, A8/A10)."""
    m = model.cond.aircraft.lock_exponent_m
    if wave and not float(m).is_integer():
        raise ValueError(
            f"lock_exponent_m = {m:g} is not an integer: no MRC polynomial exists; "
            "use the general Newton path (backend numpy or numba)"
        )
    if model.cond.prandtl_glauert:
        raise ValueError("prandtl_glauert = True has no MRC polynomial; use the general path")
    coefficients = paper_coefficients(model)
    drag = drag_laurent(**coefficients, m=int(m) if wave else None)
    condition = mrc_condition(
        drag, model.params.law, model.params.n, model.atmosphere.speed_of_sound_m_s
    )
    return condition.polynomial()


def horner_residual(v, p, wave, coeffs):
    """Value and slope at v of the MRC polynomials (eqs 28, 30, A5, A8–A10) by Horner's rule,
    one coefficient row per point."""
    value = np.zeros(np.shape(v))
    slope = np.zeros(np.shape(v))
    for j in range(coeffs.shape[-1]):
        slope = slope * v + value
        value = value * v + coeffs[..., j]
    return value, slope


def solve_mrc_polynomial(model) -> Root:
    """MRC Mach from the paper's polynomials by safeguarded Newton–Raphson (eq 31).

    The driver of `solver.solve_mrc`: from the wave-drag-free analytic guess (A4/A9, §3) it solves
    the wave-drag-free polynomial and, where wave drag is active at that root (B > 0), the
    wave-drag polynomial between wave-drag onset and the wave-free root, where its branch holds.
    """
    speed = np.broadcast_to(model.atmosphere.speed_of_sound_m_s, np.shape(model.params.k))
    free_poly = mrc_polynomial(model, wave=False)
    # with wave drag off everywhere the wave polynomial is never used (nor needs an integer m)
    wave_poly = mrc_polynomial(model, wave=True) if np.any(model.cond.wave > 0.0) else free_poly
    condition = (horner_residual, free_poly, wave_poly)
    return solve_mrc(model.params, model.cond.wave, condition, speed)


__all__ = ["Laurent", "mrc_polynomial", "paper_coefficients", "solve_mrc_polynomial"]
