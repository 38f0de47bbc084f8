"""The fused numba kernel agrees with the pure-numpy solver point for point.

The kernel's fast path (fixed-count lockstep Newton on pow-free residuals from model starts)
counts its own iterations: where it answers, iterations ≤ numpy's + ITERATION_SLACK (in practice
fewer); where it hands a point to the robust path, the iterations are numpy's exactly.
"""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("numba")

from mrc_core.aircraft import load_aircraft  # noqa: E402
from mrc_core.cruise import build_model, conditions, cost_ratio, solve_speeds  # noqa: E402
from mrc_core.kernel import (  # noqa: E402
    fallback_mask,
    solve_mrc_lrc_econ,
    solve_mrc_lrc_econ_robust,
)

N = 1500
ITERATION_SLACK = 6  # ECON: 8 fixed fast steps vs numpy's count from its 1.02·M_MRC start


def _random_model(engine, law, wave, seed, n=N):
    rng = np.random.default_rng(seed)
    cond = conditions(
        engine=engine,
        fuel_law=law,
        wave_drag=wave,
        weight_lb=rng.uniform(150e3, 500e3, n),
        altitude_ft=rng.uniform(5e3, 45e3, n),
        sweep_deg=rng.uniform(15.0, 40.0, n),
        wing_area_ft2=rng.uniform(2400.0, 3800.0, n),
    )
    model = build_model(cond)
    ci = rng.uniform(0.0, 300.0, n)
    ci[::7] = 0.0  # CI = 0: ECON is MRC
    return model, cost_ratio(model, ci, "boeing")


def _assert_same(reference, kernel, fallback=None):
    """Same flags, Mach within 1e-10; iterations exactly equal where the robust path answered
    (`fallback_mask`), at most ITERATION_SLACK more elsewhere (`fallback=None`: bound only)."""
    assert set(reference) == set(kernel)
    for name in reference:
        ref, ker = reference[name], kernel[name]
        assert ker.mach.shape == ref.mach.shape
        np.testing.assert_array_equal(ker.converged, ref.converged, err_msg=name)
        ok = ref.converged
        assert np.all(np.isnan(ker.mach[~ok])), name
        assert np.max(np.abs(ker.mach[ok] - ref.mach[ok]), initial=0.0) <= 1e-10, name
        assert np.all(ker.iterations <= ref.iterations + ITERATION_SLACK), name
        if fallback is not None:
            # the robust path redoes MRC only where MRC itself failed a check (stage 1, 2)
            redone = (fallback == 1) | (fallback == 2) if name == "mrc" else fallback > 0
            robust = np.broadcast_to(redone, ref.iterations.shape)
            np.testing.assert_array_equal(
                ker.iterations[robust], ref.iterations[robust], err_msg=name
            )


@pytest.mark.parametrize("engine", ["hbpr", "uhbpr"])
@pytest.mark.parametrize("law", ["a", "b", "c", "d"])
@pytest.mark.parametrize("wave", [True, False])
def test_kernel_matches_numpy(engine, law, wave):
    seed = hash((engine, law, wave)) % 2**32
    model, ratio = _random_model(engine, law, wave, seed)
    reference = solve_speeds(model, ratio, "numpy")
    kernel = solve_mrc_lrc_econ(model.params, model.cond.wave, ratio)
    _assert_same(reference, kernel)


def test_non_converged_points_agree():
    """Law b without wave drag: the free MRC (M 0.935 at FL330) leaves LRC beyond M 0.999."""
    model, ratio = _random_model("hbpr", "b", False, 7)
    reference = solve_speeds(model, ratio, "numpy")
    assert not reference["lrc"].converged.all()  # the case is exercised
    _assert_same(reference, solve_mrc_lrc_econ(model.params, model.cond.wave, ratio))


def test_mixed_wave_and_without_cost_ratio():
    model, _ = _random_model("uhbpr", "d", np.arange(N) % 2 == 0, 11)
    reference = solve_speeds(model, None, "numpy")
    kernel = solve_mrc_lrc_econ(model.params, model.cond.wave, None)
    assert set(kernel) == {"mrc", "lrc"}
    _assert_same(reference, kernel)
    alone = solve_mrc_lrc_econ(model.params, model.cond.wave, None, lrc=False)
    assert set(alone) == {"mrc"}
    np.testing.assert_array_equal(alone["mrc"].mach, kernel["mrc"].mach)


def test_reference_case_scalar_and_iterations():
    """Table 4 case III (law d, FL330, 400,000 lb, wave drag): M_MRC 0.778, few iterations."""
    model = build_model(conditions())
    ratio = cost_ratio(model, 50.0, "boeing")
    kernel = solve_mrc_lrc_econ(model.params, model.cond.wave, ratio)
    reference = solve_speeds(model, ratio, "numpy")
    _assert_same(reference, kernel)
    assert kernel["mrc"].mach.shape == ()
    assert abs(float(kernel["mrc"].mach) - 0.778) < 5e-4
    for name in ("mrc", "lrc", "econ"):
        assert kernel[name].converged
        assert kernel[name].iterations <= 40


