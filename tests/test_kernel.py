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
    solve_mrc_lrc_econ_multi,
    solve_mrc_lrc_econ_robust,
)

N = 1500
ITERATION_SLACK = 6  # the fast path's own counts (per stage, from model starts)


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
    """Same flags, Mach within 1e-10; iterations exactly equal where the robust path redid the
    point from the start (`fallback_mask` 1, 2: MRC failed a check), at most ITERATION_SLACK
    more elsewhere (`fallback=None`: bound only). Where only LRC or ECON failed (3, 4), the
    robust path solves them from the fast path's verified MRC, so the counts are mixed."""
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
            redone = (fallback == 1) | (fallback == 2)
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


def test_envelope_block_path_is_bitwise_the_per_point_solve():
    """The lockstep-block M_MD and max-level solves take the per-point solves' iterates: the
    same Mach bit for bit, flags and iterations, for every case the block path takes (no
    Prandtl–Glauert, m of 2, 3, 4) and beside the points it leaves to the per-point solves."""
    from mrc_core.cruise import build_model, conditions, thrust_coefficients
    from mrc_core.envelope_kernel import block_path_points, solve_min_drag_max_level

    rng = np.random.default_rng(11)
    n = 6000
    model = build_model(
        conditions(
            altitude_ft=rng.uniform(5000, 45000, n),
            weight_lb=rng.uniform(200000, 560000, n),
            sweep_deg=rng.uniform(0, 45, n),
            wave_drag=rng.random(n) < 0.7,
        )
    )
    lock = rng.choice([2.0, 3.0, 4.0, 4.0, 4.0, 4.5, 5.0], n)
    pg = (rng.random(n) < 0.1).astype(float)
    params = model.params._replace(m=lock, prandtl_glauert=pg)
    assert 0.4 < block_path_points(params).mean() < 0.9  # both paths are exercised
    thrust = thrust_coefficients(model)
    block = solve_min_drag_max_level(params, model.cond.wave, thrust)
    per_point = solve_min_drag_max_level(params, model.cond.wave, thrust, robust=True)
    for name in ("md", "max_level"):
        _assert_identical(block[name], per_point[name], name)
    flags = per_point["max_level"].converged
    assert flags.mean() > 0.5 and not flags.all()  # both outcomes are exercised
    assert (per_point["md"].iterations > 3).mean() > 0.2  # wave drag at M_MD: real iterations


def _assert_identical(a, b, name):
    np.testing.assert_array_equal(a.mach, b.mach, err_msg=name)  # bitwise (NaN where not)
    np.testing.assert_array_equal(a.converged, b.converged, err_msg=name)
    np.testing.assert_array_equal(a.iterations, b.iterations, err_msg=name)
    assert a.mach.shape == b.mach.shape and a.mach.dtype == b.mach.dtype


@pytest.mark.parametrize("prandtl_glauert", [False, True])
@pytest.mark.parametrize("law", ["b", "d"])
def test_multi_cost_ratios_identical_to_single_calls(law, prandtl_glauert):
    """One pass for several cost ratios gives, per ratio, exactly the single call's ECON (and
    its MRC, LRC): per point and cost ratio, including the points the robust path solves
    (Prandtl–Glauert: all; CI lost in rounding at MRC; a zero and a shared cost ratio)."""
    model, ratio = _wide_model(
        load_aircraft(), law, np.arange(900) % 3 != 0, 17, 900, prandtl_glauert=prandtl_glauert
    )
    ratios = [ratio, np.zeros_like(ratio), 2.5 * ratio, float(np.median(ratio)), 1e-9 * ratio]
    multi = solve_mrc_lrc_econ_multi(model.params, model.cond.wave, ratios)
    assert set(multi) == {"mrc", "lrc", "econ"} and len(multi["econ"]) == len(ratios)
    lrc_only = solve_mrc_lrc_econ(model.params, model.cond.wave, None)
    _assert_identical(multi["lrc"], lrc_only["lrc"], "lrc")
    fell_back = np.zeros(ratio.shape, dtype=bool)
    for k, r in enumerate(ratios):
        single = solve_mrc_lrc_econ(model.params, model.cond.wave, r)
        for name in ("mrc", "lrc"):
            _assert_identical(multi[name], single[name], f"{name} (ratio {k})")
        _assert_identical(multi["econ"][k], single["econ"], f"econ {k}")
        fell_back |= fallback_mask(model.params, model.cond.wave, r) > 0
        if k in (0, 1):  # and numpy's answer
            _assert_same(solve_speeds(model, r, "numpy"), single)
    assert fell_back.any()  # the robust path is exercised
    assert np.all(
        multi["econ"][1].mach[multi["mrc"].converged] == multi["mrc"].mach[multi["mrc"].converged]
    )  # CI 0: ECON is MRC
    without_lrc = solve_mrc_lrc_econ_multi(model.params, model.cond.wave, ratios, lrc=False)
    assert set(without_lrc) == {"mrc", "econ"}
    _assert_identical(without_lrc["econ"][2], multi["econ"][2], "econ without lrc")


