"""Published values of Wislicenus & Daidzic (2022): Table 4 and the in-text numbers."""

import numpy as np
import pytest

from mrc_core import cruise_points, mach_curve

# Table 4 (ISA, FL330, W = 400,000 lb, HBPR): case → fuel law, and per wave-drag setting the
# published (M_MRC, range_nm). Tolerances: M ±0.002, range ±0.5 % (the paper prints 3 decimals).
TABLE_4 = {
    ("b", False): (0.935, 10036),
    ("c", False): (0.797, 6055),
    ("d", False): (0.838, 6049),
    ("b", True): (0.797, 9440),
    ("c", True): (0.763, 6005),
    ("d", True): (0.778, 5931),
}


@pytest.mark.parametrize("backend", ["numpy", "auto"])
@pytest.mark.parametrize(("law", "wave"), list(TABLE_4))
def test_table_4(law, wave, backend):
    mach, range_nm = TABLE_4[(law, wave)]
    mrc = cruise_points(fuel_law=law, wave_drag=wave, backend=backend)["mrc"]
    assert bool(mrc["converged"])
    assert float(mrc["mach"]) == pytest.approx(mach, abs=0.002)
    assert float(mrc["range_nm"]) == pytest.approx(range_nm, rel=0.005)


def test_table_4_percent_changes():
    """The bracketed wave-drag penalties of Table 4: range −5.9/−0.8/−1.9 %, M −14.8/−4.2/−7.2 %."""
    published = {"b": (-5.9, -14.8), "c": (-0.8, -4.2), "d": (-1.9, -7.2)}
    for law, (range_pct, mach_pct) in published.items():
        free = cruise_points(fuel_law=law, wave_drag=False)["mrc"]
        wave = cruise_points(fuel_law=law, wave_drag=True)["mrc"]
        assert 100 * (wave["range_nm"] / free["range_nm"] - 1) == pytest.approx(range_pct, abs=0.15)
        assert 100 * (wave["mach"] / free["mach"] - 1) == pytest.approx(mach_pct, abs=0.3)


def test_sar_at_5000_ft_and_fl330():
    """§4: law-(d) SAR is 22.5 nm/1000 lb at 5,000 ft and almost 33 at FL330 (W = 400,000 lb)."""
    sar = cruise_points(altitude_ft=[5000.0, 33000.0])["mrc"]["sar_nm_per_1000lb"]
    assert sar[0] == pytest.approx(22.5, abs=0.05)
    assert sar[1] == pytest.approx(33.0, abs=0.5)
    assert sar[1] < 33.0


def test_mrc_below_critical_mach_up_to_about_28000_ft():
    """§4: M_MRC < M_CR (no wave drag at MRC) until up to about 28,000 ft."""
    altitudes = np.arange(5000.0, 40001.0, 1000.0)
    mrc = cruise_points(altitude_ft=altitudes)["mrc"]
    subcritical = mrc["cd_wave"] == 0.0
    crossover = altitudes[np.argmin(subcritical)]
    assert subcritical[altitudes < 27000].all()
    assert not subcritical[altitudes >= 29000].any()
    assert 27000 <= crossover <= 29000


def test_wave_drag_share_at_mrc_and_at_mach_080_with_315_deg_sweep():
    """§4: at MRC ≈ 0.78 wave drag is ~1 % of drag; at M 0.80 with Λ = 31.5° C_Dw = 0.00148,
    C_D = 0.03395, 4.4 % of the total (within one unit of the last printed digit)."""
    mrc = cruise_points()["mrc"]
    assert float(mrc["mach"]) == pytest.approx(0.78, abs=0.005)
    assert float(mrc["wave_drag_fraction"]) == pytest.approx(0.01, abs=0.003)
    at = mach_curve(mach=0.80, sweep_deg=31.5)
    assert float(at["cd_wave"]) == pytest.approx(0.00148, abs=0.00001)
    assert float(at["cd"]) == pytest.approx(0.03395, abs=0.00001)
    assert float(at["wave_drag_fraction"]) == pytest.approx(0.044, abs=0.0005)


def test_lrc_and_md_relations():
    """§4: M_MRC is 10–32 % above M_MD at high altitude; M_LRC is typically M_MRC + 0.02."""
    result = cruise_points(altitude_ft=[31000.0, 33000.0, 35000.0, 37000.0])
    ratio = result["mrc"]["mach"] / result["md"]["mach"]
    assert ((ratio > 1.05) & (ratio < 1.32)).all()
    delta = result["lrc"]["mach"] - result["mrc"]["mach"]
    assert ((delta > 0.01) & (delta < 0.04)).all()
    lrc_sar = result["lrc"]["sar_nm_per_1000lb"] / result["mrc"]["sar_nm_per_1000lb"]
    np.testing.assert_allclose(lrc_sar, 0.99, rtol=1e-9)


def test_table_7_condition_is_subcritical_at_mrc():
    """Table 7 text: at 350,000 lb and 35,000 ft, M_CR is about 0.72–0.75, little wave drag."""
    mrc = cruise_points(altitude_ft=35000.0, weight_lb=350000.0)["mrc"]
    assert 0.70 < float(mrc["mach_cr"]) < 0.76
    assert float(mrc["wave_drag_fraction"]) < 0.02
