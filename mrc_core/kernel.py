"""Fused numba kernel: MRC, LRC and ECON per point in one compiled, parallel pass (§3).

Two paths, one answer:

- The robust path runs exactly the algorithm of `solver.py` (safeguarded Newton–Raphson with a
  bracket: the wave-free MRC root first, then onset cubic and the wave-drag root) one point at a
  time in a `numba.prange` loop, calling the `register_jitable` objectives of `objective.py`:
  same roots, same `converged` flags, same iteration counts (`solve_mrc_lrc_econ_robust`).
- The fast path (`solve_mrc_lrc_econ`, `solve_mrc_lrc_econ_multi`) works on blocks of `_B`
  points (a `prange` over blocks, the block's parameters and state in rows of one small scratch
  array). Every Newton step is one pass over the block that evaluates the residual and applies
  the update in the same vectorised loop (AVX2 on this machine; state updates are blends, never
  conditional stores, which would become slow masked stores). A point whose step is ≤ TOLERANCE
  is frozen there (as numpy stops it), so a point's result does not depend on the other points
  of its block; a stage stops as soon as no point of the block is live, and once at most
  1/`_SPARSE` of the block is live, the passes step only those points (a compacted index list),
  so a few slow points do not cost the whole block further passes. Model solves (the wave-root
  start model, the ECON start model, the law (d) guess) are passes too: done per point they form
  one long latency chain of divisions. MRC uses g = H'/φ = ψ·s + s' (same root, φ > 0; ψ =
  φ'/φ), free of pow for an integer Lock exponent and with one division per evaluation, solved
  once with wave drag where the point has it (no wave-free solve first): from a polynomial model
  about the analytic wave-free guess (g linear there plus the wave term with x linear, its root
  bracketed from above) or a wave-free Newton step from it where wave drag is off there; a pass
  freezes a point once the quadratic-convergence estimate puts its next step below
  TOLERANCE/100, and the checks take that step and test it against TOLERANCE (the robust path's
  criterion). LRC (Halley, with the second derivative the evaluation gives anyway) and ECON
  (Newton) use φ(M)/φ(M_MRC) by a vectorisable series; LRC starts from the quadratic model about
  MRC, ECON from a cubic model of H'/φ(M_MRC) through MRC and the last LRC iterate (value and
  slope), solved for each cost ratio by a few model Newton passes. The values at M_HI and at
  the MRC root (s there to first order in the last Newton step, exact to its square) come from
  the MRC stage's evaluations and are shared by LRC and every ECON. Each point is then checked
  against what the robust path would do: converged (a step ≤ TOLERANCE), root inside the robust
  path's bracket (for the wave root: above the onset or lo, below the wave-free root (g_free < 0
  there) or M_HI; see `_mrc_block`), the bracket ends' residual signs clear of rounding, and no
  unusual case (Prandtl–Glauert, non-integer m, CI lost in rounding, ...). Where the residual at
  M_HI clearly keeps the sign it has at the bracket's other end (no wave-free root below M_HI
  without wave drag; LRC or ECON beyond M_HI), the fast path itself reports MRC, LRC or ECON as
  not converged (NaN, as the robust path's bracket check would, with the MRC iterations). Points
  that fail a check are re-solved by the robust path: everything where MRC failed (numpy's
  iteration counts then), LRC and every ECON from the fast MRC where LRC failed, and only the
  failing ECON rows otherwise — so MRC never depends on what else is solved, nor LRC and one
  cost ratio's ECON on the other cost ratios (which is why `solve_mrc_lrc_econ_multi` gives
  bitwise the single calls' roots). The flags are numpy's and the Mach agrees to ~1e-15 (LRC,
  whose residual is flat at the root: ~1e-14). Fast-path iteration counts are its own: per
  stage, the passes until that point's step was ≤ TOLERANCE (usually fewer than numpy's), summed
  as numpy sums them (LRC and ECON include MRC's); where the robust path solved LRC/ECON from
  the fast MRC, its count is added to the fast MRC count.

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
    min_drag_mach_free,
    min_drag_residual,
    mrc_residual,
    onset_residual,
    wave_bracket,
    wave_bracket_cubic,
)
from .solver import LRC_SAR_FRACTION, M_HI, MAX_ITERATIONS, TOLERANCE, Root

# numba's on-disk cache is keyed on this file alone, and compiled code freezes what it calls
# from other modules (the objectives, TOLERANCE, ...): a change there must change this file too,
# so the cached kernels are rebuilt. tests/test_kernel.py checks these digests (sha256[:16]).
COMPILED_FROM = {"objective.py": "d7959dae331cd029", "solver.py": "a0ef4bdd73ec16d4"}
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
    mach_md = min_drag_mach_free(p.k, p.k_induced, p.cd0)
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
def _robust_point(fields, law, wave, ratios, i, what, mach, ok, iters, redo_mrc, redo_lrc, econ):
    """The robust scalar path (exactly `solver.py`) for point i, written to the outputs: MRC if
    `redo_mrc` (else the outputs' MRC, the fast path's verified one, is the start of LRC and
    ECON), LRC if `redo_lrc`, and ECON row r where `econ[r]` (a row of flags per cost ratio)."""
    p = _params_at(fields, law, i)
    w = _at(wave, i)
    if redo_mrc:
        m0, ok0, it0 = _mrc_point(p, w)
        mach[0, i] = m0
        ok[0, i] = ok0
        iters[0, i] = it0
    else:
        m0, ok0, it0 = mach[0, i], ok[0, i], iters[0, i]
    if what >= 1 and redo_lrc:
        m1, ok1, it1 = _lrc_point(p, w, m0, ok0, it0)
        mach[1, i] = m1
        ok[1, i] = ok1
        iters[1, i] = it1
    if what >= 2:
        for r in range(ratios.shape[0]):
            if econ[r]:
                m2, ok2, it2 = _econ_point(p, w, _at(ratios[r], i), m0, ok0, it0)
                mach[2 + r, i] = m2
                ok[2 + r, i] = ok2
                iters[2 + r, i] = it2


@njit(parallel=True, **_JIT)
def _kernel(fields, law, wave, ratios, size, what, mach, ok, iters):
    """Robust path for every point. what: 0 = MRC, 1 = + LRC, 2 = + ECON (one row per ratio)."""
    every = np.ones(ratios.shape[0], dtype=np.bool_)
    for i in prange(size):
        _robust_point(fields, law, wave, ratios, i, what, mach, ok, iters, True, True, every)


# ---------------------------------------------------------------------------------------------
# Fast path: pow-free residuals, Newton in lockstep passes over blocks, per-point checks
# ---------------------------------------------------------------------------------------------

_B = 128
_MODEL_STEPS = 5
_MRC_STEPS = 8
_LRC_STEPS = 6
_ECON_MODEL_STEPS = 4
_ECON_STEPS = 8
_SPARSE = 4  # a stage steps only its live points once at most 1/_SPARSE of the block are
_MARGIN = 1e-9
_LRC_GAP = 1.0 / LRC_SAR_FRACTION - 1.0
_INV_HI = 1.0 / M_HI
_PHI_REF = 1.75  # 1 + a typical M_MRC: (1+M)/1.75 stays near 1 for law (d)
_FLAGS = {"contract"}
_FJ = {"error_model": "numpy", "cache": True, "nogil": True, "fastmath": _FLAGS}
_IL = {"inline": "always", "error_model": "numpy", "fastmath": _FLAGS}

# block rows
(
    _CD0,
    _KCK,
    _KIK,
    _C0,
    _EK,
    _FSK,
    _Z,
    _LM,
    _NN,
    _W,
    _LO,
    _M,
    _ITC,
    _ST,
    _GLO_FREE,
    _GHI_FREE,
    _ANCHOR,
    _ITW,
    _TOP_HI,
    _GLO_WAVE,
    _XLO,
    _WHY,
    _MMRC,
    _G1MRC,
    _SCALE,
    _IBASE,
    _TARGET,
    _ITL,
    _SHI,
    _GHI,
    _RHOHI,
    _ML,
    _VL,
    _AL,
    _LST,
    _IPHI,
    _CC,
    _K,
    _KI,
    _PG,
    _KC,
    _E,
    _SCALE_HI,
    _U,
    _BW,
    _ALM,
    _CM,
    _LEN,
    _DPREV,
    _CR,
    _B3,
    _C3,
    _DEL,
) = range(53)
_NROWS = 53


@njit(**_IL)
def _lock_pow(xp, m):
    xx = xp * xp
    pm2 = (
        1.0
        if m == 2.0
        else (xp if m == 3.0 else (xx if m == 4.0 else xx * (xp if m == 5.0 else xx)))
    )
    return pm2, pm2 * xp


@njit(**_IL)
def _gparts(mach, wave, cd0, kck, kik, c0, ek, fsk, z, m, nn, shift):
    """The terms of g = ψ·s + s' at one Mach (one division): the wave-free s, s', s'', the wave
    drag's additions to them (0 where x ≤ 0 or `wave` is 0), ψ, ψ', x, x', z·m·x^(m−1)·x'·M
    and 1/M."""
    ms = mach + shift
    r = 1.0 / (mach * ms)
    inv = ms * r
    q = mach * r
    inv2 = inv * inv
    s = cd0 * mach + kck * inv + kik * inv2 * inv
    s1 = cd0 - kck * inv2 - 3.0 * kik * inv2 * inv2
    s2 = 2.0 * kck * inv2 * inv + 12.0 * kik * inv2 * inv2 * inv
    x = mach - c0 + ek * inv2 + fsk * inv
    x1 = 1.0 - 2.0 * ek * inv2 * inv - fsk * inv2
    x2 = 6.0 * ek * inv2 * inv2 + 2.0 * fsk * inv2 * inv
    on = (x > 0.0) & (wave > 0.0)
    xp = x if on else 0.0
    zw = z if on else 0.0
    pm2, pm1 = _lock_pow(xp, m)
    zm = zw * m
    bound = zm * pm1 * x1 * mach
    ds = zw * pm1 * xp * mach
    ds1 = zw * pm1 * xp + bound
    ds2 = zm * ((m - 1.0) * pm2 * x1 * x1 * mach + pm1 * x2 * mach + 2.0 * pm1 * x1)
    psi = nn * q
    return s, s1, s2, ds, ds1, ds2, psi, -psi * q, x, x1, bound, inv


@njit(**_IL)
def _geval(mach, wave, cd0, kck, kik, c0, ek, fsk, z, m, nn, shift):
    """g = ψ·s + s', g', s, s', ψ, x, x', 1/M (one division)."""
    s, s1, s2, ds, ds1, ds2, psi, psi1, x, x1, _, inv = _gparts(
        mach, wave, cd0, kck, kik, c0, ek, fsk, z, m, nn, shift
    )
    s += ds
    s1 += ds1
    s2 += ds2
    return psi * s + s1, psi1 * s + psi * s1 + s2, s, s1, psi, x, x1, inv


@njit(**_IL)
def _block_rows(sc):
    """The block's per-point parameter rows and wave flag, in `_geval`'s order (`_g_at`)."""
    return (
        sc[_CD0],
        sc[_KCK],
        sc[_KIK],
        sc[_C0],
        sc[_EK],
        sc[_FSK],
        sc[_Z],
        sc[_LM],
        sc[_NN],
        sc[_W],
    )


@njit(**_IL)
def _g_at(mach, wave, j, rows, shift):
    """`_geval` at one Mach for point j of the block's rows (`_block_rows`)."""
    cd0, kck, kik, c0, ek, fsk, z, lm, nn, _ = rows
    return _geval(
        mach, wave, cd0[j], kck[j], kik[j], c0[j], ek[j], fsk[j], z[j], lm[j], nn[j], shift
    )


