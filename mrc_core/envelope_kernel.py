"""M_MD and the thrust-limited maximum level-flight Mach on the numba backend (eqs 9, 10, 24):
`solver.solve_min_drag` and `solver.solve_max_level`, bitwise.

Both are `solver.newton_bracketed` solves (dR/dM = 0 on [M_MD,0/2, M_HI] from the wave-free
M_MD,0 of A4; then τ − R = 0 on [M_MD, M_HI] from M_HI). Done one point at a time, each solve
is one long latency chain of divisions; here a block of `_B` points runs that very algorithm in
lockstep passes (iteration k of every live point of the block in one loop of selects, which
numba vectorises), so every point takes exactly the iterates, brackets, bisections and stopping
iteration of the per-point solve: the same Mach bit for bit, the same `converged` and
`iterations`. Once at most 1/`_SPARSE` of the block is live, the passes step only those points.
The polar is `objective.drag_ratio_jet` written out for the common case, no Prandtl–Glauert
factor and an integer Lock exponent m of 2–4 (its operations in its order, free of calls and
branches); a point outside it (Prandtl–Glauert, m = 5, non-integer m, ...) is solved per point
by `kernel`'s scalar solves, as before. ≈ 300 ns per point on one core here, against
520–610 ns for the per-point solves.

Importing this module raises ImportError when numba is missing (`cruise.resolve_backend`).
"""

import math

import numpy as np
from numba import njit, prange

from .kernel import (
    _at,
    _compact,
    _load,
    _newton_max_level,
    _newton_min_drag,
    _pack,
    _params_at,
    _roots,
)
from .objective import min_drag_mach_free
from .solver import M_HI, MAX_ITERATIONS, TOLERANCE, Root

# numba's on-disk cache is keyed on this file alone (see kernel.COMPILED_FROM): the per-point
# solves are compiled in from kernel.py, and with them objective.py and solver.py
COMPILED_FROM = {
    "kernel.py": "d2f8914e1a1c3981",
    "objective.py": "d7959dae331cd029",
    "solver.py": "a0ef4bdd73ec16d4",
}
_JIT = {"error_model": "numpy", "cache": True, "nogil": True}
_IL = {"inline": "always", "error_model": "numpy"}
_B = 128
_SPARSE = 4
_N_FIELDS = 10  # Params' float fields k ... m, the polar's (kernel._pack's order)
# block rows: the polar's fields, wave flag, thrust terms, then the solve's state
(_K, _CD0, _KI, _KC, _PG, _C0, _E, _FSK, _Z, _LM) = range(_N_FIELDS)
(_W, _T0, _D1, _D2, _X, _LO, _HI, _SIGN, _STATE, _IT, _FAST, _MD, _MD_OK, _MD_IT) = range(
    _N_FIELDS, _N_FIELDS + 14
)
_NROWS = _N_FIELDS + 14


@njit(**_IL)
def _drag_ratio(mach, k, cd0, ki, kc, c0, e, fsk, z, m, wave):
    """`objective.drag_ratio_jet` (R = C_D·M² and its Mach derivatives, eqs 9, 10, 14) for a
    polar without Prandtl–Glauert and m ∈ {2, 3, 4}: the same operations in the same order."""
    inv = 1.0 / mach
    inv2 = inv * inv
    kk = k * k
    q = cd0 * mach * mach + kc * k + ki * kk * inv2
    q1 = 2.0 * cd0 * mach - 2.0 * ki * kk * inv2 * inv
    q2 = 2.0 * cd0 + 6.0 * ki * kk * inv2 * inv2
    g, g1, g2 = 1.0, 0.0, 0.0
    x = mach - c0 + e * k / (mach * mach) + fsk / mach
    x1 = 1.0 - 2.0 * e * k * inv2 * inv - fsk * inv2
    x2 = 6.0 * e * k * inv2 * inv2 + 2.0 * fsk * inv2 * inv
    active = wave * (1.0 if x > 0.0 else 0.0)
    xp = 0.5 * (x + abs(x))
    base = xp * xp if m == 4.0 else (xp if m == 3.0 else 1.0 + 0.0 * xp)  # lock_power
    pow_m1 = base * xp
    pow_m = pow_m1 * xp
    w = active * z * pow_m
    w1 = active * z * m * pow_m1 * x1
    w2 = active * z * m * ((m - 1.0) * base * x1 * x1 + pow_m1 * x2)
    mm = mach * mach
    r = g * q + w * mm
    r1 = g1 * q + g * q1 + w1 * mm + 2.0 * w * mach
    r2 = g2 * q + 2.0 * g1 * q1 + g * q2 + w2 * mm + 4.0 * w1 * mach + 2.0 * w
    return r, r1, r2


