"""Fused numba evaluation of the point fields at given Mach numbers (eq 9–10, 12, 15–16, 21,
24–27): `cruise.evaluate_at_mach` on the numba backend.

The numpy path (`cruise._FieldsAtMach`) evaluates one field at a time over whole arrays, each
step a pass over memory; here every field of a point comes out of one pass, in the same
operations and the same order as the numpy path, so the numbers agree to rounding of `pow`
(the fuel law's φ(M) and a non-integer Lock exponent; tested). The per-condition terms (the
dynamic-pressure constant ½γp, the thrust at the rating before its speed lapse n_e·T·σ^s, the
Breguet ln(W1/W2), ...) are computed by numpy once per condition, not once per Mach.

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
# the float fields the kernel computes, in POINT_FIELDS' order: that of its `_store` rows
FLOAT_FIELDS = tuple(
    f for f in POINT_FIELDS if f not in (*FLAG_FIELDS, "mach", "converged", "iterations")
)
_HALF_GAMMA = 0.5 * GAMMA
_BLOCK = 2048
_LAW_C, _LAW_D = 2, 3  # fuel.FUEL_LAW_CODES: φ = M^n, (1+M)^n; 1 for (a), (b)


@njit(inline="always")
def _at(a, c):
    return a[0] if a.shape[0] == 1 else a[c]


@njit(inline="always")
def _lock_power(x, m, integer_m):
    """`drag._power`: x^m by repeated multiplication for an integer m in 1..8, else pow."""
    if integer_m:
        result = x
        for _ in range(int(m) - 1):
            result = result * x
        return result
    return x**m


@njit(inline="always")
def _store(out, row, t, value):
    if row >= 0:
        out[row, t] = value


@njit(inline="always")
def _point_fields(m, c, t, per, scalars, law, integer_m, out, out_flags, rows, rows_flags):
    """The fields of element t (Mach m, condition c) into its output columns."""
    pressure, area, weight, sound, thrust_scale, tsfc_scale, mdd0, slope, log_ratio, wave, n = per
    cd0, k_induced, k_camber, offset, lock_z, lock_m, lift_f, d1, d2, speed_unit, mmo = scalars[:11]
    prandtl_glauert, feasibility_rtol = scalars[11] > 0.0, scalars[12]
    dynamic = _HALF_GAMMA * _at(pressure, c) * (m * m) * _at(area, c)  # ½γpM²S
    cl = _at(weight, c) / dynamic  # eq 15
    factor = 1.0 / math.sqrt(1.0 - m * m) if prandtl_glauert else 1.0
    mach_dd = _at(mdd0, c) - _at(slope, c) * cl  # eq 12
    mach_cr = mach_dd - offset  # eqs 16–17
    bracket = m - mach_cr + lift_f * math.sqrt(cl)  # eq 10
    cd_wave = 0.0
    if bracket > 0.0 and _at(wave, c) > 0.0:
        cd_wave = lock_z * _lock_power(bracket, lock_m, integer_m)
    cd_parasitic = factor * cd0 + 0.0 * cl
    cd_induced = factor * (k_camber * cl + k_induced * (cl * cl))
    cd = cd_parasitic + cd_induced + cd_wave  # eq 9
    drag_n = dynamic * cd
    tas = m * _at(sound, c)
    if law == _LAW_C:  # eq 25–26
        phi = m ** _at(n, c)
    elif law == _LAW_D:
        phi = (1.0 + m) ** _at(n, c)
    else:
        phi = 1.0
    tsfc = _at(tsfc_scale, c) * phi
    v = tas / speed_unit
    thrust_n = _at(thrust_scale, c) * (1.0 + d1 * v + d2 * (v * v))  # eq 24
    margin_lb = (thrust_n - drag_n) / LB_TO_N
    _store(out, rows[0], t, tas / KT_TO_M_S)
    _store(out, rows[1], t, tas / (tsfc * drag_n) * 1000.0 * LB_TO_N / NM_TO_M)  # eq 21
    _store(out, rows[2], t, tas / tsfc * (cl / cd) * _at(log_ratio, c) / NM_TO_M)  # eq 27
    _store(out, rows[3], t, tsfc * drag_n / LB_TO_N * 3600.0)
    _store(out, rows[4], t, cl)
    _store(out, rows[5], t, cd)
    _store(out, rows[6], t, cd_parasitic)
    _store(out, rows[7], t, cd_induced)
    _store(out, rows[8], t, cd_wave)
    _store(out, rows[9], t, cd_wave / cd)
    _store(out, rows[10], t, mach_cr)
    _store(out, rows[11], t, mach_dd)
    _store(out, rows[12], t, drag_n / LB_TO_N)
    _store(out, rows[13], t, thrust_n / LB_TO_N)
    _store(out, rows[14], t, margin_lb)
    tolerance = feasibility_rtol * abs(thrust_n / LB_TO_N)
    _store(out_flags, rows_flags[0], t, margin_lb >= -tolerance)
    _store(out_flags, rows_flags[1], t, m > mmo)


@njit(parallel=True, error_model="numpy", cache=True, nogil=True)
def _fields_kernel(
    mach, size, ncond, repeat, per, scalars, law, integer_m, out, out_flags, rows, rows_flags
):
    """Every field at each of `size` Mach numbers (`mach` and per[q], the per-condition arrays,
    of length 1 when shared); the condition of element t is t // repeat % ncond. rows[f] is
    field f's output row (−1: not wanted)."""
    per_row = (ncond + _BLOCK - 1) // _BLOCK
    for b in prange((size // (ncond * repeat)) * per_row):
        base = (b // per_row) * ncond
        c_start = (b % per_row) * _BLOCK
        for c in range(c_start, min(c_start + _BLOCK, ncond)):
            for t in range((base + c) * repeat, (base + c + 1) * repeat):
                _point_fields(
                    _at(mach, t),
                    c,
                    t,
                    per,
                    scalars,
                    law,
                    integer_m,
                    out,
                    out_flags,
                    rows,
                    rows_flags,
                )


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
    if not per_condition_last and shape[len(shape) - len(cond.shape) :] != cond.shape:
        cond_shape, ncond = shape, size  # the conditions are not the trailing axes
    mach_flat = flat_read_only(mach, shape)
    per = tuple(flat_read_only(v, cond_shape) for v in model.fused_field_terms)
    lock_m = float(ac.lock_exponent_m)
    scalars = np.array(
        [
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
        ],
        dtype=np.float64,
    )
    integer_m = lock_m.is_integer() and 1.0 <= lock_m <= 8.0
    rows = np.array([floats.index(f) if f in floats else -1 for f in FLOAT_FIELDS])
    rows_flags = np.array([flags.index(f) if f in flags else -1 for f in FLAG_FIELDS])
    out = np.empty((len(floats), size))
    out_flags = np.empty((len(flags), size), dtype=np.bool_)
    _fields_kernel(
        mach_flat, size, ncond, repeat, per, scalars, np.int64(model.params.law), integer_m,
        out, out_flags, rows, rows_flags,
    )  # fmt: skip
    result = {f: out[j].reshape(shape) for j, f in enumerate(floats)}
    result.update({f: out_flags[j].reshape(shape) for j, f in enumerate(flags)})
    return result
