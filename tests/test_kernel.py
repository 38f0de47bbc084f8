"""The fused numba kernel agrees with the pure-numpy solver point for point."""

import numpy as np
import pytest

pytest.importorskip("numba")

from mrc_core.cruise import build_model, conditions, cost_ratio, solve_speeds  # noqa: E402
from mrc_core.kernel import solve_mrc_lrc_econ  # noqa: E402

N = 1500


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


def _assert_same(reference, kernel):
    assert set(reference) == set(kernel)
    for name in reference:
        ref, ker = reference[name], kernel[name]
        assert ker.mach.shape == ref.mach.shape
        np.testing.assert_array_equal(ker.converged, ref.converged, err_msg=name)
        ok = ref.converged
        assert np.all(np.isnan(ker.mach[~ok])), name
        assert np.max(np.abs(ker.mach[ok] - ref.mach[ok]), initial=0.0) <= 1e-10, name
        np.testing.assert_array_equal(ker.iterations, ref.iterations, err_msg=name)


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