@njit(**_IL)
def _residual(max_level, mach, sc, j):
    """Point j's `objective.min_drag_residual` (dR/dM) or, with `max_level`,
    `objective.excess_thrust_residual` (τ − R, eq 24 thrust), with their slopes."""
    r, r1, r2 = _drag_ratio(
        mach,
        sc[_K, j],
        sc[_CD0, j],
        sc[_KI, j],
        sc[_KC, j],
        sc[_C0, j],
        sc[_E, j],
        sc[_FSK, j],
        sc[_Z, j],
        sc[_LM, j],
        sc[_W, j],
    )
    if not max_level:
        return r1, r2
    t0, d1, d2 = sc[_T0, j], sc[_D1, j], sc[_D2, j]
    tau = t0 * (1.0 + (d1 + d2 * mach) * mach)
    tau1 = t0 * (d1 + 2.0 * d2 * mach)
    return tau - r, tau1 - r1


@njit(**_IL)
def _newton_step(max_level, sc, j, iteration):
    """Iteration `iteration` of `kernel._make_newton`'s loop for point j, if it is live (state
    0; it is set to 1 at the iteration that stops it). Returns 1 if it stays live."""
    x = sc[_X, j]
    f, df = _residual(max_level, x, sc, j)
    live = sc[_STATE, j] == 0.0
    signed = sc[_SIGN, j] * f
    lo = x if signed < 0.0 else sc[_LO, j]
    hi = x if signed > 0.0 else sc[_HI, j]
    x_newton = x - f / df
    inside = (x_newton >= lo) & (x_newton <= hi)
    done = (inside & (abs(x_newton - x) <= TOLERANCE)) | (f == 0.0) | (hi - lo <= TOLERANCE)
    following = x_newton if (inside | (f == 0.0)) else 0.5 * (lo + hi)
    stops = live & done
    sc[_X, j] = following if live else x
    sc[_LO, j] = lo if live else sc[_LO, j]
    sc[_HI, j] = hi if live else sc[_HI, j]
    sc[_IT, j] = iteration if stops else sc[_IT, j]
    sc[_STATE, j] = 1.0 if stops else sc[_STATE, j]
    return 1 if (live & (not done)) else 0


@njit(**_IL)
def _solve_block(max_level, sc, nb, idx):
    """`kernel._make_newton` for the block's points in state 0 (others are -1), on the bracket
    [_LO, _HI] from _X: on return state 1 where it converged (root in _X, its iteration in
    _IT), -1 where the bracket has no sign change (iterations 0), 0 where MAX_ITERATIONS did
    not converge (iterations MAX_ITERATIONS)."""
    for j in range(nb):
        f_lo, _ = _residual(max_level, sc[_LO, j], sc, j)
        f_hi, _ = _residual(max_level, sc[_HI, j], sc, j)
        lo, hi, x = sc[_LO, j], sc[_HI, j], sc[_X, j]
        bracketed = (f_lo * f_hi <= 0.0) & (lo <= hi)
        sc[_SIGN, j] = 1.0 if f_hi >= 0.0 else -1.0
        x = lo if x < lo else x  # np.clip, NaN-propagating
        sc[_X, j] = hi if x > hi else x
        sc[_IT, j] = 0.0
        sc[_STATE, j] = sc[_STATE, j] if bracketed else -1.0
    cnt = -1
    for iteration in range(1, MAX_ITERATIONS + 1):
        pending = 0
        if cnt < 0:  # two loops: the whole block's vectorises
            for j in range(nb):
                pending += _newton_step(max_level, sc, j, float(iteration))
        else:
            for t in range(cnt):
                pending += _newton_step(max_level, sc, idx[t], float(iteration))
        if pending == 0:
            break
        if _SPARSE * pending <= nb:
            cnt = _compact(sc[_STATE], nb, idx, cnt)
    for j in range(nb):
        sc[_IT, j] = float(MAX_ITERATIONS) if sc[_STATE, j] == 0.0 else sc[_IT, j]


@njit(**_IL)
def _load_block(fields, wave, thrust, block_path, i0, nb, sc):
    """The block's rows, which points the block path takes (_FAST), and the M_MD solve's start:
    bracket [M_MD,0/2, M_HI] from the wave-free M_MD,0 (A4)."""
    for r in range(_N_FIELDS):
        _load(fields[r], sc[r], i0, nb)
    for r in range(3):
        _load(thrust[r], sc[_T0 + r], i0, nb)
    _load(wave, sc[_W], i0, nb)
    _load(block_path, sc[_FAST], i0, nb)
    for j in range(nb):
        fast = sc[_FAST, j] == 1.0
        mach_md = min_drag_mach_free(sc[_K, j], sc[_KI, j], sc[_CD0, j])
        sc[_LO, j] = 0.5 * mach_md
        sc[_HI, j] = M_HI
        sc[_X, j] = mach_md
        sc[_STATE, j] = 0.0 if fast else -1.0