@njit(**_IL)
def _split_at(mach, j, rows, shift):
    """g without and with wave drag at one Mach for point j (one evaluation): gf, gf', g, g',
    x, x', the free and full scales |ψ·s| + |s'|, z·m·x^(m−1)·x'·M (a lower bound of g − gf
    at any faster Mach, see `_mrc_block`), and s, s' without and with wave drag."""
    cd0, kck, kik, c0, ek, fsk, z, lm, nn, _ = rows
    s, s1, s2, ds, ds1, ds2, psi, psi1, x, x1, bound, _ = _gparts(
        mach, 1.0, cd0[j], kck[j], kik[j], c0[j], ek[j], fsk[j], z[j], lm[j], nn[j], shift
    )
    gf, gf1 = psi * s + s1, psi1 * s + psi * s1 + s2
    free_scale = abs(psi * s) + abs(s1)
    sw, sw1, sw2 = s + ds, s1 + ds1, s2 + ds2
    g, g1 = psi * sw + sw1, psi1 * sw + psi * sw1 + sw2
    full_scale = abs(psi * sw) + abs(sw1)
    return gf, gf1, g, g1, x, x1, free_scale, full_scale, bound, s, s1, sw, sw1


@njit(**_IL)
def _rho_series(r, nn):
    """r^nn without pow, for r near 1: log r = 2·atanh(y), y = (r−1)/(r+1), by its series to
    y^25 (relative error < 1e-17 for |y| ≤ 0.25), exp by a Taylor series (to u^10) of a
    sixteenth of nn·log r, squared four times; both polynomials by Estrin's scheme (short
    dependency chains: this runs once per point and pass)."""
    y = (r - 1.0) / (r + 1.0)
    y2 = y * y
    y4 = y2 * y2
    y8 = y4 * y4
    a0 = 1.0 + y2 * (1.0 / 3.0)
    a1 = 1.0 / 5.0 + y2 * (1.0 / 7.0)
    a2 = 1.0 / 9.0 + y2 * (1.0 / 11.0)
    a3 = 1.0 / 13.0 + y2 * (1.0 / 15.0)
    a4 = 1.0 / 17.0 + y2 * (1.0 / 19.0)
    a5 = 1.0 / 21.0 + y2 * (1.0 / 23.0)
    b0 = a0 + y4 * a1
    b1 = a2 + y4 * a3
    b2 = a4 + y4 * a5
    atanh_over_y = (b0 + y8 * b1) + (y8 * y8) * (b2 + y8 * (1.0 / 25.0))
    u = 0.125 * nn * y * atanh_over_y
    u2 = u * u
    u4 = u2 * u2
    e0 = 1.0 + u
    e1 = 1.0 / 2.0 + u * (1.0 / 6.0)
    e2 = 1.0 / 24.0 + u * (1.0 / 120.0)
    e3 = 1.0 / 720.0 + u * (1.0 / 5040.0)
    e4 = 1.0 / 40320.0 + u * (1.0 / 362880.0)
    ex = (e0 + u2 * e1) + u4 * (e2 + u2 * e3) + (u4 * u4) * (e4 + u2 * (1.0 / 3628800.0))
    ex = ex * ex
    ex = ex * ex
    ex = ex * ex
    return ex * ex


