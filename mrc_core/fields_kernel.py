"""Fused numba evaluation of the point fields at given Mach numbers (eq 9–10, 12, 15–16, 21,
24–27): `cruise.evaluate_at_mach` on the numba backend.

The numpy path (`cruise._FieldsAtMach`) evaluates one field at a time over whole arrays, each
step a pass over memory; here every field of a point comes out of one pass, in the same
operations and the same order as the numpy path, so the numbers agree to rounding of `pow`
(the fuel law's φ(M) and a non-integer Lock exponent; bitwise on this machine, tested to
1e-15). The pass works on blocks of conditions: the calls to `pow` first, one element at a
time, then every field in one loop free of calls and branches (selects only), which numba
vectorises (AVX2 here), into a scratch block whose wanted rows are then copied out: ≈ 1.6× the
per-element loop it replaced. The per-condition terms (the dynamic-pressure constant ½γp, the
thrust at the rating before its speed lapse n_e·T·σ^s, the Breguet ln(W1/W2), ...) are
computed by numpy once per condition, not once per Mach.

Importing this module raises ImportError when numba is missing (`cruise.resolve_backend`).
"""

import math

import numpy as np
from numba import njit, prange

from .atmosphere import GAMMA
from .cruise import POINT_FIELDS
from .drag import drag_rise_offset
from .kernel import flat_read_only
from .units import KT_TO_M_S, LB_TO_N, NM_TO_M, SPEED_UNITS_M_S

# numba's on-disk cache is keyed on this file alone; the constants compiled in come from these
# modules (see kernel.COMPILED_FROM)
COMPILED_FROM = {"units.py": "e820bd20177a160a", "atmosphere.py": "4512ce7c7109a3c9"}
FLAG_FIELDS = ("thrust_feasible", "above_mmo")
# the float fields the kernel computes, in POINT_FIELDS' order: that of `_fields`' rows
FLOAT_FIELDS = tuple(
    f for f in POINT_FIELDS if f not in (*FLAG_FIELDS, "mach", "converged", "iterations")
)
# the scratch block's rows: the float fields, the flags (as 0/1), the Mach numbers, φ(M), x^m
_FLAG_ROW = len(FLOAT_FIELDS)
_ROWS = _FLAG_ROW + len(FLAG_FIELDS) + 3
_HALF_GAMMA = 0.5 * GAMMA
_BLOCK = 256
_LAW_C, _LAW_D = 2, 3  # fuel.FUEL_LAW_CODES: φ = M^n, (1+M)^n; 1 for (a), (b)


@njit(inline="always")
def _lock_power(x, m):
    """`drag._power` for an integer m in 1..8: its products x·x·…·x in its order, as selects
    (so that the block loop vectorises)."""
    p2 = x * x
    p3 = p2 * x
    p4 = p3 * x
    p5 = p4 * x
    p6 = p5 * x
    p7 = p6 * x
    p8 = p7 * x
    low = x if m == 1.0 else (p2 if m == 2.0 else (p3 if m == 3.0 else p4))
    high = p5 if m == 5.0 else (p6 if m == 6.0 else (p7 if m == 7.0 else p8))
    return low if m <= 4.0 else high


@njit(inline="always")
def _drag_terms(m, c, per, scalars):
    """½γpM²S, C_L (eq 15), M_DD (eq 12), M_CR (eqs 16–17) and Lock's bracket x (eq 10) of
    element (Mach m, condition c)."""
    pressure, area, weight, mdd0, slope = per[0], per[1], per[2], per[6], per[7]
    offset, lift_f = scalars[3], scalars[6]
    dynamic = _HALF_GAMMA * pressure[c] * (m * m) * area[c]
    cl = weight[c] / dynamic
    mach_dd = mdd0[c] - slope[c] * cl
    mach_cr = mach_dd - offset
    return dynamic, cl, mach_dd, mach_cr, m - mach_cr + lift_f * math.sqrt(cl)


