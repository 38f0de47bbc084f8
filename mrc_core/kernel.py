"""Fused numba kernel: MRC, LRC and ECON per point in one compiled, parallel pass (§3).

Two paths, one answer:

- The robust path runs exactly the algorithm of `solver.py` (safeguarded Newton–Raphson with a
  bracket: the wave-free MRC root first, then onset cubic and the wave-drag root) one point at a
  time in a `numba.prange` loop, calling the `register_jitable` objectives of `objective.py`:
  same roots, same `converged` flags, same iteration counts (`solve_mrc_lrc_econ_robust`).
- The fast path (`solve_mrc_lrc_econ`) works on chunks of `_CHUNK` points in lockstep: a fixed
  number of unguarded Newton steps, every step one vectorisable loop over the chunk. MRC uses
  g = H'/φ = ψ·s + s' (same root, φ > 0; ψ = φ'/φ), free of pow for an integer Lock exponent;
  the wave-drag root starts from a polynomial model (g linear about the wave-free root plus the
  wave term with x linear there), so five steps suffice instead of about ten. LRC and ECON use
  φ(M)/φ(M_MRC) by a vectorisable series and start from quadratic/linear models about MRC.
  Each point is then checked against what the robust path would do: last step ≤ TOLERANCE,
  root inside the robust path's bracket (for the wave root: above the onset or lo, below the
  wave-free root or M_HI), the bracket ends' residual signs clear of rounding, and no unusual
  case (Prandtl–Glauert, non-integer m, free root beyond M_HI without wave drag, CI lost in
  rounding, ...). Points that fail are re-solved by the robust path, so the flags are numpy's
  and the Mach agrees to ~1e-15. Fast-path iteration counts are the steps it needed (the first
  step ≤ TOLERANCE, per stage), usually fewer than numpy's.

Importing this module raises ImportError when numba is missing (`cruise.resolve_backend`
falls back to the numpy path then).
"""

import math

import numba  # noqa: F401  (ImportError here is what resolve_backend relies on)
import numpy as np
from numba import njit, prange

from .objective import (
    Params,
    cost_jet,
    econ_residual,
    excess_thrust_residual,
    lrc_residual,
    min_drag_residual,
    mrc_residual,
    onset_residual,
    wave_bracket,
    wave_bracket_cubic,
)
from .solver import LRC_SAR_FRACTION, M_HI, MAX_ITERATIONS, TOLERANCE, Root

_JIT = {"error_model": "numpy", "cache": True, "nogil": True}
_FLOAT_FIELDS = tuple(name for name in Params._fields if name != "law")


def _make_newton(residual):
    """Scalar `solver.newton_bracketed` specialised to one residual: (mach, converged, iters)."""

    @njit(error_model="numpy")
    def newton(p, wave, aux, lo, hi, x0, active):
        if not active:
            return math.nan, False, 0
        f_lo, df_lo = residual(lo, p, wave, aux)
        f_hi, df_hi = residual(hi, p, wave, aux)
        if not (f_lo * f_hi <= 0.0 and lo <= hi):
            return math.nan, False, 0
        orientation = 1.0 if f_hi >= 0.0 else -1.0
        x = x0  # np.clip(x0, lo, hi), NaN-propagating
        if x < lo:
            x = lo
        if x > hi:
            x = hi
        for iteration in range(1, MAX_ITERATIONS + 1):
            if iteration == 1 and x == hi:  # same numbers as a fresh evaluation, one less call
                f, df = f_hi, df_hi
            elif iteration == 1 and x == lo:
                f, df = f_lo, df_lo
            else:
                f, df = residual(x, p, wave, aux)
            signed = orientation * f
            if signed < 0.0:
                lo = x
            elif signed > 0.0:
                hi = x
            x_newton = x - f / df
            inside = x_newton >= lo and x_newton <= hi
            done = (inside and abs(x_newton - x) <= TOLERANCE) or f == 0.0 or hi - lo <= TOLERANCE
            if inside or f == 0.0:
                x = x_newton
            else:
                x = 0.5 * (lo + hi)
            if done:
                return x, True, iteration
        return math.nan, False, MAX_ITERATIONS

    return newton


_newton_mrc = _make_newton(mrc_residual)
_newton_lrc = _make_newton(lrc_residual)
_newton_econ = _make_newton(econ_residual)
_newton_onset = _make_newton(onset_residual)
_newton_min_drag = _make_newton(min_drag_residual)
_newton_max_level = _make_newton(excess_thrust_residual)


@njit(error_model="numpy")
def _free_mrc_guess(p, mach_md):
    """`solver.free_mrc_guess` for one point."""
    if p.law == 0 or p.law == 1:
        return 3.0**0.25 * mach_md
    if p.law == 2:
        return ((3.0 - p.n) / (1.0 + p.n)) ** 0.25 * mach_md
    mach = 3.0**0.25 * mach_md
    for _ in range(3):
        n_eff = p.n * mach / (1.0 + mach)
        mach = ((3.0 - n_eff) / (1.0 + n_eff)) ** 0.25 * mach_md
    return mach