@njit(**_FJ)
def _load(src, dst, i0, nb):
    if src.shape[0] == 1:
        v = src[0]
        for j in range(nb):
            dst[j] = v
    else:
        for j in range(nb):
            dst[j] = src[i0 + j]


@njit(**_IL)
def _compact(state, nb, idx, cnt):
    """The live points (state 0) of the block (cnt < 0) or of idx[:cnt], into idx: their count."""
    out = 0
    if cnt < 0:
        for j in range(nb):
            if state[j] == 0.0:
                idx[out] = j
                out += 1
    else:
        for t in range(cnt):
            j = idx[t]
            if state[j] == 0.0:
                idx[out] = j
                out += 1
    return out


@njit(**_IL)
def _mrc_step(j, it, shift, mm, itw, dprev, rows):
    x = mm[j]
    g, g1, _, _, _, _, _, _ = _g_at(x, rows[9][j], j, rows, shift)
    d = g / g1
    live = itw[j] == 0.0
    # done once the next step, C·d² with C = |d|/d_prev² (quadratic convergence), is predicted
    # below TOLERANCE/100: `_mrc_block`'s checks take that step and test it against TOLERANCE
    ad = abs(d)
    dp = dprev[j]
    conv = (ad <= TOLERANCE) | ((ad <= 1e-6) & (ad * ad * ad <= 1e-2 * TOLERANCE * dp * dp))
    lf = 1.0 if live else 0.0
    mm[j] = x - d * lf
    dprev[j] = dp * (1.0 - lf) + ad * lf
    itw[j] = itw[j] + it * (1.0 if (live & conv) else 0.0)
    return 1 if (live & (not conv)) else 0


@njit(**_IL)
def _mrc_pass(sc, nb, it, shift, idx, cnt):
    """One Newton step on g (wave drag where the point has it and x > 0) on the live points
    (itw 0): the block (cnt < 0) or the compacted idx[:cnt]. Returns how many are still live."""
    mm, itw, dprev = sc[_M], sc[_ITW], sc[_DPREV]
    rows = _block_rows(sc)
    pending = 0
    if cnt < 0:
        for j in range(nb):
            pending += _mrc_step(j, it, shift, mm, itw, dprev, rows)
    else:
        for t in range(cnt):
            pending += _mrc_step(idx[t], it, shift, mm, itw, dprev, rows)
    return pending


@njit(**_IL)
def _lrc_step(j, it, shift, use_rho, mm, itl, target, ibase, ml, vl, al, rows):
    x = mm[j]
    g, g1, s, _, psi, _, _, _ = _g_at(x, rows[9][j], j, rows, shift)
    rho = _rho_series((x + shift) * ibase[j], rows[8][j]) if use_rho else 1.0
    # Halley on F = ρ·s − target: F' = ρ·g, F'' = ρ·(ψ·g + g') (no further evaluation)
    f1 = rho * g
    f2 = rho * (psi * g + g1)
    gap = rho * s - target[j]
    f1f1 = f1 * f1
    den = f1f1 - 0.5 * gap * f2  # Halley's F'² − F·F''/2; Newton's F'² unless within 2× of it
    d = gap * f1 / (den if ((den > 0.5 * f1f1) & (den < 2.0 * f1f1)) else f1f1)
    live = itl[j] == 0.0
    conv = abs(d) <= TOLERANCE
    mm[j] = x - d * (1.0 if live else 0.0)
    # for the ECON start model: H'/φ_MRC and its slope at the last Mach evaluated while live
    # (exact blends: a frozen point keeps them, whatever further passes its block runs)
    lf = 1.0 if live else 0.0
    ml[j] = ml[j] * (1.0 - lf) + x * lf
    vl[j] = vl[j] * (1.0 - lf) + f1 * lf
    al[j] = al[j] * (1.0 - lf) + f2 * lf
    itl[j] = itl[j] + it * (1.0 if (live & conv) else 0.0)
    return 1 if (live & (not conv)) else 0


