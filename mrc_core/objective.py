"""The cruise objectives and their Mach derivatives, for the Newton–Raphson solver.

Every function here is written once and runs two ways: on numpy arrays (the pure-numpy path) and
compiled by numba inside the fused kernel (`register_jitable`), so both paths give the same numbers.

At fixed weight W, pressure p and wing area S, C_L = k/M² with k = W/(½γpS) (eq 15). With
R(M) = C_D·M² the drag is D = (W/k)·R, and inverse specific air range (eq 21–22) is
1/SAR = [TSFC_coef·θ-factor·W/(k·a)]·H with H(M) = φ(M)·R(M)/M, φ the speed factor of the fuel
law (eq 25–26). MRC solves H' = 0 (eq 23, 29); the paper's polynomials (eq 28, 30, A5, A8–A10)
are this condition multiplied through by powers of v (see `polynomials.py`).

Parameters are passed as one tuple `p` (see `Params`) so that numba specialises one kernel.
"""

from typing import NamedTuple

import numpy as np

try:
    from numba.extending import register_jitable
except ImportError:  # no numba: the numpy path calls the objectives as plain functions

    def register_jitable(function):
        return function


class Params(NamedTuple):
    """Per-point model constants (floats, or arrays that broadcast)."""

    k: object  # W/(½ γ p S): C_L = k/M²
    cd0: object  # zero-lift drag coefficient (eq 9)
    k_induced: object  # K of eq 9
    k_camber: object  # K_Camber of eq 9
    prandtl_glauert: object  # 1.0 to apply 1/√(1−M²) to C_D0 and K, else 0.0
    c0: object  # M_DD,0 − (slope/(m z))^(1/(m−1)): the `b` of eq 17
    e: object  # κ/cos³Λ (eq 12, 17)
    f_sqrt_k: object  # f·√k, so that f·√C_L = f_sqrt_k/M (eq 10)
    z: object  # Lock factor (eq 10)
    m: object  # Lock exponent (eq 10), ≥ 2
    law: int  # fuel law code: 0 (a), 1 (b), 2 (c), 3 (d)
    n: object  # fuel-law exponent n (eq 25–26)


@register_jitable
def min_drag_mach_free(k, k_induced, cd0):
    """Wave-drag-free minimum-drag Mach: C_L = √(C_D0/K) (the v_MD of eq A4), from k = C_L·M²."""
    return np.sqrt(k * np.sqrt(k_induced / cd0))


@register_jitable
def wave_bracket(mach, p):
    """x = M − M_CR(C_L) + f√C_L in Mach form (eq 16–17): M − c0 + e·k/M² + f√k/M."""
    return mach - p.c0 + p.e * p.k / (mach * mach) + p.f_sqrt_k / mach


@register_jitable
def wave_bracket_cubic(mach, p):
    """x·M² = M³ − c0·M² + f√k·M + e·k: eq 10's bracket x times M², the onset cubic (its positive
    root starts wave drag)."""
    return ((mach - p.c0) * mach + p.f_sqrt_k) * mach + p.e * p.k


@register_jitable
def wave_bracket_cubic_slope(mach, p):
    """d(x·M²)/dM of the onset cubic (eq 10)."""
    return (3.0 * mach - 2.0 * p.c0) * mach + p.f_sqrt_k


@register_jitable
def lock_power(x, m):
    """x^(m−2), x^(m−1), x^m for x ≥ 0 (Lock's power of eq 10), integer m by multiplication."""
    if m == 4.0:
        base = x * x
    elif m == 2.0:
        base = 1.0 + 0.0 * x
    elif m == 3.0:
        base = x
    else:
        base = x ** (m - 2.0)
    p1 = base * x
    return base, p1, p1 * x