@njit(error_model="numpy")
def _mrc_point(p, wave):
    """`solver.solve_mrc` for one point."""
    mach_md = math.sqrt(p.k * math.sqrt(p.k_induced / p.cd0))
    lo = 0.5 * mach_md
    free, free_ok, free_it = _newton_mrc(p, 0.0, 0.0, lo, M_HI, _free_mrc_guess(p, mach_md), True)
    # solver.wave_drag_branch: wave drag active at the free root, or the free root beyond M_HI
    if free_ok:
        needs_wave = wave > 0.0 and wave_bracket(free, p) > 0.0
    else:
        slope_at_top, _ = mrc_residual(M_HI, p, 0.0, 0.0)
        needs_wave = wave > 0.0 and slope_at_top < 0.0
    if not needs_wave:
        return free, free_ok, free_it
    start = free if free_ok else M_HI
    # solver.onset_mach
    disc = 4.0 * p.c0**2 - 12.0 * p.f_sqrt_k
    if disc < 0.0:
        disc = 0.0
    m_star = (2.0 * p.c0 + math.sqrt(disc)) / 6.0
    dips = m_star < start and wave_bracket_cubic(m_star, p) < 0.0
    onset, _, onset_it = _newton_onset(p, 1.0, 0.0, m_star, start, start, dips)
    lo_wave = lo
    if dips:
        lo_wave = onset if (math.isnan(onset) or onset > lo) else lo
    mach, ok, wave_it = _newton_mrc(p, 1.0, 0.0, lo_wave, start, start, True)
    return mach, ok, free_it + onset_it + wave_it


@njit(error_model="numpy")
def _lrc_point(p, wave, mrc, mrc_ok, mrc_it):
    """`solver.solve_lrc` for one point."""
    start = mrc if mrc_ok else M_HI
    h_mrc, _, _ = cost_jet(start, p, wave)
    target = h_mrc / LRC_SAR_FRACTION
    guess = min(start * 1.03, M_HI)
    mach, ok, it = _newton_lrc(p, wave, target, start, M_HI, guess, mrc_ok)
    return mach, ok, mrc_it + it


@njit(error_model="numpy")
def _econ_point(p, wave, ratio, mrc, mrc_ok, mrc_it):
    """`solver.solve_econ` for one point."""
    start = mrc if mrc_ok else M_HI
    guess = min(start * 1.02, M_HI)
    # ECON is MRC where the ECON slope is already >= 0 at MRC (CI = 0, or lost in rounding)
    slope_at_mrc, _ = econ_residual(start, p, wave, ratio)
    at_mrc = mrc_ok and (ratio == 0.0 or slope_at_mrc >= 0.0)
    mach, ok, it = _newton_econ(p, wave, ratio, start, M_HI, guess, mrc_ok and not at_mrc)
    if at_mrc:
        return mrc, True, mrc_it + it
    return mach, ok, mrc_it + it


@njit(inline="always")
def _at(a, i):
    """a[i], or a[0] for a field shared by every point (length 1)."""
    return a[0] if a.shape[0] == 1 else a[i]


@njit(inline="always")
def _params_at(f, law, i):
    """The Params of point i."""
    return Params(
        _at(f[0], i),
        _at(f[1], i),
        _at(f[2], i),
        _at(f[3], i),
        _at(f[4], i),
        _at(f[5], i),
        _at(f[6], i),
        _at(f[7], i),
        _at(f[8], i),
        _at(f[9], i),
        law,
        _at(f[10], i),
    )


@njit(error_model="numpy", nogil=True, cache=True)
def _robust_point(fields, law, wave, ratio, i, what, mach, ok, iters, write_mrc):
    """The robust scalar path (exactly `solver.py`) for point i, written to the outputs (the
    MRC row only if `write_mrc`: else it keeps the fast path's verified MRC)."""
    p = _params_at(fields, law, i)
    w = _at(wave, i)
    m0, ok0, it0 = _mrc_point(p, w)
    if write_mrc:
        mach[0, i] = m0
        ok[0, i] = ok0
        iters[0, i] = it0
    if what >= 1:
        m1, ok1, it1 = _lrc_point(p, w, m0, ok0, it0)
        mach[1, i] = m1
        ok[1, i] = ok1
        iters[1, i] = it1
    if what >= 2:
        r = _at(ratio, i)
        m2, ok2, it2 = _econ_point(p, w, r, m0, ok0, it0)
        mach[2, i] = m2
        ok[2, i] = ok2
        iters[2, i] = it2


@njit(parallel=True, **_JIT)
def _kernel(fields, law, wave, ratio, size, what, mach, ok, iters):
    """Robust path for every point. what: 0 = MRC, 1 = + LRC, 2 = + ECON. Outputs (3, size)."""
    for i in prange(size):
        _robust_point(fields, law, wave, ratio, i, what, mach, ok, iters, True)


