"""Fused numba kernel: MRC, LRC and ECON per point in one compiled, parallel pass (§3).

This runs exactly the algorithm of `solver.py` (safeguarded Newton–Raphson with a bracket, the
wave-free MRC root first, then onset cubic and the wave-drag root) one point at a time inside a
`numba.prange` loop, calling the same `register_jitable` objectives of `objective.py`, so the
two paths give the same roots, the same `converged` flags and the same iteration counts.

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
    lrc_residual,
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

    @njit(inline="always", error_model="numpy")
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


@njit(inline="always", error_model="numpy")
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


@njit(inline="always", error_model="numpy")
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


@njit(inline="always", error_model="numpy")
def _lrc_point(p, wave, mrc, mrc_ok, mrc_it):
    """`solver.solve_lrc` for one point."""
    start = mrc if mrc_ok else M_HI
    h_mrc, _, _ = cost_jet(start, p, wave)
    target = h_mrc / LRC_SAR_FRACTION
    guess = min(start * 1.03, M_HI)
    mach, ok, it = _newton_lrc(p, wave, target, start, M_HI, guess, mrc_ok)
    return mach, ok, mrc_it + it


@njit(inline="always", error_model="numpy")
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


@njit(parallel=True, **_JIT)
def _kernel(fields, law, wave, ratio, size, what, mach, ok, iters):
    """what: 0 = MRC only, 1 = MRC + LRC, 2 = MRC + LRC + ECON. Outputs are (3, size)."""
    for i in prange(size):
        p = _params_at(fields, law, i)
        w = _at(wave, i)
        m0, ok0, it0 = _mrc_point(p, w)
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


def _flat(value, shape):
    """Contiguous float64, length 1 when the value is the same for every point."""
    a = np.asarray(value, dtype=np.float64)
    if a.size == 1:
        return a.reshape(1).copy()
    return np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1)


def solve_mrc_lrc_econ(params: Params, wave, cost_ratio=None, *, lrc=True) -> dict[str, Root]:
    """MRC, LRC and (with `cost_ratio`) ECON roots, as `cruise.solve_speeds` returns them.

    `lrc=False` (and no cost ratio) solves MRC alone.
    """
    arrays = [np.asarray(getattr(params, name), dtype=np.float64) for name in _FLOAT_FIELDS]
    wave = np.asarray(wave, dtype=np.float64)
    extra = [] if cost_ratio is None else [np.asarray(cost_ratio, dtype=np.float64)]
    shape = np.broadcast_shapes(*(a.shape for a in arrays), wave.shape, *(a.shape for a in extra))
    size = int(np.prod(shape))
    fields = tuple(_flat(a, shape) for a in arrays)
    ratio = _flat(extra[0], shape) if extra else np.zeros(1)
    what = 2 if extra else (1 if lrc else 0)
    rows = what + 1
    mach = np.empty((rows, size))
    ok = np.empty((rows, size), dtype=np.bool_)
    iters = np.empty((rows, size), dtype=np.int64)
    _kernel(fields, np.int64(params.law), _flat(wave, shape), ratio, size, what, mach, ok, iters)
    names = ("mrc", "lrc", "econ")[:rows]
    return {
        name: Root(mach[j].reshape(shape), ok[j].reshape(shape), iters[j].reshape(shape))
        for j, name in enumerate(names)
    }