@njit(**_IL)
def _lrc_pass(sc, nb, it, shift, use_rho, idx, cnt):
    """One LRC step (as `_mrc_pass`, state itl)."""
    mm, itl, target, ibase = sc[_M], sc[_ITL], sc[_TARGET], sc[_IBASE]
    ml, vl, al = sc[_ML], sc[_VL], sc[_AL]
    rows = _block_rows(sc)
    pending = 0
    if cnt < 0:
        for j in range(nb):
            pending += _lrc_step(j, it, shift, use_rho, mm, itl, target, ibase, ml, vl, al, rows)
    else:
        for t in range(cnt):
            j = idx[t]
            pending += _lrc_step(j, it, shift, use_rho, mm, itl, target, ibase, ml, vl, al, rows)
    return pending


@njit(**_IL)
def _econ_step(j, it, shift, use_rho, mm, itl, cc, ibase, rows):
    x = mm[j]
    g, g1, _, _, psi, _, _, inv = _g_at(x, rows[9][j], j, rows, shift)
    rho = _rho_series((x + shift) * ibase[j], rows[8][j]) if use_rho else 1.0
    ci2 = cc[j] * inv * inv
    d = (rho * g - ci2) / (rho * (psi * g + g1) + 2.0 * ci2 * inv)
    live = itl[j] == 0.0
    conv = abs(d) <= TOLERANCE
    mm[j] = x - d * (1.0 if live else 0.0)
    itl[j] = itl[j] + it * (1.0 if (live & conv) else 0.0)
    return 1 if (live & (not conv)) else 0


@njit(**_IL)
def _econ_pass(sc, nb, it, shift, use_rho, idx, cnt):
    """One ECON Newton step (as `_mrc_pass`, state itl)."""
    mm, itl, cc, ibase = sc[_M], sc[_ITL], sc[_CC], sc[_IBASE]
    rows = _block_rows(sc)
    pending = 0
    if cnt < 0:
        for j in range(nb):
            pending += _econ_step(j, it, shift, use_rho, mm, itl, cc, ibase, rows)
    else:
        for t in range(cnt):
            j = idx[t]
            pending += _econ_step(j, it, shift, use_rho, mm, itl, cc, ibase, rows)
    return pending