@njit(parallel=True, **_JIT)
def _fallback_kernel(fields, law, wave, ratio, index, stage, what, mach, ok, iters):
    """Robust path for the points in `index` (those the fast path did not verify); where only
    LRC or ECON failed (stage ≥ 3), the fast MRC stays, so MRC does not depend on `what`."""
    for t in prange(index.shape[0]):
        i = index[t]
        _robust_point(fields, law, wave, ratio, i, what, mach, ok, iters, stage[i] < 3)


# ---------------------------------------------------------------------------------------------
# Fast path: pow-free residuals, fixed-count Newton in lockstep over chunks, per-point checks
# ---------------------------------------------------------------------------------------------

_CHUNK = 256  # points per lockstep chunk (its scratch stays in L1/L2)
_FREE_STEPS = 3  # Newton steps on the wave-free g from the analytic guess (A4/A9)
_MODEL_STEPS = 8  # Newton steps on the polynomial start model of the wave-drag root
_WAVE_STEPS = 5  # Newton steps on g with wave drag from the model start
_LRC_STEPS = 5  # from the quadratic model of H about MRC
_ECON_STEPS = 8  # from the linear model of dH/dM about MRC (the root may be far above)
_MARGIN = 1e-9  # relative margin on signs the robust path would evaluate (else: fall back)
_LRC_GAP = 1.0 / LRC_SAR_FRACTION - 1.0
_FAST_FLAGS = {"contract"}
_FAST_JIT = {"error_model": "numpy", "cache": True, "nogil": True, "fastmath": _FAST_FLAGS}

# scratch rows of one chunk: the point's parameters, then working values
_K, _CD0, _KI, _KC, _PG, _C0, _E, _FSK, _Z, _LM, _N, _W, _CR = range(13)
_M, _LO, _START, _GF, _G1F, _STEP, _ITC, _ST, _TOP, _ITW = range(13, 23)
_MMRC, _SMRC, _G1MRC, _SCALE, _BASE, _TARGET, _ITL, _CC, _WHY = range(23, 32)
_G, _G1, _S, _S1, _PSI, _X, _X1, _RHO, _HI, _GLO, _XLO = range(32, 43)
_U, _BW, _AL, _MD = range(43, 47)
_NROWS = 47


@njit(**_FAST_JIT)
def _load(src, dst, i0, nb):
    """dst[:nb] = the chunk's values of a per-point field (or its one shared value)."""
    if src.shape[0] == 1:
        v = src[0]
        for j in range(nb):
            dst[j] = v
    else:
        for j in range(nb):
            dst[j] = src[i0 + j]


@njit(**_FAST_JIT)
def _eval_g(sc, nb, row, wave_mode, law):
    """g = H'/φ = ψ·s + s' (s = R/M, ψ = φ'/φ) and g' at the Mach of scratch row `row`.

    Writes rows _G, _G1, _S, _S1, _PSI, _X, _X1 (x, x' the wave bracket). Same root as
    `objective.mrc_residual` (φ > 0) but no transcendental: for Prandtl–Glauert off and an
    integer Lock exponent m in 2..6 (the caller checks both). Wave drag: `wave_mode` 0 off,
    1 on, 2 as the point's `wave`. One vectorisable loop over the chunk.
    """
    mach_row = sc[row]
    kk, cd0, ki, kc, c0, ee, fsk, zz, lm, nn, ww = (
        sc[_K],
        sc[_CD0],
        sc[_KI],
        sc[_KC],
        sc[_C0],
        sc[_E],
        sc[_FSK],
        sc[_Z],
        sc[_LM],
        sc[_N],
        sc[_W],
    )
    out_g, out_g1, out_s, out_s1 = sc[_G], sc[_G1], sc[_S], sc[_S1]
    out_psi, out_x, out_x1 = sc[_PSI], sc[_X], sc[_X1]
    for j in range(nb):
        mach = mach_row[j]
        k = kk[j]
        m = lm[j]
        wave = 0.0 if wave_mode == 0 else (1.0 if wave_mode == 1 else ww[j])
        inv = 1.0 / mach
        inv2 = inv * inv
        kck = kc[j] * k
        kik = ki[j] * k * k
        s = cd0[j] * mach + kck * inv + kik * inv2 * inv
        s1 = cd0[j] - kck * inv2 - 3.0 * kik * inv2 * inv2
        s2 = 2.0 * kck * inv2 * inv + 12.0 * kik * inv2 * inv2 * inv
        ek = ee[j] * k
        f = fsk[j]
        x = mach - c0[j] + ek * inv2 + f * inv
        x1 = 1.0 - 2.0 * ek * inv2 * inv - f * inv2
        x2 = 6.0 * ek * inv2 * inv2 + 2.0 * f * inv2 * inv
        on = x > 0.0 and wave > 0.0
        xp = x if on else 0.0
        zw = zz[j] if on else 0.0
        xx = xp * xp
        pm2 = (
            1.0
            if m == 2.0
            else (xp if m == 3.0 else (xx if m == 4.0 else xx * (xp if m == 5.0 else xx)))
        )
        pm1 = pm2 * xp
        # wave share of s: z·x^m·M
        zm = zw * m
        s += zw * pm1 * xp * mach
        s1 += zw * pm1 * xp + zm * pm1 * x1 * mach
        s2 += zm * ((m - 1.0) * pm2 * x1 * x1 * mach + pm1 * x2 * mach + 2.0 * pm1 * x1)
        if law == 3:
            q = 1.0 / (1.0 + mach)
            psi = nn[j] * q
            psi1 = -psi * q
        elif law == 2:
            psi = nn[j] * inv
            psi1 = -psi * inv
        else:
            psi = 0.0
            psi1 = 0.0
        out_g[j] = psi * s + s1
        out_g1[j] = psi1 * s + psi * s1 + s2
        out_s[j] = s
        out_s1[j] = s1
        out_psi[j] = psi
        out_x[j] = x
        out_x1[j] = x1