@njit(error_model="numpy")
def _per_point(fields, law, wave, thrust, i, mach, ok, iters):
    """`kernel`'s scalar solves for point i (those the block path does not take)."""
    p = _params_at(fields, law, i)
    w = _at(wave, i)
    mach_md = min_drag_mach_free(p.k, p.k_induced, p.cd0)
    m0, ok0, it0 = _newton_min_drag(p, w, 0.0, 0.5 * mach_md, M_HI, mach_md, True)
    start = m0 if ok0 else M_HI
    terms = (_at(thrust[0], i), _at(thrust[1], i), _at(thrust[2], i))
    m1, ok1, it1 = _newton_max_level(p, w, terms, start, M_HI, M_HI, ok0)
    mach[0, i], ok[0, i], iters[0, i] = m0, ok0, it0
    mach[1, i], ok[1, i], iters[1, i] = m1, ok1, it0 + it1


@njit(**_IL)
def _start_max_level(sc, nb):
    """Save the M_MD solve's result; the max-level solve's bracket [M_MD, M_HI], from M_HI,
    where M_MD converged."""
    for j in range(nb):
        converged = sc[_STATE, j] == 1.0
        mach_md = sc[_X, j] if converged else math.nan
        sc[_MD, j] = mach_md
        sc[_MD_OK, j] = 1.0 if converged else 0.0
        sc[_MD_IT, j] = sc[_IT, j]
        sc[_LO, j] = mach_md if converged else M_HI
        sc[_HI, j] = M_HI
        sc[_X, j] = M_HI
        sc[_STATE, j] = 0.0 if (converged & (sc[_FAST, j] == 1.0)) else -1.0


@njit(parallel=True, **_JIT)
def _envelope_kernel(fields, law, wave, thrust, block_path, size, mach, ok, iters):
    """M_MD (row 0) and max level (row 1) of every point, in blocks where `block_path` is 1."""
    for c in prange((size + _B - 1) // _B):
        i0 = c * _B
        nb = min(_B, size - i0)
        sc = np.empty((_NROWS, _B))
        idx = np.empty(_B, dtype=np.int64)
        _load_block(fields, wave, thrust, block_path, i0, nb, sc)
        # one call site, so the solve is compiled once: 30 s on a cold cache instead of 60,
        # for ≈ 7 % of its speed (the residual then chooses between its two forms per pass)
        for stage in range(2):
            if stage == 1:
                _start_max_level(sc, nb)
            _solve_block(stage == 1, sc, nb, idx)
        for j in range(nb):
            i = i0 + j
            if sc[_FAST, j] == 0.0:
                _per_point(fields, law, wave, thrust, i, mach, ok, iters)
                continue
            md_ok = sc[_MD_OK, j] == 1.0
            converged = sc[_STATE, j] == 1.0
            mach[0, i] = sc[_MD, j]
            ok[0, i] = md_ok
            iters[0, i] = np.int64(sc[_MD_IT, j])
            mach[1, i] = sc[_X, j] if converged else math.nan
            ok[1, i] = converged
            iters[1, i] = np.int64(sc[_MD_IT, j] + (sc[_IT, j] if md_ok else 0.0))


def block_path_points(params) -> np.ndarray:
    """Where the block path applies: no Prandtl–Glauert factor and m ∈ {2, 3, 4} (`_drag_ratio`);
    elsewhere the per-point solves run."""
    m = np.asarray(params.m, dtype=np.float64)
    polar = (m == 2.0) | (m == 3.0) | (m == 4.0)
    return polar & (np.asarray(params.prandtl_glauert, dtype=np.float64) == 0.0)


def solve_min_drag_max_level(params, wave, thrust, *, robust=False) -> dict[str, Root]:
    """M_MD and the thrust-limited maximum level-flight Mach, as `solver.solve_min_drag` and
    `solver.solve_max_level` give them; `thrust` = (t0, d1, d2) of `cruise.thrust_coefficients`.
    `robust=True` solves every point per point (the reference the block path is tested on)."""
    block = False if robust else block_path_points(params)
    shape, size, fields, wave, extras, outputs = _pack(params, wave, (*thrust, block), 2)
    law = np.int64(params.law)
    _envelope_kernel(fields, law, wave, tuple(extras[:3]), extras[3], size, *outputs)
    return {name: _roots(shape, outputs, j) for j, name in enumerate(("md", "max_level"))}
