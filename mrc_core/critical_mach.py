"""Critical Mach number from the minimum-pressure coefficient and sweep (eq 13)."""

from dataclasses import dataclass

import numpy as np

from .atmosphere import GAMMA
from .validation import check_range

SWEEP_LIMIT_DEG = 60.0


def sonic_pressure_coefficient(mach):
    """C_p* = 2/(γM²)·{[(1 + (γ−1)/2·M²)/(1 + (γ−1)/2)]^(γ/(γ−1)) − 1}.

    The isentropic term of eq 13 with the exponent γ/(γ−1) (model-notes: the printed 1/(γ−1) is a
    typo). This is the (negative) pressure coefficient at which the local flow turns sonic.
    """
    m2 = np.asarray(mach, dtype=float) ** 2
    ratio = (1.0 + 0.5 * (GAMMA - 1.0) * m2) / (1.0 + 0.5 * (GAMMA - 1.0))
    return 2.0 / (GAMMA * m2) * (ratio ** (GAMMA / (GAMMA - 1.0)) - 1.0)


def prandtl_glauert_cp(cp_incompressible, mach):
    """Compressible pressure coefficient C_p = C_p,inc/√(1 − M²) (Prandtl–Glauert, eq 13)."""
    return cp_incompressible / np.sqrt(1.0 - np.asarray(mach, dtype=float) ** 2)


@dataclass(frozen=True)
class CriticalMach:
    """Solution of eq 13 for one minimum-pressure coefficient and sweep."""

    mach_cr_normal: float
    mach_cr: float
    cp_compressible: float


def critical_mach_from_cp(cp_inc: float, sweep_deg: float = 0.0) -> CriticalMach:
    """Solve eq 13: C_p,inc/√(1−M_n²) − C_p*(M_n) = 0, then M_CR = M_CR,n/cosΛ.

    `cp_inc` is the incompressible minimum-pressure coefficient (negative), `sweep_deg` the
    quarter-chord sweep in [0°, 60°].
    """
    cp = float(check_range("cp_inc", cp_inc, -3.0, 0.0, high_open=True))
    sweep = float(check_range("sweep_deg", sweep_deg, 0.0, SWEEP_LIMIT_DEG, "deg"))

    from scipy.optimize import brentq  # imported here: scipy.optimize costs ~0.5 s to import

    def residual(mach_n):
        return prandtl_glauert_cp(cp, mach_n) - sonic_pressure_coefficient(mach_n)

    mach_n = brentq(residual, 1e-6, 1.0 - 1e-12, xtol=1e-15, rtol=1e-15, maxiter=200)
    return CriticalMach(
        mach_cr_normal=mach_n,
        mach_cr=mach_n / np.cos(np.radians(sweep)),
        cp_compressible=float(prandtl_glauert_cp(cp, mach_n)),
    )
