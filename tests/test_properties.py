"""Property tests: the solver against an independent brute-force maximisation of SAR.

Random airplanes (polar, Korn and Lock parameters) and flight conditions within the model's
intended range; SAR for the brute force comes from `evaluate_at_mach` (the drag, fuel and range
modules), not from the solver's objective functions.
"""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrc_core import cruise_points, load_aircraft, mach_curve
from mrc_core.cruise import build_model, conditions, cost_ratio, evaluate_at_mach
from mrc_core.solver import M_HI, solve_econ, solve_lrc, solve_mrc

REFERENCE = load_aircraft()

airplanes = st.builds(
    lambda cd0, k, kappa, tc, slope, z, f, m: replace(
        REFERENCE,
        cd0=cd0,
        k_induced=k,
        korn_technology_factor=kappa,
        thickness_ratio=tc,
        korn_slope=slope,
        lock_factor_z=z,
        lift_factor_f=f,
        lock_exponent_m=m,
    ),
    st.floats(0.015, 0.030),
    st.floats(0.035, 0.060),
    st.floats(0.87, 0.955),
    st.floats(0.09, 0.14),
    st.floats(0.10, 0.14),
    st.floats(10.0, 30.0),
    st.floats(0.0, 0.008),
    st.sampled_from([3.0, 4.0, 4.5, 5.0]),
)
flight = st.fixed_dictionaries(
    {
        "altitude_ft": st.floats(25000.0, 41000.0),
        "weight_lb": st.floats(250000.0, 500000.0),
        "sweep_deg": st.floats(20.0, 40.0),
        "wing_area_ft2": st.floats(2600.0, 3600.0),
        "fuel_law": st.sampled_from(["b", "c", "d"]),
        "engine": st.sampled_from(["hbpr", "uhbpr"]),
        "wave_drag": st.booleans(),
    }
)
PROPERTY_SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


def brute_force_mrc(model):
    """Mach of maximum SAR on a grid over (0.2, M_HI], refined twice around the best cell."""
    low, high = 0.2, M_HI
    for points in (4001, 2001, 2001):
        grid = np.linspace(low, high, points)
        sar = evaluate_at_mach(model, grid, backend="numpy")["sar_nm_per_1000lb"]
        best = int(np.nanargmax(sar))
        step = grid[1] - grid[0]
        low, high = max(grid[best] - 2 * step, 0.2), min(grid[best] + 2 * step, M_HI)
    return grid[best], best == points - 1 and grid[best] >= M_HI - 1e-9


def model_for(airplane, inputs):
    inputs = dict(inputs)
    engine = inputs.pop("engine")
    return build_model(conditions(airplane, engine, **inputs))


@PROPERTY_SETTINGS
@given(airplanes, flight)
def test_mrc_matches_brute_force_and_dominates(airplane, inputs):
    model = model_for(airplane, inputs)
    mrc = solve_mrc(model.params, model.cond.wave)
    brute, at_top = brute_force_mrc(model)
    if not mrc.converged:
        # no interior maximum below M_HI: the brute force must find SAR still rising at the top
        assert at_top
        return
    assert abs(float(mrc.mach) - brute) <= 2e-6
    mach_grid = np.linspace(0.2, M_HI, 1501)
    sar_grid = evaluate_at_mach(model, mach_grid, backend="numpy")["sar_nm_per_1000lb"]
    sar_mrc = float(evaluate_at_mach(model, mrc.mach, backend="numpy")["sar_nm_per_1000lb"])
    assert sar_mrc >= np.nanmax(sar_grid) * (1 - 1e-12)