@njit(inline="always")
def _fields(m, c, phi, power, per, scalars, prandtl_glauert, integer_m, f, j):
    """Every float field of element (Mach m, condition c) into column j of `f` (rows in
    FLOAT_FIELDS' order, then the two flags as 0/1); φ(M) and a non-integer x^m are given."""
    sound, thrust_scale, tsfc_scale, log_ratio, wave = per[3], per[4], per[5], per[8], per[9]
    cd0, k_induced, k_camber, _, lock_z, lock_m, _, d1, d2, speed_unit, mmo, _, rtol = scalars
    dynamic, cl, mach_dd, mach_cr, bracket = _drag_terms(m, c, per, scalars)
    factor = 1.0 / math.sqrt(1.0 - m * m) if prandtl_glauert else 1.0
    wave_on = (bracket > 0.0) & (wave[c] > 0.0)
    lock_power = _lock_power(bracket, lock_m) if integer_m else power
    cd_wave = lock_z * lock_power if wave_on else 0.0 * cl  # 0, or NaN with no Mach
    cd_parasitic = factor * cd0 + 0.0 * cl
    cd_induced = factor * (k_camber * cl + k_induced * (cl * cl))
    cd = cd_parasitic + cd_induced + cd_wave  # eq 9
    drag_n = dynamic * cd
    tas = m * sound[c]
    tsfc = tsfc_scale[c] * phi  # eq 25–26
    v = tas / speed_unit
    thrust_n = thrust_scale[c] * (1.0 + d1 * v + d2 * (v * v))  # eq 24
    margin_lb = (thrust_n - drag_n) / LB_TO_N
    f[0, j] = tas / KT_TO_M_S
    f[1, j] = tas / (tsfc * drag_n) * 1000.0 * LB_TO_N / NM_TO_M  # eq 21
    f[2, j] = tas / tsfc * (cl / cd) * log_ratio[c] / NM_TO_M  # eq 27
    f[3, j] = tsfc * drag_n / LB_TO_N * 3600.0
    f[4, j] = cl
    f[5, j] = cd
    f[6, j] = cd_parasitic
    f[7, j] = cd_induced
    f[8, j] = cd_wave
    f[9, j] = cd_wave / cd
    f[10, j] = mach_cr
    f[11, j] = mach_dd
    f[12, j] = drag_n / LB_TO_N
    f[13, j] = thrust_n / LB_TO_N
    f[14, j] = margin_lb
    f[_FLAG_ROW, j] = 1.0 if margin_lb >= -rtol * abs(thrust_n / LB_TO_N) else 0.0
    f[_FLAG_ROW + 1, j] = 1.0 if m > mmo else 0.0