@njit(**_IL)
def _mrc_block(sc, nb, law, shift, use_rho, shared_polar, idx):
    """MRC of the block's points (rows loaded): row _M, _ST (1 verified), _ITC, _WHY.

    One Newton solve of g with wave drag (where the point has it) from a model start, then
    checks that the robust path (wave-free root F first, then the wave root below it) gives
    this root: a root R with x(R) < 0 is F; one with x(R) > 0, x'(R) > 0 (x' grows with M for
    e, f ≥ 0) and g_free(R) < 0 lies below F where x(F) > x(R) > 0, so the robust path takes
    the wave branch, and g_wave(F) ≥ z·m·x(R)^(m−1)·x'(R)·R > 0 closes its bracket from above
    (or g_wave(M_HI) > 0 where F lies beyond M_HI); the onset and lower-end checks are those
    of the robust bracket. Like the robust path's bracketed Newton, the checks take g_free to
    change sign once on [lo, M_HI] and g_wave once in the robust wave bracket. A point without
    wave drag whose g_free < 0 at both ends is reported not converged without a solve (the
    robust path's bracket check fails there)."""
    kk, cd0, ki, kc, pg, c0, ee = sc[_K], sc[_CD0], sc[_KI], sc[_KC], sc[_PG], sc[_C0], sc[_E]
    kck, kik, ek, fsk, lm, nn, ww = sc[_KCK], sc[_KIK], sc[_EK], sc[_FSK], sc[_LM], sc[_NN], sc[_W]
    lo, mm, itc, st, why = sc[_LO], sc[_M], sc[_ITC], sc[_ST], sc[_WHY]
    itw, glo_f, glo_w, xlo, dprev = sc[_ITW], sc[_GLO_FREE], sc[_GLO_WAVE], sc[_XLO], sc[_DPREV]
    ghi_f, shi_f, top_hi = sc[_GHI_FREE], sc[_SCALE_HI], sc[_TOP_HI]
    s_hi, g_hi, s_mrc, g1_mrc, scale = sc[_SHI], sc[_GHI], sc[_TARGET], sc[_G1MRC], sc[_SCALE]
    rows = _block_rows(sc)
    anchor, u_row, bw_row, al_row, c_row, len_row = (
        sc[_ANCHOR],
        sc[_U],
        sc[_BW],
        sc[_ALM],
        sc[_CM],
        sc[_LEN],
    )
    # ---- parameters; the analytic wave-free guess (A4; A9 with one pass of the local exponent
    # n·M/(1+M) of (1+M)^n), the anchor of the start model
    r3 = math.sqrt(math.sqrt(3.0))
    if shared_polar:  # √(K/C_D0) once for the block (row _U is scratch until the model)
        root_ratio = math.sqrt(ki[0] / cd0[0])
        for j in range(nb):
            u_row[j] = root_ratio
    else:
        for j in range(nb):
            u_row[j] = math.sqrt(ki[j] / cd0[j])
    for j in range(nb):
        k = kk[j]
        md = math.sqrt(k * u_row[j])
        lo[j] = 0.5 * md
        anchor[j] = r3 * md
        m = lm[j]
        m_ok = (m == 2.0) | (m == 3.0) | (m == 4.0) | (m == 5.0) | (m == 6.0)
        good = (pg[j] == 0.0) & m_ok & (cd0[j] > 0.0) & (ki[j] > 0.0) & (k > 0.0)
        good = good & (ee[j] >= 0.0) & (fsk[j] >= 0.0) & (nn[j] >= 0.0)
        st[j] = 1.0 if good else 0.0
        why[j] = 0.0 if good else 1.0
        kck[j] = kc[j] * k
        kik[j] = ki[j] * k * k
        ek[j] = ee[j] * k
    if law == 2:
        for j in range(nb):
            n = nn[j]
            anchor[j] = math.sqrt(math.sqrt((3.0 - n) / (1.0 + n))) * 2.0 * lo[j]
    elif law == 3:
        for j in range(nb):
            n = nn[j]
            g = anchor[j]
            ratio = (3.0 * (1.0 + g) - n * g) / ((1.0 + g) + n * g)
            anchor[j] = math.sqrt(math.sqrt(ratio)) * 2.0 * lo[j]
    for j in range(nb):
        anchor[j] = min(anchor[j], M_HI)
        nn[j] = nn[j] if use_rho else 0.0
    # ---- the robust brackets' ends (lo, M_HI) and the start: the wave model where wave drag
    # is on at the anchor (W·u^p + a·u = c, as below), else a wave-free Newton step
    for j in range(nb):
        gfl, _, gl, _, xl, _, _, full_l, _, _, _, _, _ = _split_at(lo[j], j, rows, shift)
        has_wave = ww[j] > 0.0
        glo_f[j] = gfl
        glo_w[j] = (gl if has_wave else gfl) + _MARGIN * full_l
        xlo[j] = xl
        gfh, _, gh, _, _, _, free_h, full_h, _, sfh, _, sh, _ = _split_at(M_HI, j, rows, shift)
        ghi_f[j] = gfh
        shi_f[j] = free_h
        top_hi[j] = gh - _MARGIN * full_h
        s_hi[j] = sh if has_wave else sfh  # for LRC and ECON
        g_hi[j] = gh if has_wave else gfh
        a = anchor[j]
        gf, gf1, ga, _, xa, x1a, _, _, _, _, _, _, _ = _split_at(a, j, rows, shift)
        gw = ga - gf
        mm[j] = a - gf / gf1
        # the model: g ≈ gf + gf'·(M − a) + gw·u^p with x linear, u = x/x(a), p = m − 1
        al = gf1 * xa / x1a
        c = al - gf
        regular = has_wave & (xa > 0.0) & (x1a > 0.0) & (gw > 0.0) & (al > 0.0) & (c > 0.0)
        p = lm[j] - 1.0
        y = min(c / gw, 1.0) if regular else 1.0
        # an upper bound of y^(1/p) (y <= 1): y, √y, y^(1/4), y^(1/4), y^(1/8)
        r2 = math.sqrt(y)
        r4 = math.sqrt(r2)
        up = y if p == 1.0 else (r2 if p == 2.0 else (r4 if p <= 4.0 else math.sqrt(r4)))
        u_row[j] = min(up, c / al) if regular else -1.0
        bw_row[j] = gw if regular else 0.0
        al_row[j] = al if regular else 1.0
        c_row[j] = c if regular else 1.0
        len_row[j] = xa / x1a if regular else 0.0
        # no wave drag and no root below M_HI: the robust path reports not converged
        none = (not has_wave) & (gfl < 0.0) & (gfh < -_MARGIN * free_h)
        itw[j] = 0.0 if ((st[j] == 1.0) & (not none)) else -1.0
        dprev[j] = 0.0
    for _ in range(_MODEL_STEPS):  # passes: the steps of one point form a latency chain
        for j in range(nb):
            u = u_row[j]
            p = lm[j] - 1.0
            uu = u * u
            up1 = (
                1.0
                if p == 1.0
                else (u if p == 2.0 else (uu if p == 3.0 else uu * (u if p == 4.0 else uu)))
            )
            bw = bw_row[j]
            al = al_row[j]
            u_row[j] = u - (bw * up1 * u + al * u - c_row[j]) / (p * bw * up1 + al)
    for j in range(nb):
        a = anchor[j]
        m0 = a - len_row[j] * (1.0 - min(max(u_row[j], 0.0), 1.0))
        use_model = (u_row[j] >= 0.0) & (bw_row[j] > 0.0) & (m0 > lo[j]) & (m0 < a)
        mm[j] = m0 if use_model else mm[j]
    cnt = -1
    for it in range(1, _MRC_STEPS + 1):
        pending = _mrc_pass(sc, nb, float(it), shift, idx, cnt)
        if pending == 0:
            break
        if _SPARSE * pending <= nb:  # few points left: step only those
            cnt = _compact(itw, nb, idx, cnt)
    # ---- checks (see the docstring)
    for j in range(nb):
        x = mm[j]
        split = _split_at(x, j, rows, shift)
        gf, gf1, g, g1, xr, x1r, free_r, full_r, bound, sf, sf1, sw, sw1 = split
        has_wave = ww[j] > 0.0
        # the last Newton step (the passes freeze a point once it is predicted ≤ TOLERANCE)
        d = g / g1 if has_wave else gf / gf1
        conv = (itw[j] > 0.0) & (abs(d) <= TOLERANCE)
        mm[j] = x - d
        # for LRC and ECON: s at the root (to first order in d: exact to ~d²), g' and the scale
        s_mrc[j] = (sw - sw1 * d) if has_wave else (sf - sf1 * d)
        g1_mrc[j] = g1 if has_wave else gf1
        scale[j] = full_r if has_wave else free_r
        inside = conv & (x > lo[j]) & (x < M_HI) & (glo_f[j] < 0.0)
        free_exists = ghi_f[j] > _MARGIN * shi_f[j]
        beyond = ghi_f[j] < -_MARGIN * shi_f[j]
        free_good = inside & free_exists & ((not has_wave) | (xr < -1e-12))
        none = (not has_wave) & (glo_f[j] < 0.0) & beyond
        # wave root: below F (or F beyond M_HI), the bracket closed from above
        below_free = free_exists & (gf < -_MARGIN * free_r) & (bound > _MARGIN * full_r)
        top = below_free | (beyond & (top_hi[j] > 0.0))
        disc = max(4.0 * c0[j] * c0[j] - 12.0 * fsk[j], 0.0)
        m_star = (2.0 * c0[j] + math.sqrt(disc)) / 6.0
        cubic = ((m_star - c0[j]) * m_star + fsk[j]) * m_star + ek[j]
        dips = (m_star < x) & (cubic < 0.0)
        dips_known = (m_star < x) | (cubic >= 0.0)  # robust: m_star < start (> x), cubic < 0
        onset_above_lo = dips & ((lo[j] < m_star) | (xlo[j] < 0.0))
        low_sign = onset_above_lo | (glo_w[j] < 0.0)
        wave_good = has_wave & inside & (xr > 1e-12) & (x1r > 0.0) & top
        wave_good = wave_good & dips_known & low_sign
        valid = st[j] == 1.0
        good = valid & (free_good | wave_good)
        none = valid & none
        failed = 0.0 if (good | none | (not valid)) else (2.0 if (has_wave & (xr > 0.0)) else 1.0)
        why[j] = why[j] + failed
        st[j] = 1.0 if good else 0.0
        itc[j] = itw[j] + 1.0 if good else 0.0


