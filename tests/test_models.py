"""Unit models: ISA, eq 13, Korn/Lock (eq 10, 12, 16), fuel laws (eq 25–26), thrust (eq 24)."""

import json

import numpy as np
import pytest

from mrc_core import atmosphere, drag, fuel, thrust
from mrc_core.critical_mach import critical_mach_from_cp, sonic_pressure_coefficient
from mrc_core.units import FT_TO_M


def test_critical_mach_worked_examples_eq13():
    """§2.1: C_p,inc = −0.70 at Λ = 35° gives M_CR,n = 0.6645373, M_CR = 0.8112502,
    C_p,cmpr = −0.936762; Λ = 31.5° gives M_CR = 0.7793878 — to 6 significant digits."""
    at_35 = critical_mach_from_cp(-0.70, 35.0)
    assert at_35.mach_cr_normal == pytest.approx(0.6645373, rel=1e-6)
    assert at_35.mach_cr == pytest.approx(0.8112502, rel=1e-6)
    assert at_35.cp_compressible == pytest.approx(-0.936762, rel=1e-6)
    assert critical_mach_from_cp(-0.70, 31.5).mach_cr == pytest.approx(0.7793878, rel=1e-6)


def test_sonic_pressure_coefficient_is_the_isentropic_value():
    """At M = 1 the sonic C_p is 0; the γ/(γ−1) exponent gives the textbook −0.4346 at M 0.8."""
    assert sonic_pressure_coefficient(1.0) == pytest.approx(0.0, abs=1e-15)
    assert sonic_pressure_coefficient(0.8) == pytest.approx(-0.4346, abs=5e-5)


def test_critical_mach_cli_json(run_mrc):
    out = run_mrc("critical-mach", "--cp-inc", "-0.70", "--sweep-deg", "35", "--json", check=True)
    values = json.loads(out.stdout)
    assert set(values) == {"mach_cr_normal", "mach_cr", "cp_compressible"}
    assert values["mach_cr"] == pytest.approx(0.8112502, rel=1e-6)


@pytest.mark.parametrize(
    ("altitude_ft", "temperature_k", "pressure_pa"),
    [
        (0, 288.15, 101325.0),
        (36089.24, 216.65, 22632.06),
        (50000, 216.65, 11597.3),
        (65616, 216.65, 5474.9),
    ],
)
def test_isa_reference_values(altitude_ft, temperature_k, pressure_pa):
    """ICAO standard atmosphere table values (T exact, p to 0.01 %)."""
    atm = atmosphere.isa(altitude_ft * FT_TO_M)
    assert float(atm.temperature_k) == pytest.approx(temperature_k, abs=1e-6)
    assert float(atm.pressure_pa) == pytest.approx(pressure_pa, rel=1e-4)
    assert float(atm.sigma) == pytest.approx(float(atm.delta / atm.theta))


def test_isa_deviation_keeps_pressure_and_lowers_density():
    cold, hot = atmosphere.isa(10000.0, -15.0), atmosphere.isa(10000.0, 15.0)
    assert float(cold.pressure_pa) == float(hot.pressure_pa)
    assert float(hot.density_kg_m3) < float(cold.density_kg_m3)
    assert float(hot.speed_of_sound_m_s) == pytest.approx(np.sqrt(1.4 * 287.05287 * (223.15 + 15)))


def test_korn_and_drag_rise_criterion():
    """Eq 12 at the reference wing and the ∂C_Dw/∂M = 0.1 criterion at M_DD (model-notes)."""
    sweep = np.radians(35.0)
    mdd0 = drag.korn_mach_dd_zero_lift(sweep, 0.94, 0.12)
    assert mdd0 == pytest.approx(0.94 / np.cos(sweep) - 0.12 / np.cos(sweep) ** 2)
    cl = 0.5
    mdd = drag.korn_mach_dd(cl, sweep, 0.94, 0.12, 0.14)
    assert mdd == pytest.approx(mdd0 - 0.14 * cl / np.cos(sweep) ** 3)
    mcr = drag.critical_mach_from_mdd(mdd, 4, 20)
    # with C_Dw = z·x^m and x = M − M_CR (f = 0), the slope at M_DD is exactly 0.1
    h = 1e-7
    slope = (
        drag.lock_wave_drag(mdd + h, mcr, cl, 4, 20, 0.0)
        - drag.lock_wave_drag(mdd - h, mcr, cl, 4, 20, 0.0)
    ) / (2 * h)
    assert slope == pytest.approx(0.1, rel=1e-6)
    assert drag.lock_wave_drag(mcr - 0.01, mcr, cl, 4, 20, 0.005) == 0.0


def test_fuel_laws():
    theta, mach, n = 0.75, 0.8, 0.8
    assert fuel.tsfc("a", 0.4, theta, mach, n) == pytest.approx(0.4)
    assert fuel.tsfc("b", 0.4, theta, mach, n) == pytest.approx(0.4 * np.sqrt(theta))
    assert fuel.tsfc("c", 0.4, theta, mach, 0.55) == pytest.approx(
        1.8 * 0.4 * np.sqrt(theta) * mach**0.55
    )
    assert fuel.tsfc("d", 0.4, theta, mach, n) == pytest.approx(0.4 * np.sqrt(theta) * 1.8**0.8)


def test_thrust_model_eq24():
    """T = n_e·T0·σ^s·(1 + d1 v + d2 v²) with v in ft/s; OEI halves a twin's thrust."""
    v_ft_s = 800.0
    aeo = thrust.thrust_available_n(
        0.3, v_ft_s * FT_TO_M, static_thrust_n=54000.0, d1=-8.5e-4, d2=5.5e-7, engines_operating=2
    )
    expected = 2 * 54000.0 * 0.3**0.7 * (1 - 8.5e-4 * v_ft_s + 5.5e-7 * v_ft_s**2)
    assert aeo == pytest.approx(expected)
    oei = thrust.thrust_available_n(
        0.3, v_ft_s * FT_TO_M, static_thrust_n=54000.0, d1=-8.5e-4, d2=5.5e-7, engines_operating=1
    )
    assert oei == pytest.approx(aeo / 2)
