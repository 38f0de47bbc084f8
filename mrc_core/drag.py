"""Compressible parabolic drag polar with Korn drag divergence and Lock transonic wave drag.

Equations of Wislicenus & Daidzic (2022): polar eq 9 and 14–15, Korn eq 12, modified Lock
eq 10 and 16–17. Read with model-notes.md ("Drag"): C_D0 and K are Mach-independent by default;
a Prandtl–Glauert factor on them is an option.
"""

from dataclasses import dataclass

import numpy as np

from .atmosphere import GAMMA


def lift_coefficient(weight_n, pressure_pa, mach, area_m2, load_factor=1.0):
    """C_L = 2nW/(ρ v² S) = nW/(½ γ p M² S) (eq 15, written in Mach)."""
    return load_factor * weight_n / (0.5 * GAMMA * pressure_pa * mach**2 * area_m2)


def korn_mach_dd_zero_lift(sweep_rad, technology_factor, thickness_ratio):
    """M_DD,0 = κ_A/cosΛ − (t/c)/cos²Λ, the C_L = 0 part of eq 12."""
    cos_sweep = np.cos(sweep_rad)
    return technology_factor / cos_sweep - thickness_ratio / cos_sweep**2


def korn_lift_slope(sweep_rad, korn_slope):
    """κ/cos³Λ, the lift slope of eq 12 (the `e` coefficient of eq 17)."""
    cos_sweep = np.cos(sweep_rad)
    return korn_slope / (cos_sweep * cos_sweep * cos_sweep)


def korn_constants(sweep_rad, technology_factor, thickness_ratio, korn_slope):
    """(M_DD,0, κ/cos³Λ) of eq 12: the C_L = 0 part and the lift slope of M_DD (sweep only)."""
    return (
        korn_mach_dd_zero_lift(sweep_rad, technology_factor, thickness_ratio),
        korn_lift_slope(sweep_rad, korn_slope),
    )


def korn_mach_dd(cl, sweep_rad, technology_factor, thickness_ratio, korn_slope, korn=None):
    """Drag-divergence Mach, modified Korn equation (eq 12). `korn`: `korn_constants` at the
    points where already known, else computed from the sweep and the other arguments."""
    if korn is None:
        korn = korn_constants(sweep_rad, technology_factor, thickness_ratio, korn_slope)
    mdd0, slope = korn
    return mdd0 - slope * np.asarray(cl)


def drag_rise_offset(lock_m, lock_z, drag_rise_slope=0.1):
    """M_DD − M_CR = (∂C_D/∂M|_DD /(m z))^(1/(m−1)), the `b` term of eqs 16–17 (model-notes)."""
    return (drag_rise_slope / (lock_m * lock_z)) ** (1.0 / (lock_m - 1.0))


def critical_mach_from_mdd(mach_dd, lock_m, lock_z, drag_rise_slope=0.1):
    """M_CR(C_L) tied to M_DD(C_L) by the drag-rise criterion (eqs 16–17, model-notes)."""
    return mach_dd - drag_rise_offset(lock_m, lock_z, drag_rise_slope)


def lock_wave_drag(mach, mach_cr, cl, lock_m, lock_z, lift_factor_f):
    """C_Dw = z·[M − M_CR(C_L) + f·√C_L]^m where the bracket is positive, else 0 (eqs 10, 16);
    NaN where the bracket is (no Mach: a point that did not converge)."""
    bracket = np.asarray(mach) - mach_cr + lift_factor_f * np.sqrt(cl)
    none = np.where(np.isnan(bracket), np.nan, 0.0)
    return lock_z * np.where(bracket > 0.0, _power(np.maximum(bracket, 0.0), lock_m), none)


def _power(x, exponent):
    """x**exponent, by repeated multiplication for a small integer exponent (3x faster)."""
    if np.ndim(exponent) == 0 and float(exponent).is_integer() and 1 <= exponent <= 8:
        result = x
        for _ in range(int(exponent) - 1):
            result = result * x
        return result
    return x**exponent


def prandtl_glauert_factor(mach):
    """1/√(1 − M²), the optional subcritical compressibility factor on C_D0 and K (§2)."""
    return 1.0 / np.sqrt(1.0 - np.asarray(mach) ** 2)


@dataclass(frozen=True)
class DragBreakdown:
    """Drag coefficients at one flight condition (eq 9): C_D = parasitic + induced + wave."""

    cl: np.ndarray
    mach_dd: np.ndarray
    mach_cr: np.ndarray
    cd_parasitic: np.ndarray
    cd_induced: np.ndarray
    cd_wave: np.ndarray

    @property
    def cd(self):
        return self.cd_parasitic + self.cd_induced + self.cd_wave

    @property
    def wave_drag_fraction(self):
        return self.cd_wave / self.cd


def drag_breakdown(
    mach,
    cl,
    *,
    cd0,
    k_induced,
    k_camber=0.0,
    sweep_rad,
    technology_factor,
    thickness_ratio,
    korn_slope,
    lock_m=4.0,
    lock_z=20.0,
    lift_factor_f=0.005,
    drag_rise_slope=0.1,
    wave_drag=True,
    prandtl_glauert=False,
    korn=None,
) -> DragBreakdown:
    """Parasitic C_D0, lift-dependent K_c·C_L + K·C_L² and Lock wave drag (eqs 9, 10, 12, 16).

    The camber term K_Camber·C_L of eq 9 is booked with the induced (lift-dependent) part.
    `korn`: `korn_constants` at the points where already known (they depend on the sweep
    only), else computed from `sweep_rad`, `technology_factor`, `thickness_ratio`.
    """
    mach = np.asarray(mach, dtype=float)
    cl = np.asarray(cl, dtype=float)
    factor = prandtl_glauert_factor(mach) if prandtl_glauert else 1.0
    mach_dd = korn_mach_dd(cl, sweep_rad, technology_factor, thickness_ratio, korn_slope, korn)
    mach_cr = critical_mach_from_mdd(mach_dd, lock_m, lock_z, drag_rise_slope)
    wave = lock_wave_drag(mach, mach_cr, cl, lock_m, lock_z, lift_factor_f)
    wave = np.where(wave_drag, wave, 0.0 * wave)  # 0, or NaN with no Mach
    return DragBreakdown(
        cl=cl,
        mach_dd=mach_dd,
        mach_cr=mach_cr,
        cd_parasitic=factor * cd0 + 0.0 * cl,
        cd_induced=factor * (k_camber * cl + k_induced * cl**2),
        cd_wave=wave,
    )