@njit(**_FAST_JIT)
def _eval_rho(sc, nb, row, law):
    """Row _RHO = φ(M)/φ(M_MRC) at the Mach of row `row` (1 for laws a, b), by series:
    log r = 2·atanh((r−1)/(r+1)), exp(t) = exp(t/16)^16. Vectorisable; relative error ≲ 1e-14
    for r = base ratio in [0.5, 2], which moves LRC/ECON roots by ≲ 1e-13."""
    mach_row, base, nn, out = sc[row], sc[_BASE], sc[_N], sc[_RHO]
    if law != 2 and law != 3:
        for j in range(nb):
            out[j] = 1.0
        return
    shift = 1.0 if law == 3 else 0.0
    for j in range(nb):  # one straight-line pass (no inner loops, so the j loop vectorises)
        r = (mach_row[j] + shift) / base[j]
        y = (r - 1.0) / (r + 1.0)
        y2 = y * y
        # atanh(y)/y = Σ y^(2i)/(2i+1), i < 13, by Horner
        poly = 1.0 / 25.0
        poly = poly * y2 + 1.0 / 23.0
        poly = poly * y2 + 1.0 / 21.0
        poly = poly * y2 + 1.0 / 19.0
        poly = poly * y2 + 1.0 / 17.0
        poly = poly * y2 + 1.0 / 15.0
        poly = poly * y2 + 1.0 / 13.0
        poly = poly * y2 + 1.0 / 11.0
        poly = poly * y2 + 1.0 / 9.0
        poly = poly * y2 + 1.0 / 7.0
        poly = poly * y2 + 1.0 / 5.0
        poly = poly * y2 + 1.0 / 3.0
        poly = poly * y2 + 1.0
        u = 0.125 * nn[j] * y * poly  # (n·log r)/16
        # exp(u) = Σ u^i/i!, i ≤ 10, by Horner, then squared four times
        ex = 1.0 + u * (1.0 / 10.0)
        ex = 1.0 + ex * u * (1.0 / 9.0)
        ex = 1.0 + ex * u * (1.0 / 8.0)
        ex = 1.0 + ex * u * (1.0 / 7.0)
        ex = 1.0 + ex * u * (1.0 / 6.0)
        ex = 1.0 + ex * u * (1.0 / 5.0)
        ex = 1.0 + ex * u * (1.0 / 4.0)
        ex = 1.0 + ex * u * (1.0 / 3.0)
        ex = 1.0 + ex * u * (1.0 / 2.0)
        ex = 1.0 + ex * u
        ex = ex * ex
        ex = ex * ex
        ex = ex * ex
        out[j] = ex * ex