def test_multi_scalar_point_and_empty():
    model = build_model(conditions())
    ratios = [cost_ratio(model, ci, "boeing") for ci in (0.0, 50.0, 100.0)]
    multi = solve_mrc_lrc_econ_multi(model.params, model.cond.wave, ratios)
    for k, r in enumerate(ratios):
        _assert_identical(
            multi["econ"][k], solve_mrc_lrc_econ(model.params, model.cond.wave, r)["econ"], "econ"
        )
        assert multi["econ"][k].mach.shape == ()
    assert float(multi["econ"][0].mach) == float(multi["mrc"].mach)
    assert float(multi["econ"][2].mach) > float(multi["econ"][1].mach) > float(multi["mrc"].mach)
    empty = solve_mrc_lrc_econ_multi(model.params, model.cond.wave, [])
    assert set(empty) == {"mrc", "lrc", "econ"} and empty["econ"] == []


def _slice_params(params, sl, n):
    return params._replace(
        **{
            name: np.asarray(v)[sl]
            for name, v in params._asdict().items()
            if name != "law" and np.ndim(v) and np.shape(v)[-1] == n
        }
    )


@pytest.mark.parametrize("law", ["c", "d"])
def test_fast_path_result_does_not_depend_on_the_other_points(law):
    """A point's roots are the same bits whichever points share its lockstep block (stages stop
    when their block is done and step only the live points late on; a frozen point keeps its
    state): solving a shifted slice gives exactly the full call's values."""
    n = 2000
    model, ratio = _random_model("uhbpr", law, np.arange(n) % 4 != 0, 29, n=n)
    params, wave = model.params, np.asarray(model.cond.wave, dtype=float)
    ratios = [ratio, 3.0 * ratio]
    full = solve_mrc_lrc_econ_multi(params, wave, ratios)
    for start in (37, 129):
        sl = slice(start, None)
        part = solve_mrc_lrc_econ_multi(
            _slice_params(params, sl, n), wave[sl], [r[sl] for r in ratios]
        )
        for name in ("mrc", "lrc"):
            whole = full[name]
            _assert_identical(
                type(whole)(whole.mach[sl], whole.converged[sl], whole.iterations[sl]),
                part[name],
                name,
            )
        for k in range(len(ratios)):
            whole = full["econ"][k]
            _assert_identical(
                type(whole)(whole.mach[sl], whole.converged[sl], whole.iterations[sl]),
                part["econ"][k],
                f"econ {k}",
            )


def _fields_agree(reference, fused, label):
    """Same shapes, dtypes, NaN pattern and flags; floats within 1e-15 relative (the fused pass
    repeats the numpy path's operations in its order: only pow may round differently)."""
    from mrc_core.cruise import POINT_FIELDS

    assert list(fused) == list(reference)
    for name in reference:
        ref, got = np.asarray(reference[name]), np.asarray(fused[name])
        assert got.shape == ref.shape and got.dtype == ref.dtype, (label, name)
        if ref.dtype.kind != "f":
            np.testing.assert_array_equal(got, ref, err_msg=f"{label} {name}")
            continue
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ref), err_msg=f"{label} {name}")
        np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0.0, err_msg=f"{label} {name}")
    assert set(reference) <= set(POINT_FIELDS)


@pytest.mark.parametrize("law", ["a", "b", "c", "d"])
def test_fused_point_fields_equal_the_numpy_path(law):
    """`evaluate_at_mach` on the numba backend (`fields_kernel`) against the numpy path, every
    field: Mach across the wave-drag onset and beyond the thrust limit, NaN Mach (a root that
    did not converge), wave drag on and off per point, and the Prandtl–Glauert polar."""
    from mrc_core.cruise import evaluate_at_mach

    rng = np.random.default_rng(11)
    n = 400
    for prandtl_glauert in (False, True):
        cond = conditions(
            fuel_law=law,
            prandtl_glauert=prandtl_glauert,
            weight_lb=rng.uniform(150e3, 500e3, n),
            altitude_ft=rng.uniform(5e3, 45e3, n),
            sweep_deg=rng.uniform(15.0, 40.0, n),
            wave_drag=rng.uniform(size=n) < 0.7,
        )
        model = build_model(cond)
        mach = rng.uniform(0.3, 0.97, (3, n))
        mach[1, ::9] = np.nan
        reference = evaluate_at_mach(model, mach, backend="numpy")
        fused = evaluate_at_mach(model, mach, backend="numba")
        _fields_agree(reference, fused, f"law {law} PG {prandtl_glauert}")
        wave = reference["cd_wave"][np.isfinite(mach)]
        assert np.any(wave > 0.0) and np.any(wave == 0.0)  # both sides of the onset
        margin = reference["thrust_margin_lb"][np.isfinite(mach)]
        assert np.any(margin > 0.0) and np.any(margin < 0.0)  # both sides of the thrust limit