@njit(parallel=True, error_model="numpy", cache=True, nogil=True)
def _fields_kernel(mach, ncond, repeat, per, scalars, law, integer_m, out, out_flags, rows, flags):
    """Every field at each Mach number: element t = (q·ncond + c)·repeat + r has Mach mach[t]
    and condition c (per[k][c]: the per-condition arrays, full length). A block of _BLOCK
    conditions is computed into a scratch array in one vectorisable loop per r, after a
    scalar pass for what needs `pow` (φ(M) of laws (c), (d); x^m for a non-integer m); then
    field f goes to output row rows[f] (−1: not wanted), flag g to out_flags row flags[g]."""
    n_exp, lock_m = per[10], scalars[5]
    prandtl_glauert = scalars[11] > 0.0
    per_row = (ncond + _BLOCK - 1) // _BLOCK
    for b in prange((mach.shape[0] // (ncond * repeat)) * per_row):
        base = (b // per_row) * ncond
        c0 = (b % per_row) * _BLOCK
        width = min(_BLOCK, ncond - c0)
        f = np.empty((_ROWS, _BLOCK))
        machs, phi, power = f[_ROWS - 3], f[_ROWS - 2], f[_ROWS - 1]
        for r in range(repeat):
            for j in range(width):
                m = mach[(base + c0 + j) * repeat + r]
                machs[j] = m
                if law == _LAW_C:
                    phi[j] = m ** n_exp[c0 + j]
                elif law == _LAW_D:
                    phi[j] = (1.0 + m) ** n_exp[c0 + j]
                else:
                    phi[j] = 1.0
                if not integer_m:
                    bracket = _drag_terms(m, c0 + j, per, scalars)[4]
                    power[j] = bracket**lock_m if bracket > 0.0 else 0.0
            for j in range(width):
                _fields(
                    machs[j], c0 + j, phi[j], power[j], per, scalars, prandtl_glauert, integer_m,
                    f, j,
                )  # fmt: skip
            for k in range(rows.shape[0]):
                row = rows[k]
                if row >= 0:
                    for j in range(width):
                        out[row, (base + c0 + j) * repeat + r] = f[k, j]
            for k in range(flags.shape[0]):
                row = flags[k]
                if row >= 0:
                    for j in range(width):
                        out_flags[row, (base + c0 + j) * repeat + r] = f[_FLAG_ROW + k, j] > 0.0


def condition_terms(model) -> tuple:
    """The kernel's per-condition arrays, as the numpy path computes them (`Model` caches
    them: a sweep evaluates several operating points on one model)."""
    cond, atm = model.cond, model.atmosphere
    return (
        atm.pressure_pa,
        cond.area_m2,
        cond.weight_n,
        atm.speed_of_sound_m_s,
        model.thrust_static_n,
        model.tsfc_scale_per_s,
        model.korn[0],
        model.korn[1],
        np.log(cond.weight_n / cond.final_weight_n),
        cond.wave,
        model.params.n,
    )


def evaluate_fields(model, mach, fields, feasibility_rtol, per_condition_last=False):
    """{field: array} of the kernel's fields among `fields` (FLOAT_FIELDS, FLAG_FIELDS) at
    `mach`, broadcast with the model's conditions; the others are the caller's. With
    `per_condition_last`, `mach` has the conditions' shape plus a last axis of Mach numbers
    per condition (a sweep's cost indices: one table row per point and cost index)."""
    cond, ac, eng = model.cond, model.cond.aircraft, model.cond.engine
    mach = np.asarray(mach, dtype=np.float64)
    repeat = 1
    if per_condition_last:  # mach.shape is cond.shape + (repeat,) (checked by the caller)
        shape, repeat = mach.shape, mach.shape[-1]
    else:
        shape = np.broadcast_shapes(mach.shape, cond.shape)
    size = math.prod(shape)
    floats = list(dict.fromkeys(f for f in fields if f in FLOAT_FIELDS))  # each once, in order
    flags = list(dict.fromkeys(f for f in fields if f in FLAG_FIELDS))
    if size == 0 or not (floats or flags):  # nothing to compute (Mach and flags only, say)
        return {f: np.empty(shape, dtype=bool if f in flags else float) for f in floats + flags}
    ncond = math.prod(cond.shape)
    cond_shape = cond.shape
    trailing = shape[len(shape) - len(cond.shape) :] == cond.shape
    if not per_condition_last and (not trailing or ncond < _BLOCK < size):
        # the conditions are not the trailing axes, or too few to fill a block (a Mach sweep
        # of one condition): each element gets its own copy of its condition's terms
        cond_shape, ncond = shape, size
    mach_flat = flat_read_only(mach, shape, full=True)
    per = tuple(flat_read_only(v, cond_shape, full=True) for v in model.fused_field_terms)
    lock_m = float(ac.lock_exponent_m)
    scalars = tuple(  # a tuple: `_fields` unpacks it, with no array view per element
        float(v)
        for v in (
            ac.cd0,
            ac.k_induced,
            ac.k_camber,
            drag_rise_offset(lock_m, ac.lock_factor_z, ac.drag_rise_slope),
            ac.lock_factor_z,
            lock_m,
            ac.lift_factor_f,
            eng.thrust_d1,
            eng.thrust_d2,
            SPEED_UNITS_M_S[eng.thrust_speed_unit],
            ac.mmo,
            1.0 if cond.prandtl_glauert else 0.0,
            feasibility_rtol,
        )
    )
    integer_m = lock_m.is_integer() and 1.0 <= lock_m <= 8.0
    rows = np.array([floats.index(f) if f in floats else -1 for f in FLOAT_FIELDS])
    rows_flags = np.array([flags.index(f) if f in flags else -1 for f in FLAG_FIELDS])
    out = np.empty((len(floats), size))
    out_flags = np.empty((len(flags), size), dtype=np.bool_)
    _fields_kernel(
        mach_flat, ncond, repeat, per, scalars, np.int64(model.params.law), integer_m,
        out, out_flags, rows, rows_flags,
    )  # fmt: skip
    result = {f: out[j].reshape(shape) for j, f in enumerate(floats)}
    result.update({f: out_flags[j].reshape(shape) for j, f in enumerate(flags)})
    return result
