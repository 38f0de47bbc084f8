"""Vectorised, safeguarded Newton–Raphson for the cruise operating points (pure-numpy path).

The paper (§3, eq 31) solves the MRC condition by Newton–Raphson from the wave-drag-free
analytic MRC speed. This module does the same for every point of an array at once, keeping a
bracket [lo, hi] with a sign change so that a Newton step that leaves it is replaced by
bisection; a point whose bracket has no sign change, or that runs out of iterations, is returned
as NaN with `converged = False`. The compiled kernel (`kernel.py`) runs the same algorithm per
point; `tests/test_solver.py` checks the two agree.

Root search is on Mach in (0, M_HI]. MRC first solves the wave-drag-free condition; if wave drag
is active at that root (bracket x > 0), the root with wave drag lies between wave-drag onset and
the wave-free root, where the wave-drag branch of the condition holds.
"""

from typing import NamedTuple

import numpy as np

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

M_HI = 0.999  # upper end of every Mach search: the model is subsonic (eq 10 on the subsonic side)
TOLERANCE = 1e-12  # on Mach
MAX_ITERATIONS = 80
LRC_SAR_FRACTION = 0.99


class Root(NamedTuple):
    """Mach of an operating point, whether its solve converged, and the Newton iterations used."""

    mach: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