@njit(parallel=True, **_FAST_JIT)
def _fast_kernel(fields, law, wave, ratio, size, what, mach, ok, iters, fallback):
    """Lockstep fast path over chunks of points; fallback[i] > 0 where point i failed a check
    (the stage: 1 free MRC, 2 wave MRC, 3 LRC, 4 ECON) and must be solved robustly."""
    nchunk = (size + _CHUNK - 1) // _CHUNK
    for c in prange(nchunk):
        i0 = c * _CHUNK
        nb = min(_CHUNK, size - i0)
        sc = np.empty((_NROWS, _CHUNK))
        _load(fields[0], sc[0], i0, nb)
        _load(fields[1], sc[1], i0, nb)
        _load(fields[2], sc[2], i0, nb)
        _load(fields[3], sc[3], i0, nb)
        _load(fields[4], sc[4], i0, nb)
        _load(fields[5], sc[5], i0, nb)
        _load(fields[6], sc[6], i0, nb)
        _load(fields[7], sc[7], i0, nb)
        _load(fields[8], sc[8], i0, nb)
        _load(fields[9], sc[9], i0, nb)
        _load(fields[10], sc[10], i0, nb)
        _load(wave, sc[_W], i0, nb)
        _load(ratio, sc[_CR], i0, nb)
        kk, cd0, ki, pg, c0 = sc[_K], sc[_CD0], sc[_KI], sc[_PG], sc[_C0]
        ee, fsk, lm, nn, ww, cr = sc[_E], sc[_FSK], sc[_LM], sc[_N], sc[_W], sc[_CR]
        mm, lo, start, gf, g1f, step = sc[_M], sc[_LO], sc[_START], sc[_GF], sc[_G1F], sc[_STEP]
        itc, st, top, itw, why = sc[_ITC], sc[_ST], sc[_TOP], sc[_ITW], sc[_WHY]
        m_mrc, s_mrc, g1_mrc, scale_mrc = sc[_MMRC], sc[_SMRC], sc[_G1MRC], sc[_SCALE]
        base_mrc, target, itl, cc = sc[_BASE], sc[_TARGET], sc[_ITL], sc[_CC]
        gg, g1v, sv, s1v, psiv, xv, x1v, rho = (
            sc[_G],
            sc[_G1],
            sc[_S],
            sc[_S1],
            sc[_PSI],
            sc[_X],
            sc[_X1],
            sc[_RHO],
        )
        hi = sc[_HI]

        # ---- wave-free MRC from the analytic guess (st: 0 fall back, 1 solved, 2 wave root)
        mach_md, u_row = sc[_MD], sc[_U]
        for j in range(nb):
            md = math.sqrt(kk[j] * math.sqrt(ki[j] / cd0[j]))
            mach_md[j] = md
            lo[j] = 0.5 * md
            hi[j] = M_HI
            if law == 2:
                guess = math.sqrt(math.sqrt((3.0 - nn[j]) / (1.0 + nn[j]))) * md
            else:
                guess = math.sqrt(math.sqrt(3.0)) * md
            mm[j] = guess
            itc[j] = 0.0
            m = lm[j]
            m_ok = m == 2.0 or m == 3.0 or m == 4.0 or m == 5.0 or m == 6.0
            good = pg[j] == 0.0 and m_ok and cd0[j] > 0.0 and ki[j] > 0.0 and kk[j] > 0.0
            st[j] = 1.0 if good else 0.0
        if law == 3:  # A9 with the local exponent of (1+M)^n, three times (solver.free_mrc_guess)
            for _ in range(3):
                for j in range(nb):
                    guess = mm[j]
                    n_eff = nn[j] * guess / (1.0 + guess)
                    mm[j] = math.sqrt(math.sqrt((3.0 - n_eff) / (1.0 + n_eff))) * mach_md[j]
        for it in range(1, _FREE_STEPS + 1):
            _eval_g(sc, nb, _M, 0, law)
            for j in range(nb):
                d = gg[j] / g1v[j]
                mm[j] -= d
                step[j] = d
                g1f[j] = g1v[j]
                itc[j] = it if (itc[j] == 0.0 and abs(d) <= TOLERANCE) else itc[j]
        _eval_g(sc, nb, _LO, 0, law)
        for j in range(nb):
            top[j] = gg[j]  # g at lo
        _eval_g(sc, nb, _HI, 0, law)
        for j in range(nb):
            g_lo = top[j]
            g_hi = gg[j]
            x = mm[j]
            xb = x - c0[j] + ee[j] * kk[j] / (x * x) + fsk[j] / x
            free_ok = abs(step[j]) <= TOLERANCE and x > lo[j] and x < M_HI
            free_ok = free_ok and g_lo < 0.0 and g_hi > 0.0
            has_wave = ww[j] > 0.0
            beyond = g_lo < 0.0 and g_hi < 0.0 and has_wave
            # at the free root: no wave drag there → it is the answer; else the wave-drag root
            # lies below it (or below M_HI when the free root is beyond M_HI)
            s_free = 1.0 if (not has_wave or xb < -1e-12) else (2.0 if xb > 1e-12 else 0.0)
            s_new = s_free if free_ok else (2.0 if beyond else 0.0)
            st[j] = s_new if st[j] == 1.0 else 0.0
            why[j] = 1.0 if st[j] == 0.0 else 0.0
            start[j] = x if free_ok else M_HI
            gf[j] = 0.0 if free_ok else g_hi
            g1f[j] = g1f[j] if free_ok else g1v[j]
            itc[j] = itc[j] if free_ok else 0.0
            mm[j] = x if free_ok else M_HI
        any_wave = False
        for j in range(nb):
            any_wave |= st[j] == 2.0
        if any_wave:
            # start model: g ≈ G_f − a·(start − M) + W·u^(m−1), x ≈ x_s·u linear about the
            # start; its root u in (0, 1] by Newton (convex and increasing, from u = 1)
            _eval_g(sc, nb, _START, 1, law)
            big_w, al_row = sc[_BW], sc[_AL]
            for j in range(nb):
                big_w[j] = gg[j] - gf[j]
                al_row[j] = g1f[j] * xv[j] / x1v[j]
                u_row[j] = 1.0
                # the wave residual at the bracket top must be clearly > 0 (robust path's sign)
                top[j] = gg[j] - _MARGIN * (abs(psiv[j] * sv[j]) + abs(s1v[j]))
                itw[j] = 0.0
            for _ in range(_MODEL_STEPS):
                for j in range(nb):
                    u = u_row[j]
                    p = lm[j] - 1.0
                    uu = u * u
                    up1 = (
                        1.0
                        if p == 1.0
                        else (u if p == 2.0 else (uu if p == 3.0 else uu * (u if p == 4.0 else uu)))
                    )
                    bw = big_w[j]
                    al = al_row[j]
                    u_row[j] = u - (bw * up1 * u + al * u - (al - gf[j])) / (p * bw * up1 + al)
            for j in range(nb):
                s0 = start[j]
                length = xv[j] / x1v[j]
                u = min(max(u_row[j], 0.0), 1.0)
                m0 = s0 - length * (1.0 - u)
                ok0 = m0 > lo[j] and m0 < s0 and x1v[j] > 0.0
                mm[j] = m0 if (ok0 and st[j] == 2.0) else s0
            # the residual with wave drag at lo (the robust bracket's low end unless the
            # onset lies above lo) must be clearly < 0
            _eval_g(sc, nb, _LO, 1, law)
            for j in range(nb):
                sc[_GLO, j] = gg[j] + _MARGIN * (abs(psiv[j] * sv[j]) + abs(s1v[j]))
                sc[_XLO, j] = xv[j]
            for it in range(1, _WAVE_STEPS + 1):
                _eval_g(sc, nb, _M, 1, law)
                for j in range(nb):
                    d = gg[j] / g1v[j] if st[j] == 2.0 else 0.0  # free roots stay put
                    mm[j] -= d
                    step[j] = d
                    itw[j] = it if (itw[j] == 0.0 and abs(d) <= TOLERANCE) else itw[j]
            for j in range(nb):
                x = mm[j]
                xb = x - c0[j] + ee[j] * kk[j] / (x * x) + fsk[j] / x
                disc = max(4.0 * c0[j] * c0[j] - 12.0 * fsk[j], 0.0)
                m_star = (2.0 * c0[j] + math.sqrt(disc)) / 6.0
                cubic = ((m_star - c0[j]) * m_star + fsk[j]) * m_star + ee[j] * kk[j]
                # solver.onset_mach: the bracket's low end is the onset where the cubic dips
                # below zero and the onset is above lo (there x(root) > 0 and root > M* put
                # the root above the onset, as the cubic increases beyond M*), else lo
                dips = m_star < start[j] and cubic < 0.0
                onset_above_lo = dips and (lo[j] < m_star or sc[_XLO, j] < 0.0)
                above_low_end = (xb > 1e-12 and x > m_star) if onset_above_lo else True
                low_sign = True if onset_above_lo else sc[_GLO, j] < 0.0
                good = abs(step[j]) <= TOLERANCE and x > lo[j] and x < start[j]
                good = good and above_low_end and low_sign and top[j] > 0.0
                wave_pt = st[j] == 2.0
                st[j] = (1.0 if good else 0.0) if wave_pt else st[j]
                why[j] = 2.0 if (wave_pt and not good) else why[j]
                itc[j] = itc[j] + itw[j] if wave_pt else itc[j]
        for j in range(nb):
            good = st[j] == 1.0
            mach[0, i0 + j] = mm[j] if good else math.nan
            ok[0, i0 + j] = good
            iters[0, i0 + j] = np.int64(itc[j])
        if what >= 1:
            # at MRC (in units of φ(M_MRC)): s, g', the size of H'/φ's terms, φ's base
            for j in range(nb):
                m_mrc[j] = mm[j] if st[j] == 1.0 else 0.9
            _eval_g(sc, nb, _MMRC, 2, law)
            for j in range(nb):
                x = m_mrc[j]
                s = sv[j]
                s_mrc[j] = s
                g1_mrc[j] = g1v[j]
                scale_mrc[j] = abs(psiv[j] * s) + abs(s1v[j])
                base_mrc[j] = 1.0 + x if law == 3 else x
                target[j] = s / LRC_SAR_FRACTION
                guess = min(x + math.sqrt(2.0 * _LRC_GAP * s / g1v[j]), M_HI)
                mm[j] = guess if guess > x else min(1.03 * x, M_HI)
                itl[j] = 0.0
            # LRC: ρ·s − s_MRC/0.99 = 0 (H − H_MRC/0.99 over φ_MRC), slope ρ·g
            for it in range(1, _LRC_STEPS + 1):
                _eval_g(sc, nb, _M, 2, law)
                _eval_rho(sc, nb, _M, law)
                for j in range(nb):
                    d = (rho[j] * sv[j] - target[j]) / (rho[j] * gg[j])
                    mm[j] -= d
                    step[j] = d
                    itl[j] = it if (itl[j] == 0.0 and abs(d) <= TOLERANCE) else itl[j]
            _eval_g(sc, nb, _HI, 2, law)
            _eval_rho(sc, nb, _HI, law)
            for j in range(nb):
                x = mm[j]
                good = st[j] == 1.0 and abs(step[j]) <= TOLERANCE and x > m_mrc[j]
                good = good and x < M_HI and rho[j] * sv[j] - target[j] > _MARGIN * target[j]
                mach[1, i0 + j] = x if good else math.nan
                ok[1, i0 + j] = good
                iters[1, i0 + j] = np.int64(itc[j] + itl[j])
                why[j] = 3.0 if (st[j] == 1.0 and not good) else why[j]
                st[j] = 1.0 if good else 0.0
        if what >= 2:
            if law == 2 or law == 3:
                for j in range(nb):  # one pow per point: φ(M_MRC)
                    cc[j] = cr[j] / base_mrc[j] ** nn[j]
            else:
                for j in range(nb):
                    cc[j] = cr[j]
            for j in range(nb):
                x = m_mrc[j]
                guess = min(x + cc[j] / (x * x * g1_mrc[j]), M_HI)
                mm[j] = guess if guess > x else min(1.02 * x, M_HI)
                itl[j] = 0.0
            # ECON: ρ·g − ĉ/(φ_MRC·M²) = 0 (H' − ĉ/M² over φ_MRC)
            for it in range(1, _ECON_STEPS + 1):
                _eval_g(sc, nb, _M, 2, law)
                _eval_rho(sc, nb, _M, law)
                for j in range(nb):
                    inv = 1.0 / mm[j]
                    ci2 = cc[j] * inv * inv
                    g = gg[j]
                    d = (rho[j] * g - ci2) / (rho[j] * (psiv[j] * g + g1v[j]) + 2.0 * ci2 * inv)
                    mm[j] -= d
                    step[j] = d
                    itl[j] = it if (itl[j] == 0.0 and abs(d) <= TOLERANCE) else itl[j]
            _eval_g(sc, nb, _HI, 2, law)
            _eval_rho(sc, nb, _HI, law)
            for j in range(nb):
                x = mm[j]
                x0 = m_mrc[j]
                slope_hi = rho[j] * gg[j]
                ci_hi = cc[j] / (M_HI * M_HI)
                at_mrc = cr[j] == 0.0
                # a cost term lost in the rounding of H'(M_MRC) is left to the robust path
                clear = cc[j] / (x0 * x0) > _MARGIN * scale_mrc[j]
                good = abs(step[j]) <= TOLERANCE and x > x0 and x < M_HI and clear
                good = good and slope_hi - ci_hi > _MARGIN * max(abs(slope_hi), ci_hi)
                good = st[j] == 1.0 and (at_mrc or good)
                mach[2, i0 + j] = (x0 if at_mrc else x) if good else math.nan
                ok[2, i0 + j] = good
                iters[2, i0 + j] = np.int64(itc[j] + (0.0 if at_mrc else itl[j]))
                why[j] = 4.0 if (st[j] == 1.0 and not good) else why[j]
                st[j] = 1.0 if good else 0.0
        for j in range(nb):
            fallback[i0 + j] = np.int8(0.0 if st[j] == 1.0 else why[j])