@PROPERTY_SETTINGS
@given(airplanes, flight)
def test_lrc_faster_and_wave_free_mrc_not_slower(airplane, inputs):
    model = model_for(airplane, inputs)
    mrc = solve_mrc(model.params, model.cond.wave)
    lrc = solve_lrc(model.params, model.cond.wave, mrc)
    if lrc.converged:
        assert lrc.mach > mrc.mach
        sar = evaluate_at_mach(model, np.array([mrc.mach, lrc.mach]), backend="numpy")[
            "sar_nm_per_1000lb"
        ]
        assert abs(sar[1] / sar[0] - 0.99) < 1e-9
    free_model = model_for(airplane, {**inputs, "wave_drag": False})
    wave_model = model_for(airplane, {**inputs, "wave_drag": True})
    free = solve_mrc(free_model.params, free_model.cond.wave)
    wave = solve_mrc(wave_model.params, wave_model.cond.wave)
    if free.converged and wave.converged:
        assert free.mach >= wave.mach - 1e-12
    if wave.converged and not free.converged:
        assert wave.mach < M_HI


@PROPERTY_SETTINGS
@given(airplanes, flight, st.lists(st.floats(0.0, 999.0), min_size=2, max_size=6))
def test_econ_mach_non_decreasing_in_cost_index(airplane, inputs, cost_indices):
    model = model_for(airplane, inputs)
    mrc = solve_mrc(model.params, model.cond.wave)
    machs = []
    for ci in sorted(cost_indices):
        econ = solve_econ(model.params, model.cond.wave, mrc, cost_ratio(model, ci, "boeing"))
        machs.append(float(econ.mach) if econ.converged else np.inf)
    assert all(b >= a - 1e-12 for a, b in zip(machs, machs[1:], strict=False))
    if mrc.converged and min(cost_indices) == 0.0:
        assert machs[0] == float(mrc.mach)


@PROPERTY_SETTINGS
@given(airplanes, flight, st.lists(st.floats(0.2, 0.99), min_size=1, max_size=40))
def test_fused_point_fields_equal_the_model_functions(airplane, inputs, machs):
    """The numba pass (`fields_kernel`) against the drag, thrust, fuel and range modules: every
    field, for random airplanes (non-integer Lock exponents too) and Mach numbers."""
    pytest.importorskip("numba")
    model = model_for(airplane, inputs)
    mach = np.array(machs)
    reference = evaluate_at_mach(model, mach, backend="numpy")
    fused = evaluate_at_mach(model, mach, backend="numba")
    for name, value in reference.items():
        if value.dtype.kind == "f":
            np.testing.assert_allclose(fused[name], value, rtol=1e-15, atol=0.0, err_msg=name)
        else:
            np.testing.assert_array_equal(fused[name], value, err_msg=name)


def brute_force_max_level(inputs: dict, grid) -> np.ndarray:
    """The fastest grid Mach with thrust ≥ drag (NaN where there is none), per condition."""
    margin = mach_curve(mach=grid[:, None], **inputs)["thrust_margin_lb"]
    level = margin >= 0.0
    fastest = np.where(level, grid[:, None], -np.inf).max(axis=0)
    return np.where(level.any(axis=0), fastest, np.nan)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_max_level_matches_brute_force_also_below_md(backend):
    """Max level is the fastest Mach where thrust (eq 24) ≥ drag (eq 9), against a 0.0001-step
    scan of M 0.2–0.999. Near a ceiling (one engine out, TOGA) level flight may exist only
    below M_MD, since thrust lapses with speed: such points must be found, not called 'no level
    flight'."""
    rng = np.random.default_rng(7)
    n = 400
    inputs = {
        "altitude_ft": np.append(rng.uniform(30000, 45000, n), 36549.8),
        "weight_lb": np.append(rng.uniform(250000, 500000, n), 303564.0),
        "engine": "uhbpr",
        "engines_operating": 1,
        "rating": "toga",
    }
    grid = np.arange(0.2, 0.999, 1e-4)
    brute = brute_force_max_level(inputs, grid)
    points = cruise_points(points=("md", "max_level"), backend=backend, **inputs)
    level, md = points["max_level"], points["md"]
    behind = level["converged"] & (level["mach"] < md["mach"])
    assert behind.sum() >= 2  # the case that the [M_MD, M 0.999] bracket alone misses
    assert np.array_equal(level["converged"], np.isfinite(brute))
    found = level["converged"]
    assert np.all(np.abs(level["mach"][found] - brute[found]) <= 1.5e-4)
    assert np.all(np.abs(level["thrust_margin_lb"][found]) < 1e-6)
