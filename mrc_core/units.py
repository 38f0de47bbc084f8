"""Unit conversions between the SI used inside mrc_core and the industry units at its edges."""

FT_TO_M = 0.3048
FT2_TO_M2 = FT_TO_M**2
LB_TO_N = 4.4482216152605  # pound-force
LB_TO_KG = 0.45359237  # pound-mass
NM_TO_M = 1852.0
KT_TO_M_S = NM_TO_M / 3600.0
PER_H_TO_PER_S = 1.0 / 3600.0

SPEED_UNITS_M_S = {"ft/s": FT_TO_M, "kt": KT_TO_M_S, "m/s": 1.0}


def sar_si_to_nm_per_1000lb(sar_m_per_n):
    """Specific air range from m per newton of fuel weight to nm per 1000 lb of fuel."""
    return sar_m_per_n * 1000.0 * LB_TO_N / NM_TO_M