@njit(parallel=True, **_FJ)
def _fast_kernel(fields, law, wave, ratios, size, what, mach, ok, iters, stage, econ_fail):
    """Fast path over blocks of _B points. stage[i]: 0 verified, 1 free MRC, 2 wave MRC,
    3 LRC failed a check; econ_fail[k, i] where ECON k failed (MRC, LRC verified)."""
    nblock = (size + _B - 1) // _B
    shift = 1.0 if law == 3 else 0.0
    use_rho = law == 2 or law == 3
    nratio = ratios.shape[0]
    shared_polar = fields[1].shape[0] == 1 and fields[2].shape[0] == 1  # C_D0 and K
    shared_n = fields[10].shape[0] == 1
    for c in prange(nblock):
        i0 = c * _B
        nb = min(_B, size - i0)
        sc = np.empty((_NROWS, _B))
        idx = np.empty(_B, dtype=np.int64)
        _load(fields[0], sc[_K], i0, nb)
        _load(fields[1], sc[_CD0], i0, nb)
        _load(fields[2], sc[_KI], i0, nb)
        _load(fields[3], sc[_KC], i0, nb)
        _load(fields[4], sc[_PG], i0, nb)
        _load(fields[5], sc[_C0], i0, nb)
        _load(fields[6], sc[_E], i0, nb)
        _load(fields[7], sc[_FSK], i0, nb)
        _load(fields[8], sc[_Z], i0, nb)
        _load(fields[9], sc[_LM], i0, nb)
        _load(fields[10], sc[_NN], i0, nb)
        _load(wave, sc[_W], i0, nb)
        nn = sc[_NN]
        mm, itc, st, why = sc[_M], sc[_ITC], sc[_ST], sc[_WHY]
        _mrc_block(sc, nb, law, shift, use_rho, shared_polar, idx)
        for j in range(nb):
            good = st[j] == 1.0
            mach[0, i0 + j] = mm[j] if good else math.nan
            ok[0, i0 + j] = good
            iters[0, i0 + j] = np.int64(itc[j])
        if what >= 1:
            m_mrc, g1_mrc, scale, ibase, target, itl = (
                sc[_MMRC],
                sc[_G1MRC],
                sc[_SCALE],
                sc[_IBASE],
                sc[_TARGET],
                sc[_ITL],
            )
            s_hi, g_hi_w, rho_hi, ml_r, vl_r, al_r, lst = (
                sc[_SHI],
                sc[_GHI],
                sc[_RHOHI],
                sc[_ML],
                sc[_VL],
                sc[_AL],
                sc[_LST],
            )
            # s and g' at MRC and the values at M_HI are _mrc_block's (its checks' evaluation)
            for j in range(nb):
                good = st[j] == 1.0
                x = mm[j] if good else 0.9
                m_mrc[j] = x
                s = target[j] if good else 1.0
                g1 = g1_mrc[j] if good else 1.0
                ib = 1.0 / (x + shift)
                ibase[j] = ib
                target[j] = s / LRC_SAR_FRACTION
                guess = min(x + math.sqrt(2.0 * _LRC_GAP * s / g1), M_HI)
                mm[j] = guess if guess > x else min(1.03 * x, M_HI)
                itl[j] = 0.0 if good else -1.0
                rho_hi[j] = _rho_series((M_HI + shift) * ib, nn[j]) if use_rho else 1.0
                ml_r[j] = x
                vl_r[j] = 0.0
                al_r[j] = g1
            cnt = -1
            for it in range(1, _LRC_STEPS + 1):
                if use_rho:
                    pending = _lrc_pass(sc, nb, float(it), shift, True, idx, cnt)
                else:
                    pending = _lrc_pass(sc, nb, float(it), shift, False, idx, cnt)
                if pending == 0:
                    break
                if _SPARSE * pending <= nb:
                    cnt = _compact(itl, nb, idx, cnt)
            for j in range(nb):
                x = mm[j]
                mrc_ok = st[j] == 1.0
                gap_hi = rho_hi[j] * s_hi[j] - target[j]
                good = mrc_ok & (itl[j] > 0.0) & (x > m_mrc[j])
                good = good & (x < M_HI) & (gap_hi > _MARGIN * target[j])
                # LRC beyond M_HI: no sign change in the robust bracket [M_MRC, M_HI]
                beyond = mrc_ok & (gap_hi < -_MARGIN * target[j])
                mach[1, i0 + j] = x if good else math.nan
                ok[1, i0 + j] = good
                iters[1, i0 + j] = np.int64(itc[j] + (itl[j] if good else 0.0))
                # ECON start model state: 1 from the LRC point, 2 linear, 0 no ECON fast
                lst[j] = 1.0 if good else (2.0 if beyond else 0.0)
                why[j] = why[j] + (3.0 if (mrc_ok & (not good) & (not beyond)) else 0.0)
        if what >= 2:
            iphi, cc = sc[_IPHI], sc[_CC]
            if law == 3:  # 1/φ(M_MRC) = (1+M)^−n as (1.75/(1+M))^n·1.75^−n, both series near 1
                ref_n = _rho_series(1.0 / _PHI_REF, nn[0])  # for n shared by the block
                for j in range(nb):
                    n = nn[j]
                    ref = ref_n if shared_n else _rho_series(1.0 / _PHI_REF, n)
                    iphi[j] = _rho_series(_PHI_REF * ibase[j], n) * ref
            elif use_rho:
                for j in range(nb):
                    iphi[j] = ibase[j] ** nn[j]
            else:
                for j in range(nb):
                    iphi[j] = 1.0
            crow, b_row, c3_row, del_row = sc[_CR], sc[_B3], sc[_C3], sc[_DEL]
            for r in range(nratio):
                _load(ratios[r], crow, i0, nb)
                live = 0  # points with an ECON solve (MRC verified, cost ratio not 0)
                for j in range(nb):
                    crj = crow[j]
                    active = (lst[j] != 0.0) & (crj != 0.0)
                    itl[j] = 0.0 if active else -1.0
                    live += 1 if active else 0
                    x0 = m_mrc[j]
                    ccj = crj * iphi[j]
                    cc[j] = ccj
                    a = g1_mrc[j]
                    # model of H'/φ_MRC about MRC: a·δ + b·δ² + c·δ³ through the LRC point
                    # (value and slope at the last Mach the LRC solve evaluated)
                    dl = ml_r[j] - x0
                    use_l = (lst[j] == 1.0) & (dl > 0.0)
                    dl = dl if use_l else 1.0
                    idl = 1.0 / dl
                    r1 = (vl_r[j] - a * dl) * (idl * idl)  # b + c·dl
                    r2 = (al_r[j] - a) * idl  # 2b + 3c·dl
                    c3 = (r2 - 2.0 * r1) * idl
                    b_row[j] = r1 - c3 * dl if use_l else 0.0
                    c3_row[j] = c3 if use_l else 0.0
                    del_row[j] = ccj / (x0 * x0 * a)
                # no solve at all (CI 0 throughout the block, say), or only a few points'
                passes = _ECON_MODEL_STEPS if live > 0 else 0
                for _ in range(passes):  # Newton on the model, as passes
                    for j in range(nb):
                        delta = del_row[j]
                        ccj = cc[j]
                        b = b_row[j]
                        c3 = c3_row[j]
                        a = g1_mrc[j]
                        xm = m_mrc[j] + delta
                        xm3 = xm * xm * xm
                        h = ((c3 * delta + b) * delta + a) * delta
                        h1 = (3.0 * c3 * delta + 2.0 * b) * delta + a
                        # Newton on h − ĉ/M², its step times M³/M³: one division
                        del_row[j] = delta - (h * xm3 - ccj * xm) / (h1 * xm3 + 2.0 * ccj)
                for j in range(nb):
                    x0 = m_mrc[j]
                    guess = min(x0 + del_row[j], M_HI)
                    mm[j] = guess if guess > x0 else min(1.02 * x0, M_HI)
                cnt = -1 if _SPARSE * live > nb else _compact(itl, nb, idx, -1)
                for it in range(1, (_ECON_STEPS if live > 0 else 0) + 1):
                    if use_rho:
                        pending = _econ_pass(sc, nb, float(it), shift, True, idx, cnt)
                    else:
                        pending = _econ_pass(sc, nb, float(it), shift, False, idx, cnt)
                    if pending == 0:
                        break
                    if _SPARSE * pending <= nb:
                        cnt = _compact(itl, nb, idx, cnt)
                row = 2 + r
                for j in range(nb):
                    crj = crow[j]
                    x = mm[j]
                    x0 = m_mrc[j]
                    slope_hi = rho_hi[j] * g_hi_w[j]
                    ci_hi = cc[j] * (_INV_HI * _INV_HI)
                    mrc_ok = lst[j] != 0.0
                    at_mrc = crj == 0.0
                    clear = cc[j] / (x0 * x0) > _MARGIN * scale[j]
                    excess_hi = slope_hi - ci_hi
                    good = (itl[j] > 0.0) & (x > x0) & (x < M_HI) & clear
                    good = good & (excess_hi > _MARGIN * max(abs(slope_hi), ci_hi))
                    beyond = clear & (excess_hi < -_MARGIN * max(abs(slope_hi), ci_hi))
                    good = mrc_ok & (at_mrc | good)
                    nonconv = mrc_ok & (not at_mrc) & beyond
                    mach[row, i0 + j] = (x0 if at_mrc else x) if good else math.nan
                    ok[row, i0 + j] = good
                    iters[row, i0 + j] = np.int64(
                        itc[j] + (0.0 if (at_mrc | (not good)) else itl[j])
                    )
                    econ_fail[r, i0 + j] = mrc_ok & (not good) & (not nonconv)
        for j in range(nb):
            stage[i0 + j] = np.int8(0.0 if ((st[j] == 1.0) & (why[j] == 0.0)) else why[j])