def _flat(value, shape):
    """Contiguous float64, length 1 when the value is the same for every point."""
    a = np.asarray(value, dtype=np.float64)
    if a.size == 1:
        return a.reshape(1).copy()
    return np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1)


def _pack(params: Params, wave, extras=(), rows=1):
    """Broadcast shape, flat fields, flat wave and extras, and empty (rows, size) outputs."""
    arrays = [np.asarray(getattr(params, name), dtype=np.float64) for name in _FLOAT_FIELDS]
    wave = np.asarray(wave, dtype=np.float64)
    extras = [np.asarray(e, dtype=np.float64) for e in extras]
    shape = np.broadcast_shapes(*(a.shape for a in arrays), wave.shape, *(e.shape for e in extras))
    size = int(np.prod(shape))
    fields = tuple(_flat(a, shape) for a in arrays)
    outputs = (
        np.empty((rows, size)),
        np.empty((rows, size), dtype=np.bool_),
        np.empty((rows, size), dtype=np.int64),
    )
    flat_extras = [_flat(e, shape) for e in extras]
    return shape, size, fields, _flat(wave, shape), flat_extras, outputs


def _solve(params: Params, wave, cost_ratio, lrc, fast) -> dict[str, Root]:
    extras = () if cost_ratio is None else (cost_ratio,)
    what = 2 if extras else (1 if lrc else 0)
    rows = what + 1
    shape, size, fields, wave, flat, (mach, ok, iters) = _pack(params, wave, extras, rows)
    ratio = flat[0] if flat else np.zeros(1)
    law = np.int64(params.law)
    if fast:
        fallback = np.empty(size, dtype=np.int8)
        _fast_kernel(fields, law, wave, ratio, size, what, mach, ok, iters, fallback)
        index = np.flatnonzero(fallback)
        if index.size:
            _fallback_kernel(fields, law, wave, ratio, index, fallback, what, mach, ok, iters)
    else:
        _kernel(fields, law, wave, ratio, size, what, mach, ok, iters)
    names = ("mrc", "lrc", "econ")[:rows]
    return {
        name: Root(mach[j].reshape(shape), ok[j].reshape(shape), iters[j].reshape(shape))
        for j, name in enumerate(names)
    }


