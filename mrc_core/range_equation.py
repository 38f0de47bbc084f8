"""Specific air range (eq 21), fuel flow and the Breguet cruise range (eq 27, A6, A11)."""

import numpy as np


def fuel_flow_n_per_s(tsfc_per_s, drag_n):
    """Fuel weight flow ṁg = TSFC·D in level flight (thrust = drag): the denominator of eq 21."""
    return tsfc_per_s * drag_n


def specific_air_range_m_per_n(tas_m_s, tsfc_per_s, drag_n):
    """SAR = v/(TSFC·D), metres flown per newton of fuel burned (eq 21)."""
    return tas_m_s / (tsfc_per_s * drag_n)


def breguet_range_m(tas_m_s, tsfc_per_s, lift_to_drag, initial_weight_n, final_weight_n):
    """Breguet range R = v/TSFC·(L/D)·ln(W1/W2) at constant Mach and C_L (eq 27, A6, A11).

    For law (d) v/TSFC = a_SL/(TSFC0·(1+M)^n)·M, which is eq 27 with (1+M)^n in the
    denominator (model-notes: the printed numerator is a typo); laws (a)–(c) give A6 and A11.
    The cruise climb at constant Mach and C_L keeps θ constant in the isothermal layer.
    """
    return tas_m_s / tsfc_per_s * lift_to_drag * np.log(initial_weight_n / final_weight_n)
