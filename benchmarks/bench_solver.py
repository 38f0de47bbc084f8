"""Throughput of the fused numba kernel vs the numpy path, and accuracy vs scipy.

Solves MRC, LRC and ECON for N random points (default 1,000,000; half HBPR, half UHBPR; fuel
law d, wave drag on, Boeing cost index 0–200), one vectorised call per engine:

  (a) MRC alone by the kernel, (b) MRC + LRC + ECON by the kernel, (c) MRC by the numpy path
  (the reference), (d) the first 2,000 points by scipy.optimize.minimize_scalar (bounded) on
  −SAR, then polished by brentq on dH/dM around scipy's optimum, (e) MRC + LRC + ECON for three
  cost indices (the drawn one, half and twice it) in one `solve_mrc_lrc_econ_multi` call.

`reference_points_per_s` in the JSON line is per-point scipy and `speedup` is kernel MRC
points/s over it (the issue's "speedup ≥ 1,500× over per-point scipy"); the numpy-path rate is
printed on its own line. The
load average is printed too: the machine may be shared.

Prints the issue's targets beside this run's values (met or missed, not asserted) and ends
with one JSON line. Run `python benchmarks/bench_solver.py --points 100000` for a quick run.
"""

import argparse
import json
import os
import time
import tracemalloc

import numpy as np
import psutil
from scipy.optimize import brentq, minimize_scalar
from targets import report_targets

from mrc_core.cruise import build_model, conditions, cost_ratio
from mrc_core.kernel import fallback_mask, solve_mrc_lrc_econ, solve_mrc_lrc_econ_multi
from mrc_core.objective import Params, cost_jet, mrc_residual
from mrc_core.solver import M_HI, solve_mrc

ENGINES = ("hbpr", "uhbpr")


def make_models(n, seed):
    """One model (and cost ratios) per engine, n // 2 points each."""
    rng = np.random.default_rng(seed)
    out = []
    for j, engine in enumerate(ENGINES):
        m = n // 2 if j == 0 else n - n // 2
        cond = conditions(
            engine=engine,
            fuel_law="d",
            wave_drag=True,
            weight_lb=rng.uniform(250e3, 500e3, m),
            altitude_ft=rng.uniform(25e3, 41e3, m),
            sweep_deg=rng.uniform(20.0, 40.0, m),
            wing_area_ft2=rng.uniform(2600.0, 3600.0, m),
        )
        model = build_model(cond)
        out.append((model, cost_ratio(model, rng.uniform(0.0, 200.0, m), "boeing")))
    return out