def solve_mrc_lrc_econ(params: Params, wave, cost_ratio=None, *, lrc=True) -> dict[str, Root]:
    """MRC, LRC and (with `cost_ratio`) ECON roots, as `cruise.solve_speeds` returns them.

    `lrc=False` (and no cost ratio) solves MRC alone. The fast path solves every point; the
    points it cannot verify are re-solved by the robust path (`solver.py`'s algorithm).
    """
    return _solve(params, wave, cost_ratio, lrc, True)


def solve_mrc_lrc_econ_robust(params: Params, wave, cost_ratio=None, *, lrc=True):
    """`solve_mrc_lrc_econ` by the robust path alone (the same iterations as `solver.py`)."""
    return _solve(params, wave, cost_ratio, lrc, False)


@njit(parallel=True, **_JIT)
def _md_max_level_kernel(fields, law, wave, t0, d1, d2, size, mach, ok, iters):
    """`solver.solve_min_drag` and `solver.solve_max_level` per point. Outputs (2, size)."""
    for i in prange(size):
        p = _params_at(fields, law, i)
        w = _at(wave, i)
        mach_md = math.sqrt(p.k * math.sqrt(p.k_induced / p.cd0))
        m0, ok0, it0 = _newton_min_drag(p, w, 0.0, 0.5 * mach_md, M_HI, mach_md, True)
        start = m0 if ok0 else M_HI
        thrust = (_at(t0, i), _at(d1, i), _at(d2, i))
        m1, ok1, it1 = _newton_max_level(p, w, thrust, start, M_HI, M_HI, ok0)
        mach[0, i], ok[0, i], iters[0, i] = m0, ok0, it0
        mach[1, i], ok[1, i], iters[1, i] = m1, ok1, it0 + it1


