"""Semi-empirical turbofan thrust available (eq 24).

T_a = n_e · T_SL,static · σ^s · (1 + d1·v + d2·v²). The paper leaves the σ exponent `s` and the
unit of v open (model-notes, "Open choices"). This project's choice, stored per engine in
`data/engines/*.toml`: s = 0.7 (a usual high-bypass lapse) and v in ft/s (the paper works in US
units; its NR starting speeds are quoted in ft/s). Both are parameters.
"""

import numpy as np

from .units import SPEED_UNITS_M_S

RATINGS = ("toga", "mct")


def thrust_available_n(
    sigma,
    tas_m_s,
    *,
    static_thrust_n,
    d1,
    d2,
    engines_operating=2,
    sigma_exponent=0.7,
    speed_unit="ft/s",
):
    """Thrust available of `engines_operating` engines at one rating (eq 24), newtons."""
    v = np.asarray(tas_m_s, dtype=float) / SPEED_UNITS_M_S[speed_unit]
    lapse = 1.0 + d1 * v + d2 * v**2
    return engines_operating * static_thrust_n * np.asarray(sigma) ** sigma_exponent * lapse