def newton_bracketed(
    residual, p, wave, aux, lo, hi, x0, active=None, tol=TOLERANCE, maxiter=MAX_ITERATIONS
) -> Root:
    """Safeguarded Newton–Raphson (eq 31) on `residual` within [lo, hi], elementwise.

    `residual(M, p, wave, aux)` returns (f, df/dM). Points where f(lo) and f(hi) share a sign, or
    that are not `active`, come back NaN and not converged.
    """
    lo, hi, x0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lo, hi, x0)))
    lo, hi = lo.copy(), hi.copy()
    f_lo, _ = residual(lo, p, wave, aux)
    f_hi, _ = residual(hi, p, wave, aux)
    running = (f_lo * f_hi <= 0.0) & (lo <= hi)
    if active is not None:
        running &= active
    orientation = np.where(f_hi >= 0.0, 1.0, -1.0)
    x = np.clip(x0, lo, hi)
    converged = np.zeros(x.shape, dtype=bool)
    iterations = np.zeros(x.shape, dtype=np.int64)
    for _ in range(maxiter):
        if not running.any():
            break
        f, df = residual(x, p, wave, aux)
        signed = orientation * f
        lo = np.where(running & (signed < 0.0), x, lo)
        hi = np.where(running & (signed > 0.0), x, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_newton = x - f / df
        inside = (x_newton >= lo) & (x_newton <= hi)
        small_step = inside & (np.abs(x_newton - x) <= tol)
        done = running & (small_step | (f == 0.0) | (hi - lo <= tol))
        x_new = np.where(inside | (f == 0.0), x_newton, 0.5 * (lo + hi))
        x = np.where(running, x_new, x)
        iterations += running
        converged |= done
        running &= ~done
    return Root(np.where(converged, x, np.nan), converged, iterations)


def free_mrc_guess(p: Params, mach_md):
    """Wave-drag-free analytic MRC Mach: A4 for laws (a)/(b), A9 for (c); law (d) uses A9 with the
    local exponent n·M/(1+M) of (1+M)^n, iterated three times (the paper's starting guess, §3)."""
    n = np.asarray(p.n, dtype=float)
    if p.law in (0, 1):
        return 3.0**0.25 * mach_md + 0.0 * n
    if p.law == 2:
        return ((3.0 - n) / (1.0 + n)) ** 0.25 * mach_md
    mach = 3.0**0.25 * mach_md
    for _ in range(3):
        n_eff = n * mach / (1.0 + mach)
        mach = ((3.0 - n_eff) / (1.0 + n_eff)) ** 0.25 * mach_md
    return mach


def onset_mach(p: Params, mach_free, fallback):
    """Mach at which wave drag starts below `mach_free` (largest root of the onset cubic, x = 0
    in eq 10).

    The cubic x·M² has its local minimum at M* = (2c0 + √(4c0² − 12 f√k))/6; where it dips
    below zero before `mach_free`, the onset lies in (M*, mach_free). Elsewhere wave drag is
    present at all speeds down to `fallback`, which is returned.
    """
    disc = np.maximum(4.0 * p.c0**2 - 12.0 * p.f_sqrt_k, 0.0)
    m_star = (2.0 * p.c0 + np.sqrt(disc)) / 6.0
    dips = (m_star < mach_free) & (wave_bracket_cubic(m_star, p) < 0.0)
    root = newton_bracketed(onset_residual, p, 1.0, 0.0, m_star, mach_free, mach_free, active=dips)
    return np.where(dips, np.maximum(root.mach, fallback), fallback), root.iterations


def wave_drag_branch(p: Params, free: Root):
    """Where the MRC with wave drag differs from the wave-free one (§3): wave drag (eq 10) is
    active at the wave-free root, or that root lies beyond M_HI (then wave drag may still bring
    one below)."""
    slope_at_top, _ = mrc_residual(np.full(np.shape(free.mach), M_HI), p, 0.0, 0.0)
    beyond = ~free.converged & (slope_at_top < 0.0)
    with np.errstate(invalid="ignore"):
        active = free.converged & (wave_bracket(free.mach, p) > 0.0)
    return active | beyond


def solve_mrc(p: Params, wave, condition=(mrc_residual, 0.0, 0.0), speed=1.0) -> Root:
    """Maximum-range-cruise Mach: maximum SAR (eq 23/29), honouring the wave-drag branch.

    `condition` = (residual, aux without wave drag, aux with wave drag) is solved for the speed
    variable v = `speed`·M: by default dH/dM in Mach; `polynomials.py` passes the paper's
    polynomials in v [m/s] with the speed of sound.
    """
    residual, aux_free, aux_wave = condition
    wave = np.asarray(wave, dtype=float)
    mach_md = min_drag_mach_free(p.k, p.k_induced, p.cd0)
    lo = 0.5 * mach_md
    tol = TOLERANCE * speed
    free = newton_bracketed(
        residual,
        p,
        0.0,
        aux_free,
        lo * speed,
        M_HI * speed,
        free_mrc_guess(p, mach_md) * speed,
        tol=tol,
    )
    free = Root(free.mach / speed, free.converged, free.iterations)
    needs_wave = (wave > 0.0) & wave_drag_branch(p, free)
    start = np.where(free.converged, free.mach, M_HI)
    lo_wave, onset_iterations = onset_mach(p, start, lo)
    with_wave = newton_bracketed(
        residual,
        p,
        1.0,
        aux_wave,
        lo_wave * speed,
        start * speed,
        start * speed,
        needs_wave,
        tol=tol,
    )
    with_wave = Root(with_wave.mach / speed, with_wave.converged, with_wave.iterations)
    return Root(
        np.where(needs_wave, with_wave.mach, free.mach),
        np.where(needs_wave, with_wave.converged, free.converged),
        free.iterations + np.where(needs_wave, onset_iterations + with_wave.iterations, 0),
    )


def solve_lrc(p: Params, wave, mrc: Root) -> Root:
    """Long-range-cruise Mach: the faster speed where SAR (eq 21) = 99 % of SAR at MRC."""
    start = np.where(mrc.converged, mrc.mach, M_HI)
    h_mrc, _, _ = cost_jet(start, p, wave)
    target = h_mrc / LRC_SAR_FRACTION
    guess = np.minimum(start * 1.03, M_HI)
    root = newton_bracketed(lrc_residual, p, wave, target, start, M_HI, guess, mrc.converged)
    return Root(root.mach, root.converged, mrc.iterations + root.iterations)


def solve_econ(p: Params, wave, mrc: Root, cost_ratio) -> Root:
    """ECON Mach: minimum of (fuel flow + time cost)/speed (eq 22 with a time cost);
    `cost_ratio` is ĉ of econ_residual."""
    cost_ratio = np.asarray(cost_ratio, dtype=float)
    start = np.where(mrc.converged, mrc.mach, M_HI)
    guess = np.minimum(start * 1.02, M_HI)
    # where the ECON slope is already ≥ 0 at MRC (CI = 0, or a CI so small that it is lost in
    # rounding), ECON is MRC
    slope_at_mrc, _ = econ_residual(start, p, wave, cost_ratio)
    at_mrc = mrc.converged & ((cost_ratio == 0.0) | (slope_at_mrc >= 0.0))
    root = newton_bracketed(
        econ_residual, p, wave, cost_ratio, start, M_HI, guess, mrc.converged & ~at_mrc
    )
    return Root(
        np.where(at_mrc, mrc.mach, root.mach),
        at_mrc | root.converged,
        mrc.iterations + root.iterations,
    )


def solve_min_drag(p: Params, wave) -> Root:
    """Minimum-drag Mach M_MD (dD/dM = 0), from the wave-drag-free analytic value (A4)."""
    mach_md = min_drag_mach_free(p.k, p.k_induced, p.cd0)
    return newton_bracketed(min_drag_residual, p, wave, 0.0, 0.5 * mach_md, M_HI, mach_md)


def solve_max_level(p: Params, wave, thrust, min_drag: Root) -> Root:
    """Thrust-limited maximum level-flight Mach: the fastest speed where T_a(MCT) (eq 24) = D
    (eq 9)."""
    start = np.where(min_drag.converged, min_drag.mach, M_HI)
    root = newton_bracketed(
        excess_thrust_residual, p, wave, thrust, start, M_HI, M_HI, min_drag.converged
    )
    return Root(root.mach, root.converged, min_drag.iterations + root.iterations)