@register_jitable
def drag_ratio_jet(mach, p, wave):
    """R = C_D·M² and its first two Mach derivatives (eq 9, 10, 14).

    `wave` is 1.0 to include Lock wave drag, 0.0 for the wave-drag-free polar.
    """
    inv = 1.0 / mach
    inv2 = inv * inv
    kk = p.k * p.k
    # parabolic part Q = C_D0·M² + K_c·k + K·k²/M² (the C_L-polar times M²)
    q = p.cd0 * mach * mach + p.k_camber * p.k + p.k_induced * kk * inv2
    q1 = 2.0 * p.cd0 * mach - 2.0 * p.k_induced * kk * inv2 * inv
    q2 = 2.0 * p.cd0 + 6.0 * p.k_induced * kk * inv2 * inv2
    # optional Prandtl–Glauert factor g = 1/√(1−M²) on the parabolic part (g = 1, g' = g'' = 0
    # without it: the same numbers for M < 1 as the general terms with pg = 0, at less cost)
    pg = p.prandtl_glauert
    if pg == 0.0:
        g, g1, g2 = 1.0, 0.0, 0.0
    else:
        s = 1.0 - mach * mach
        root = s**0.5
        g = 1.0 + pg * (1.0 / root - 1.0)
        g1 = pg * mach / (s * root)
        g2 = pg * (1.0 / (s * root) + 3.0 * mach * mach / (s * s * root))
    # Lock wave drag C_Dw = z·x^m for x > 0 (eq 10); its share of R is C_Dw·M²
    x = wave_bracket(mach, p)
    x1 = 1.0 - 2.0 * p.e * p.k * inv2 * inv - p.f_sqrt_k * inv2
    x2 = 6.0 * p.e * p.k * inv2 * inv2 + 2.0 * p.f_sqrt_k * inv2 * inv
    active = wave * (x > 0.0)
    xp = 0.5 * (x + abs(x))
    pow_m2, pow_m1, pow_m = lock_power(xp, p.m)
    w = active * p.z * pow_m
    w1 = active * p.z * p.m * pow_m1 * x1
    w2 = active * p.z * p.m * ((p.m - 1.0) * pow_m2 * x1 * x1 + pow_m1 * x2)
    mm = mach * mach
    r = g * q + w * mm
    r1 = g1 * q + g * q1 + w1 * mm + 2.0 * w * mach
    r2 = g2 * q + 2.0 * g1 * q1 + g * q2 + w2 * mm + 4.0 * w1 * mach + 2.0 * w
    return r, r1, r2


@register_jitable
def speed_factor_jet(mach, law, n):
    """φ(M) of fuel laws (a)–(d) and its derivatives: 1, 1, M^n, (1+M)^n (eq 25–26)."""
    if law == 2:
        base = mach
    elif law == 3:
        base = 1.0 + mach
    else:
        one = 1.0 + 0.0 * mach
        return one, 0.0 * mach, 0.0 * mach
    phi = base**n
    phi1 = n * phi / base
    return phi, phi1, (n - 1.0) * phi1 / base


@register_jitable
def cost_jet(mach, p, wave):
    """H = φ·R/M ∝ 1/SAR (eq 21–22), with dH/dM and d²H/dM²."""
    r, r1, r2 = drag_ratio_jet(mach, p, wave)
    inv = 1.0 / mach
    s = r * inv
    s1 = (r1 - s) * inv
    s2 = (r2 - 2.0 * s1) * inv
    phi, phi1, phi2 = speed_factor_jet(mach, p.law, p.n)
    return phi * s, phi1 * s + phi * s1, phi2 * s + 2.0 * phi1 * s1 + phi * s2


@register_jitable
def mrc_residual(mach, p, wave, aux):
    """dH/dM, zero at maximum SAR (eq 23; eq 29 for law d). `aux` is unused."""
    _, h1, h2 = cost_jet(mach, p, wave)
    return h1, h2


@register_jitable
def lrc_residual(mach, p, wave, aux):
    """H − H_target with H_target = H_MRC/0.99: SAR equals 99 % of max SAR (LRC)."""
    h, h1, _ = cost_jet(mach, p, wave)
    return h - aux, h1


@register_jitable
def econ_residual(mach, p, wave, aux):
    """d/dM [H + ĉ/M], ĉ = `aux`: ECON minimises (fuel flow + cost-index time cost)/speed, eq 22
    with a time cost added (the industry cost index; model-notes)."""
    _, h1, h2 = cost_jet(mach, p, wave)
    inv = 1.0 / mach
    return h1 - aux * inv * inv, h2 + 2.0 * aux * inv * inv * inv


@register_jitable
def min_drag_residual(mach, p, wave, aux):
    """dR/dM, zero at minimum drag M_MD (eq 9 with eq 10; wave-free analytic value A4)."""
    _, r1, r2 = drag_ratio_jet(mach, p, wave)
    return r1, r2


@register_jitable
def onset_residual(mach, p, wave, aux):
    """The onset cubic x·M² and its slope: its root is where wave drag starts (x = 0, eq 10)."""
    return wave_bracket_cubic(mach, p), wave_bracket_cubic_slope(mach, p)


@register_jitable
def thrust_ratio_jet(mach, thrust):
    """τ = T_a·k/W from eq 24, τ = t0·(1 + d1·M + d2·M²) with `thrust` = (t0, d1, d2)."""
    t0, d1, d2 = thrust
    return t0 * (1.0 + (d1 + d2 * mach) * mach), t0 * (d1 + 2.0 * d2 * mach)


@register_jitable
def excess_thrust_residual(mach, p, wave, aux):
    """τ − R = (T_a − D)·k/W (eq 24 thrust, eq 9 drag): zero at the thrust-limited maximum
    level-flight Mach."""
    r, r1, _ = drag_ratio_jet(mach, p, wave)
    tau, tau1 = thrust_ratio_jet(mach, aux)
    return tau - r, tau1 - r1
