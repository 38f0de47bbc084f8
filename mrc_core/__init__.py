"""mrc_core — cruise performance of transport jets with transonic wave drag.

Models of Wislicenus & Daidzic (2022), one module per physical model: `atmosphere` (ISA),
`drag` (eq 9–12, 14–17), `critical_mach` (eq 13), `thrust` (eq 24), `fuel` (eq 25–26),
`range_equation` (eq 21, 27, A6, A11), `polynomials` (eq 28, 30, A5, A8–A10), `solver` and
`kernel` (Newton–Raphson, §3), and `cruise` (the operating points, in industry units).
"""

from .aircraft import Aircraft, Engine, builtin_aircraft, load_aircraft, load_engine
from .critical_mach import critical_mach_from_cp
from .cruise import POINT_FIELDS, CruiseResult, conditions, cruise_points, mach_curve

__version__ = "0.1.0"

__all__ = [
    "Aircraft",
    "CruiseResult",
    "Engine",
    "POINT_FIELDS",
    "builtin_aircraft",
    "conditions",
    "critical_mach_from_cp",
    "cruise_points",
    "load_aircraft",
    "load_engine",
    "mach_curve",
]