def test_backend_numba_through_solve_speeds():
    model, ratio = _random_model("hbpr", "d", True, 3, n=200)
    _assert_same(solve_speeds(model, ratio, "numpy"), solve_speeds(model, ratio, "numba"))


def test_robust_kernel_matches_numpy_exactly():
    """The robust path alone (the fast path's fallback) has numpy's iteration counts too."""
    model, ratio = _random_model("uhbpr", "d", True, 5)
    reference = solve_speeds(model, ratio, "numpy")
    robust = solve_mrc_lrc_econ_robust(model.params, model.cond.wave, ratio)
    for name in reference:
        np.testing.assert_array_equal(robust[name].converged, reference[name].converged)
        np.testing.assert_array_equal(robust[name].iterations, reference[name].iterations)
        ok = reference[name].converged
        assert np.max(np.abs(robust[name].mach[ok] - reference[name].mach[ok])) <= 1e-10


def _wide_model(aircraft, law, wave, seed, n, prandtl_glauert=False):
    rng = np.random.default_rng(seed)
    cond = conditions(
        aircraft=aircraft,
        engine=("hbpr", "uhbpr")[seed % 2],
        fuel_law=law,
        wave_drag=wave,
        weight_lb=rng.uniform(160e3, 600e3, n),
        altitude_ft=rng.uniform(0.0, 51e3, n),
        sweep_deg=rng.uniform(0.0, 45.0, n),
        wing_area_ft2=rng.uniform(2000.0, 4000.0, n),
        prandtl_glauert=prandtl_glauert,
    )
    model = build_model(cond)
    ci = rng.uniform(0.0, 500.0, n)
    ci[::5] = 0.0
    ci[1::11] = 1e-9  # a cost index lost in rounding at MRC: left to the robust path
    return model, cost_ratio(model, ci, "boeing")


@pytest.mark.parametrize("law", ["a", "b", "c", "d"])
def test_fast_path_wide_random(law):
    """≥ 20,000 points over the four laws: wave on/off (mixed), Lock m = 2..5 and 3.5, wide
    weight/altitude/sweep; the fast path answers most, the robust path the rest."""
    base = load_aircraft()
    handled = 0
    total = 0
    for j, m in enumerate((4.0, 2.0, 3.0, 5.0, 3.5)):
        aircraft = dataclasses.replace(base, lock_exponent_m=m)
        n = 1200
        wave = np.arange(n) % 3 != 0
        model, ratio = _wide_model(aircraft, law, wave, 100 * j + ord(law), n)
        reference = solve_speeds(model, ratio, "numpy")
        fallback = fallback_mask(model.params, model.cond.wave, ratio)
        _assert_same(reference, solve_mrc_lrc_econ(model.params, model.cond.wave, ratio), fallback)
        if m == 3.5:
            assert np.all(fallback > 0)  # non-integer Lock exponent: robust path only
        else:
            handled += np.count_nonzero(fallback == 0)
            total += n
    assert handled > 0.5 * total  # wide ranges: LRC beyond M 0.999, CI lost in rounding, ...


def test_prandtl_glauert_falls_back():
    model, ratio = _wide_model(load_aircraft(), "d", True, 3, 2000, prandtl_glauert=True)
    fallback = fallback_mask(model.params, model.cond.wave, ratio)
    assert np.all(fallback == 1)
    reference = solve_speeds(model, ratio, "numpy")
    _assert_same(reference, solve_mrc_lrc_econ(model.params, model.cond.wave, ratio), fallback)


def test_fast_path_mrc_alone_and_scalar_fields():
    """MRC alone (no LRC/ECON stages) and every field shared (length-1) but one."""
    model, ratio = _random_model("hbpr", "d", True, 21, n=3000)
    reference = solve_speeds(model, None, "numpy")
    alone = solve_mrc_lrc_econ(model.params, model.cond.wave, None, lrc=False)
    fallback = fallback_mask(model.params, model.cond.wave, None, lrc=False)
    _assert_same({"mrc": reference["mrc"]}, alone, fallback)
    assert np.mean(fallback == 0) > 0.95


def test_min_drag_and_max_level_kernel_equals_numpy_path():
    """M_MD and max-level (MCT, AEO and OEI) agree exactly with solver.py, flags and iterations."""
    from mrc_core.cruise import build_model, conditions, solve_envelope

    rng = np.random.default_rng(7)
    n = 4000
    for law, operating in (("b", 2), ("d", 2), ("d", 1)):
        model = build_model(
            conditions(
                fuel_law=law,
                engines_operating=operating,
                altitude_ft=rng.uniform(5000, 45000, n),
                weight_lb=rng.uniform(250000, 500000, n),
                sweep_deg=rng.uniform(20, 40, n),
                wave_drag=rng.random(n) < 0.5,
            )
        )
        fast, reference = solve_envelope(model, "numba"), solve_envelope(model, "numpy")
        for name in ("md", "max_level"):
            np.testing.assert_array_equal(fast[name].converged, reference[name].converged)
            np.testing.assert_allclose(fast[name].mach, reference[name].mach, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(fast[name].iterations, reference[name].iterations)
        assert reference["max_level"].converged.any() and not reference["max_level"].converged.all()