def test_fused_point_fields_shapes_subsets_and_lock_exponents():
    """Broadcasting as numpy does (conditions on trailing axes or not, scalar Mach or
    condition, empty), a subset of fields in the caller's order, non-integer and integer m."""
    from mrc_core.cruise import evaluate_at_mach

    base = load_aircraft()
    for m in (4.0, 3.5, 2.0):
        aircraft = dataclasses.replace(base, lock_exponent_m=m)
        per_point = build_model(conditions(aircraft, weight_lb=np.linspace(3e5, 5e5, 7)))
        column = build_model(conditions(aircraft, weight_lb=np.linspace(3e5, 5e5, 4)[:, None]))
        single = build_model(conditions(aircraft))
        cases = [
            (per_point, np.linspace(0.7, 0.9, 7)),
            (per_point, np.linspace(0.7, 0.9, 14).reshape(2, 7)),
            (per_point, np.linspace(0.7, 0.9, 5)[:, None]),  # → (5, 7)
            (per_point, 0.84),
            (column, np.linspace(0.7, 0.9, 3)),  # conditions (4, 1): not the trailing axes
            (single, np.linspace(0.6, 0.95, 9)),
            (single, 0.84),
            (per_point, np.zeros((0, 7))),
        ]
        for model, mach in cases:
            subset = ("thrust_feasible", "range_nm", "mach", "cd_wave", "range_nm")
            for fields in (None, subset):  # a subset in the caller's order, a field twice
                kwargs = {} if fields is None else {"fields": fields}
                reference = evaluate_at_mach(model, mach, backend="numpy", **kwargs)
                fused = evaluate_at_mach(model, mach, backend="numba", **kwargs)
                _fields_agree(reference, fused, f"m {m} mach shape {np.shape(mach)}")


def test_fused_point_fields_per_condition_last_axis():
    """`per_condition_last`: Mach numbers per condition on a last axis (a sweep's cost indices,
    one table row per point and cost index) give the fields of each column evaluated alone,
    on both backends, with the root's flags and iterations carried along."""
    from mrc_core.cruise import evaluate_at_mach
    from mrc_core.solver import Root

    model, _ = _random_model("hbpr", "d", True, seed=5, n=50)
    rng = np.random.default_rng(2)
    mach = rng.uniform(0.6, 0.9, (50, 3))
    mach[4, 1] = np.nan
    root = Root(mach, np.isfinite(mach), rng.integers(1, 9, (50, 3)))
    for backend in ("numpy", "numba"):
        both = evaluate_at_mach(model, mach, root, backend=backend, per_condition_last=True)
        for k in range(3):
            column = Root(mach[:, k], root.converged[:, k], root.iterations[:, k])
            alone = evaluate_at_mach(model, mach[:, k], column, backend="numpy")
            _fields_agree(alone, {name: v[:, k] for name, v in both.items()}, f"{backend} {k}")
        with pytest.raises(ValueError, match=r"mach shape \(3, 50\): expected"):
            evaluate_at_mach(model, mach.T, backend=backend, per_condition_last=True)


@pytest.mark.parametrize("module", ["kernel", "fields_kernel", "envelope_kernel"])
def test_compiled_modules_name_the_sources_they_freeze(module):
    """numba caches a compiled kernel by its own file only: each kernel module records the
    digests of the modules whose functions and constants it compiles in, so that a change
    there (a new TOLERANCE, an edited objective) must touch the kernel's file, and the stale
    cached kernels are rebuilt instead of silently reused."""
    import hashlib
    import importlib
    from pathlib import Path

    compiled = importlib.import_module(f"mrc_core.{module}")
    package = Path(compiled.__file__).parent
    for name, digest in compiled.COMPILED_FROM.items():
        actual = hashlib.sha256((package / name).read_bytes()).hexdigest()[:16]
        assert actual == digest, (
            f"{name} changed: set {module}.COMPILED_FROM[{name!r}] = {actual!r}"
        )