def timed(fn, repeats=3):
    """Best wall time of `repeats` calls, and the last result."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def point_params(p: Params, i):
    return Params(
        *(
            v if name == "law" else float(np.broadcast_to(v, np.shape(p.k)).ravel()[i])
            for name, v in zip(Params._fields, p, strict=True)
        )
    )


def scipy_mrc(p: Params, wave: float):
    """Maximum SAR by bounded Brent on −SAR ∝ −1/H, then brentq on dH/dM (polish)."""

    def neg_sar(mach):
        h, _, _ = cost_jet(mach, p, wave)
        return -1.0 / h

    res = minimize_scalar(neg_sar, bounds=(0.3, M_HI), method="bounded", options={"xatol": 1e-10})
    raw = res.x

    def slope(mach):
        return mrc_residual(mach, p, wave, 0.0)[0]

    polished = raw
    for width in (1e-6, 1e-5, 1e-4):
        lo, hi = max(raw - width, 0.3), min(raw + width, M_HI)
        if slope(lo) * slope(hi) < 0.0:
            polished = brentq(slope, lo, hi, xtol=1e-15, rtol=1e-15)
            break
    return raw, polished


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--scipy-points", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=20220101)
    args = parser.parse_args()
    n = args.points

    process = psutil.Process()
    rss0 = process.memory_info().rss
    models = make_models(n, args.seed)

    # warm-up: compile (or load from cache) every kernel specialisation used below
    t0 = time.perf_counter()
    for model, ratio in models:
        small = model.params._replace(
            **{f: np.asarray(getattr(model.params, f))[..., :8] for f in ("k", "c0", "e")},
            f_sqrt_k=np.asarray(model.params.f_sqrt_k)[:8],
        )
        solve_mrc_lrc_econ(small, model.cond.wave[:8], None, lrc=False)
        solve_mrc_lrc_econ(small, model.cond.wave[:8], ratio[:8])
    print(f"warm-up (numba compile or cache load): {time.perf_counter() - t0:.2f} s")

    def kernel_mrc():
        return [solve_mrc_lrc_econ(m.params, m.cond.wave, None, lrc=False) for m, _ in models]

    def kernel_triple():
        return [solve_mrc_lrc_econ(m.params, m.cond.wave, r) for m, r in models]

    def kernel_multi():
        return [
            solve_mrc_lrc_econ_multi(m.params, m.cond.wave, [r, 0.5 * r, 2.0 * r])
            for m, r in models
        ]

    def numpy_mrc():
        return [solve_mrc(m.params, m.cond.wave) for m, _ in models]

    t_mrc, mrc_only = timed(kernel_mrc)
    tracemalloc.start()
    t_triple, triple = timed(kernel_triple)
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_kernel = process.memory_info().rss - rss0
    t_multi, _ = timed(kernel_multi)
    t_ref, reference = timed(numpy_mrc, repeats=1)

    for a, b in zip(mrc_only, triple, strict=True):
        assert np.array_equal(a["mrc"].mach, b["mrc"].mach, equal_nan=True)
    agree = max(
        float(np.max(np.abs(r.mach[r.converged] - k["mrc"].mach[r.converged]), initial=0.0))
        for r, k in zip(reference, triple, strict=True)
    )
    same_flags = all(
        np.array_equal(r.converged, k["mrc"].converged)
        for r, k in zip(reference, triple, strict=True)
    )

    # (d) scipy on the first points of the first engine's call
    model, _ = models[0]
    m_scipy = min(args.scipy_points, model.params.k.size)
    t0 = time.perf_counter()
    raw = np.empty(m_scipy)
    polished = np.empty(m_scipy)
    for i in range(m_scipy):
        raw[i], polished[i] = scipy_mrc(point_params(model.params, i), float(model.cond.wave[i]))
    t_scipy = time.perf_counter() - t0
    kernel_mach = triple[0]["mrc"].mach[:m_scipy]
    ok = triple[0]["mrc"].converged[:m_scipy]
    d_raw = float(np.max(np.abs(kernel_mach[ok] - raw[ok]), initial=0.0))
    d_polished = float(np.max(np.abs(kernel_mach[ok] - polished[ok]), initial=0.0))

    mrc_rate, triple_rate, ref_rate = n / t_mrc, n / t_triple, n / t_ref
    scipy_rate = m_scipy / t_scipy
    robust_share = np.mean(
        np.concatenate([fallback_mask(m.params, m.cond.wave, r).ravel() > 0 for m, r in models])
    )
    iterations = np.concatenate([t["mrc"].iterations for t in triple])
    converged = np.concatenate([t["mrc"].converged for t in triple])
    print(f"points: {n:,} ({len(models)} calls: {', '.join(ENGINES)}), threads: numba default")
    print(f"(a) kernel MRC alone      : {mrc_rate / 1e6:8.3f} M points/s ({t_mrc:.3f} s)")
    print(f"(b) kernel MRC+LRC+ECON   : {triple_rate / 1e6:8.3f} M points/s ({t_triple:.3f} s)")
    print(f"(c) numpy MRC (reference) : {ref_rate / 1e6:8.3f} M points/s ({t_ref:.3f} s)")
    print(f"(e) kernel MRC+LRC+3 ECON : {n / t_multi / 1e6:8.3f} M points/s ({t_multi:.3f} s)")
    print(f"    (a)/(c) kernel/numpy  : {mrc_rate / ref_rate:8.1f}x")
    print(f"    (a)/(d) kernel/scipy  : {mrc_rate / scipy_rate:8.1f}x (the JSON speedup)")
    print(f"    points left by the fast path to the robust path (triple): {robust_share:.3%}")
    print(f"    load average (1, 5, 15 min): {os.getloadavg()}, CPUs: {os.cpu_count()}")
    print(f"    kernel vs numpy MRC   : max |dM| = {agree:.2e}, same converged flags: {same_flags}")
    print(
        f"    MRC converged {converged.mean():.4%}, iterations mean {iterations.mean():.2f}, "
        f"max {iterations.max()}"
    )
    print(f"(d) scipy bounded on -SAR : {scipy_rate:8.0f} points/s ({m_scipy} points)")
    print(
        f"    max |dM| kernel-scipy : raw {d_raw:.2e}, polished (brentq on dH/dM) {d_polished:.2e}"
    )
    print(
        f"    memory: tracemalloc peak of the triple call {traced_peak / 2**20:.1f} MB; "
        f"process RSS growth after building inputs and kernel calls {rss_kernel / 2**20:.1f} MB"
    )
    rate = "{:,.0f}/s".format
    report_targets(
        [
            ("MRC alone, points/s", mrc_rate, "≥", 25e6, rate),
            ("MRC+LRC+ECON, points/s", triple_rate, "≥", 5e6, rate),
            ("speedup over per-point scipy", mrc_rate / scipy_rate, "≥", 1500.0, "{:,.0f}x".format),
            ("max |dM| vs scipy", d_polished, "≤", 1e-6, "{:.1e}".format),
            ("peak memory, MB", traced_peak / 2**20, "≤", 1024.0, "{:,.0f}".format),
        ]
    )
    print(
        json.dumps(
            {
                "mrc_points_per_s": round(mrc_rate),
                "triple_points_per_s": round(triple_rate),
                "multi3_points_per_s": round(n / t_multi),
                "reference_points_per_s": round(scipy_rate),
                "speedup": round(mrc_rate / scipy_rate, 1),
                "max_abs_dmach": d_polished,
                "peak_mb": round(traced_peak / 2**20, 1),
            }
        )
    )


if __name__ == "__main__":
    main()