def solve_min_drag_max_level(params: Params, wave, thrust) -> dict[str, Root]:
    """M_MD and the thrust-limited maximum level-flight Mach, as `solver.solve_min_drag` and
    `solver.solve_max_level` give them; `thrust` = (t0, d1, d2) of `cruise.thrust_coefficients`."""
    shape, size, fields, wave, thrust, (mach, ok, iters) = _pack(params, wave, thrust, 2)
    _md_max_level_kernel(fields, np.int64(params.law), wave, *thrust, size, mach, ok, iters)
    return {
        name: Root(mach[j].reshape(shape), ok[j].reshape(shape), iters[j].reshape(shape))
        for j, name in enumerate(("md", "max_level"))
    }


def fallback_mask(params: Params, wave, cost_ratio=None, *, lrc=True) -> np.ndarray:
    """Where the fast path hands a point to the robust path (for tests and diagnostics): 0 where
    it does not, else the stage that failed its checks (1 free MRC, 2 wave MRC, 3 LRC, 4 ECON)."""
    extras = () if cost_ratio is None else (cost_ratio,)
    what = 2 if extras else (1 if lrc else 0)
    shape, size, fields, wave, flat, (out, ok, iters) = _pack(params, wave, extras, what + 1)
    ratio = flat[0] if flat else np.zeros(1)
    fallback = np.empty(size, dtype=np.int8)
    _fast_kernel(fields, np.int64(params.law), wave, ratio, size, what, out, ok, iters, fallback)
    return fallback.reshape(shape)


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel of this module, including the
    robust fallback that only points failing the fast path's checks reach, so that no later
    call pays a compile. The first run on a machine takes a minute or two; later ones < 1 s."""
    from .cruise import build_model, conditions, cost_ratio, thrust_coefficients

    # the Prandtl–Glauert polar always takes the robust fallback, so it compiles that path too
    for prandtl_glauert in (False, True):
        model = build_model(
            conditions(weight_lb=[350000.0, 400000.0], prandtl_glauert=prandtl_glauert)
        )
        params, wave = model.params, model.cond.wave
        ratio = cost_ratio(model, np.array([0.0, 50.0]), "boeing")
        solve_mrc_lrc_econ(params, wave, ratio)
        solve_mrc_lrc_econ(params, wave, None, lrc=False)
    solve_mrc_lrc_econ_robust(params, wave, ratio)
    solve_min_drag_max_level(params, wave, thrust_coefficients(model))
