"""Thrust-specific fuel consumption laws (a)–(d) of eq 25–26.

(a) TSFC0; (b) TSFC0·√θ; (c) TSFC_ref·√θ·M^n with TSFC_ref = 1.8·TSFC0;
(d) TSFC0·√θ·(1+M)^n (eq 26). Table 4's Case II is reproduced with n = 0.55 in law (c); laws
(b)/(d) use the engine's n (model-notes, "Fuel laws and range").
"""

import numpy as np

from .validation import check_choice

FUEL_LAWS = ("a", "b", "c", "d")
FUEL_LAW_CODES = {"a": 0, "b": 1, "c": 2, "d": 3}
LAW_C_TSFC_REF_FACTOR = 1.8
LAW_C_EXPONENT = 0.55


def fuel_law_code(fuel_law: str) -> int:
    """Integer code of a fuel law name, for the compiled solver."""
    return FUEL_LAW_CODES[check_choice("fuel_law", fuel_law, FUEL_LAWS)]


def tsfc_coefficient(fuel_law: str, tsfc0, tsfc_ref_factor=LAW_C_TSFC_REF_FACTOR):
    """The constant in front of each law: TSFC0, or TSFC_ref = factor·TSFC0 for law (c) (eq 25)."""
    return tsfc_ref_factor * tsfc0 if fuel_law == "c" else tsfc0


def speed_factor(fuel_law: str, mach, n):
    """The Mach-dependent factor φ(M) of each law: 1, 1, M^n, (1+M)^n (eq 25–26)."""
    mach = np.asarray(mach, dtype=float)
    if fuel_law == "c":
        return mach**n
    if fuel_law == "d":
        return (1.0 + mach) ** n
    return np.ones_like(mach)


def tsfc(fuel_law: str, tsfc0, theta, mach, n, tsfc_ref_factor=LAW_C_TSFC_REF_FACTOR):
    """TSFC of fuel law (a)–(d) (eq 25–26), in the unit of `tsfc0` (per hour or per second)."""
    check_choice("fuel_law", fuel_law, FUEL_LAWS)
    temperature_factor = 1.0 if fuel_law == "a" else np.sqrt(theta)
    coefficient = tsfc_coefficient(fuel_law, tsfc0, tsfc_ref_factor)
    return coefficient * temperature_factor * speed_factor(fuel_law, mach, n)