@njit(parallel=True, **_JIT)
def _fallback_kernel(fields, law, wave, ratios, index, stage, econ_fail, what, mach, ok, iters):
    """Robust path for the points in `index` (those the fast path did not verify): everything
    where MRC failed a check (stage 1, 2); LRC and every ECON from the fast MRC where LRC did
    (3); else only the ECON rows that failed. So MRC does not depend on `what`, nor LRC and one
    ECON row on the other cost ratios."""
    for t in prange(index.shape[0]):
        i = index[t]
        s = stage[i]
        econ = np.empty(ratios.shape[0], dtype=np.bool_)
        for r in range(ratios.shape[0]):
            econ[r] = s > 0 or econ_fail[r, i]
        redo_mrc = s == 1 or s == 2
        _robust_point(fields, law, wave, ratios, i, what, mach, ok, iters, redo_mrc, s > 0, econ)


def flat_read_only(value, shape, full=False):
    """Contiguous read-only float64, length 1 when the value is the same for every point (read-only
    throughout, so that every call has the same argument types: one compiled specialisation).
    `full`: the whole `shape` even then (a loop that reads every array at the point's index)."""
    a = np.asarray(value, dtype=np.float64)
    if a.size == 1 and not full:
        out = a.reshape(1).copy()
    else:
        out = np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1)
    out = out.view()
    out.flags.writeable = False
    return out


def _pack(params: Params, wave, extras=(), rows=1):
    """Broadcast shape, flat fields, flat wave and extras, and empty (rows, size) outputs."""
    arrays = [np.asarray(getattr(params, name), dtype=np.float64) for name in _FLOAT_FIELDS]
    wave = np.asarray(wave, dtype=np.float64)
    extras = [np.asarray(e, dtype=np.float64) for e in extras]
    shape = np.broadcast_shapes(*(a.shape for a in arrays), wave.shape, *(e.shape for e in extras))
    size = int(np.prod(shape))
    fields = tuple(flat_read_only(a, shape) for a in arrays)
    outputs = (
        np.empty((rows, size)),
        np.empty((rows, size), dtype=np.bool_),
        np.empty((rows, size), dtype=np.int64),
    )
    flat_extras = [flat_read_only(e, shape) for e in extras]
    return shape, size, fields, flat_read_only(wave, shape), flat_extras, outputs


