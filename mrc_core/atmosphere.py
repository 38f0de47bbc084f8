"""International Standard Atmosphere (ICAO Doc 7488) to 20 km, with an ISA temperature deviation.

The paper (§2.3) uses ISA ratios θ = T/T_SL, δ = p/p_SL and σ = δ/θ (model-notes, "Atmosphere").
Altitudes are geopotential pressure altitudes; an ISA deviation shifts the temperature at constant
pressure, as an FMS does.
"""

from dataclasses import dataclass

import numpy as np

from .validation import check_range

GAMMA = 1.4
R_AIR = 287.05287  # J/(kg K)
G0 = 9.80665  # m/s^2
T_SL = 288.15  # K
P_SL = 101325.0  # Pa
RHO_SL = P_SL / (R_AIR * T_SL)  # 1.225 kg/m^3
A_SL = float(np.sqrt(GAMMA * R_AIR * T_SL))  # 340.294 m/s
LAPSE_RATE = 0.0065  # K/m, troposphere
H_TROPOPAUSE = 11000.0  # m
T_TROPOPAUSE = T_SL - LAPSE_RATE * H_TROPOPAUSE  # 216.65 K
P_TROPOPAUSE = P_SL * (T_TROPOPAUSE / T_SL) ** (G0 / (LAPSE_RATE * R_AIR))
ALTITUDE_MIN_M = -610.0  # -2,000 ft
ALTITUDE_MAX_M = 20000.0  # top of the isothermal layer
ISA_DEV_LIMIT_K = 50.0


@dataclass(frozen=True)
class Atmosphere:
    """Ambient state at a pressure altitude (arrays broadcast with the inputs)."""

    temperature_k: np.ndarray
    pressure_pa: np.ndarray
    density_kg_m3: np.ndarray
    theta: np.ndarray
    delta: np.ndarray
    sigma: np.ndarray
    speed_of_sound_m_s: np.ndarray


def isa_temperature_k(altitude_m):
    """ISA temperature: 288.15 K − 6.5 K/km to 11 km, 216.65 K above (ICAO Doc 7488)."""
    h = np.asarray(altitude_m, dtype=float)
    return np.where(h <= H_TROPOPAUSE, T_SL - LAPSE_RATE * h, T_TROPOPAUSE)


def isa_pressure_pa(altitude_m):
    """ISA static pressure: polytropic troposphere, exponential isothermal layer (hydrostatics)."""
    h = np.asarray(altitude_m, dtype=float)
    troposphere = P_SL * (isa_temperature_k(np.minimum(h, H_TROPOPAUSE)) / T_SL) ** (
        G0 / (LAPSE_RATE * R_AIR)
    )
    stratosphere = P_TROPOPAUSE * np.exp(
        -G0 * (np.maximum(h, H_TROPOPAUSE) - H_TROPOPAUSE) / (R_AIR * T_TROPOPAUSE)
    )
    return np.where(h <= H_TROPOPAUSE, troposphere, stratosphere)


def isa(altitude_m, isa_dev_k=0.0) -> Atmosphere:
    """Atmosphere at pressure altitude `altitude_m` with temperature offset `isa_dev_k`.

    θ = T/T_SL, δ = p/p_SL, σ = δ/θ and a = √(γ R T) (model-notes "Atmosphere"; the paper's
    ISA, its ref. [51]).
    Valid from −610 m to 20,000 m and for |ISA deviation| ≤ 50 K.
    """
    h = check_range("altitude_m", altitude_m, ALTITUDE_MIN_M, ALTITUDE_MAX_M, "m")
    dev = check_range("isa_dev_k", isa_dev_k, -ISA_DEV_LIMIT_K, ISA_DEV_LIMIT_K, "K")
    temperature = isa_temperature_k(h) + dev
    pressure = isa_pressure_pa(h) + 0.0 * dev
    theta = temperature / T_SL
    delta = pressure / P_SL
    return Atmosphere(
        temperature_k=temperature,
        pressure_pa=pressure,
        density_kg_m3=pressure / (R_AIR * temperature),
        theta=theta,
        delta=delta,
        sigma=delta / theta,
        speed_of_sound_m_s=np.sqrt(GAMMA * R_AIR * temperature),
    )