def _ratio_rows(flat):
    """The flat cost ratios as one (count, 1 or size) array (a shared value stays length 1)."""
    if not flat:
        return np.zeros((0, 1))
    width = max(f.shape[0] for f in flat)
    rows = np.empty((len(flat), width))
    for r, f in enumerate(flat):
        rows[r] = f if f.shape[0] == width else f[0]
    return rows


def _run(params: Params, wave, cost_ratios, lrc, fast):
    """Solve; returns the shape, the (rows, size) outputs and the fast path's fallback codes."""
    cost_ratios = [] if cost_ratios is None else list(cost_ratios)
    what = 2 if cost_ratios else (1 if lrc else 0)
    rows = 2 + len(cost_ratios) if what == 2 else what + 1
    shape, size, fields, wave, flat, (mach, ok, iters) = _pack(params, wave, cost_ratios, rows)
    ratios = _ratio_rows(flat)
    law = np.int64(params.law)
    stage = np.zeros(size, dtype=np.int8)
    econ_fail = np.zeros((ratios.shape[0], size), dtype=np.bool_)
    if fast:
        _fast_kernel(fields, law, wave, ratios, size, what, mach, ok, iters, stage, econ_fail)
        need = stage > 0
        if econ_fail.shape[0]:
            need |= econ_fail.any(axis=0)
        index = np.flatnonzero(need)
        if index.size:
            _fallback_kernel(
                fields, law, wave, ratios, index, stage, econ_fail, what, mach, ok, iters
            )
    else:
        _kernel(fields, law, wave, ratios, size, what, mach, ok, iters)
    return shape, what, (mach, ok, iters), stage, econ_fail


def _roots(shape, outputs, row):
    mach, ok, iters = outputs
    return Root(mach[row].reshape(shape), ok[row].reshape(shape), iters[row].reshape(shape))


def _solve(params: Params, wave, cost_ratio, lrc, fast) -> dict[str, Root]:
    ratios = None if cost_ratio is None else [cost_ratio]
    shape, what, outputs, _, _ = _run(params, wave, ratios, lrc, fast)
    names = ("mrc", "lrc", "econ")[: what + 1]
    return {name: _roots(shape, outputs, j) for j, name in enumerate(names)}


def solve_mrc_lrc_econ(params: Params, wave, cost_ratio=None, *, lrc=True) -> dict[str, Root]:
    """MRC, LRC and (with `cost_ratio`) ECON roots, as `cruise.solve_speeds` returns them.

    `lrc=False` (and no cost ratio) solves MRC alone. The fast path solves every point; the
    points it cannot verify are re-solved by the robust path (`solver.py`'s algorithm).
    """
    return _solve(params, wave, cost_ratio, lrc, True)


def solve_mrc_lrc_econ_multi(params: Params, wave, cost_ratios, *, lrc=True) -> dict:
    """MRC and LRC once per point and ECON for every entry of `cost_ratios`, in one kernel pass:
    {"mrc": Root, "lrc": Root (if `lrc`), "econ": [Root per cost ratio]}. Each ECON Root is
    identical (bitwise) to `solve_mrc_lrc_econ(params, wave, cost_ratios[k])["econ"]`, and MRC
    and LRC to that call's (LRC is solved either way: it seeds the ECON start model)."""
    cost_ratios = list(cost_ratios)
    if not cost_ratios:
        return {**solve_mrc_lrc_econ(params, wave, None, lrc=lrc), "econ": []}
    shape, _, outputs, _, _ = _run(params, wave, cost_ratios, True, True)
    out = {"mrc": _roots(shape, outputs, 0)}
    if lrc:
        out["lrc"] = _roots(shape, outputs, 1)
    out["econ"] = [_roots(shape, outputs, 2 + r) for r in range(len(cost_ratios))]
    return out


def solve_mrc_lrc_econ_robust(params: Params, wave, cost_ratio=None, *, lrc=True):
    """`solve_mrc_lrc_econ` by the robust path alone (the same iterations as `solver.py`)."""
    return _solve(params, wave, cost_ratio, lrc, False)


def fallback_mask(params: Params, wave, cost_ratio=None, *, lrc=True) -> np.ndarray:
    """Where the fast path hands a point to the robust path (for tests and diagnostics): 0 where
    it does not, else the stage that failed its checks (1 free MRC, 2 wave MRC, 3 LRC, 4 ECON).
    Stages 1, 2 re-solve everything robustly; 3 LRC and ECON from the fast MRC; 4 ECON alone."""
    ratios = None if cost_ratio is None else [cost_ratio]
    shape, _, _, stage, econ_fail = _run(params, wave, ratios, lrc, True)
    if econ_fail.shape[0]:
        stage = np.where((stage == 0) & econ_fail.any(axis=0), np.int8(4), stage)
    return stage.reshape(shape)


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel of this module, of
    `fields_kernel` and of `envelope_kernel`, including the robust fallback that only points
    failing the fast path's checks reach, so that no later call pays a compile. The first run
    on a machine takes a few minutes; later ones < 1 s."""
    from .cruise import build_model, conditions, cost_ratio, evaluate_at_mach, thrust_coefficients
    from .envelope_kernel import solve_min_drag_max_level

    # the Prandtl–Glauert polar always takes the robust fallback, so it compiles that path too
    for prandtl_glauert in (False, True):
        model = build_model(
            conditions(weight_lb=[350000.0, 400000.0], prandtl_glauert=prandtl_glauert)
        )
        params, wave = model.params, model.cond.wave
        ratio = cost_ratio(model, np.array([0.0, 50.0]), "boeing")
        solve_mrc_lrc_econ(params, wave, ratio)
        solve_mrc_lrc_econ(params, wave, None, lrc=False)
        solve_mrc_lrc_econ_multi(params, wave, [ratio, 2.0 * ratio])
        evaluate_at_mach(model, np.array([0.8, 0.82]), backend="numba")  # `fields_kernel`
    solve_mrc_lrc_econ_robust(params, wave, ratio)
    solve_min_drag_max_level(params, wave, thrust_coefficients(model))  # `envelope_kernel`
