"""Cruise operating points for arrays of flight conditions: MRC, LRC, ECON, M_MD, max level.

This is the public face of mrc_core: industry units in (ft, lb, ft², deg, °C), SI inside, and
for each operating point a dict of arrays whose names carry their unit. Every array input
broadcasts, so one call evaluates a million points.

Choices where the paper is silent (stated here and in the README):
- Range is the Breguet cruise-climb range at the point's Mach and C_L from the given weight to
  weight − (1 − reserve_fraction)·fuel_lb (model-notes: 10 % of the 161,000 lb is reserve).
- LRC is the faster Mach with 99 % of the maximum SAR; ECON minimises (fuel flow + CI time
  cost)/TAS with the Boeing cost index CI in 100 lb/h (0–999), or Airbus CI in kg/min.
- Thrust available is MCT (eq 24) of all engines unless `engines_operating` says otherwise; a
  point is `thrust_feasible` where MCT ≥ drag; `above_mmo` marks Mach above the airplane's M_MO.
- Every Mach search is bounded by M = 0.999; a point with no root there is not converged (NaN).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import drag, fuel, thrust
from .aircraft import Aircraft, Engine, load_aircraft
from .atmosphere import GAMMA, Atmosphere, isa
from .objective import Params, excess_thrust_residual, thrust_ratio_jet
from .range_equation import breguet_range_m, specific_air_range_m_per_n
from .solver import (
    LRC_SAR_FRACTION,
    Root,
    newton_bracketed,
    solve_econ,
    solve_lrc,
    solve_max_level,
    solve_min_drag,
    solve_mrc,
)
from .units import (
    FT2_TO_M2,
    FT_TO_M,
    KT_TO_M_S,
    LB_TO_KG,
    LB_TO_N,
    NM_TO_M,
    SPEED_UNITS_M_S,
    sar_si_to_nm_per_1000lb,
)
from .validation import check_choice, check_positive, check_range, format_number

POINT_FIELDS = (
    "mach",
    "tas_kt",
    "sar_nm_per_1000lb",
    "range_nm",
    "fuel_flow_lb_per_h",
    "cl",
    "cd",
    "cd_parasitic",
    "cd_induced",
    "cd_wave",
    "wave_drag_fraction",
    "mach_cr",
    "mach_dd",
    "drag_lb",
    "thrust_available_lb",
    "thrust_margin_lb",
    "thrust_feasible",
    "above_mmo",
    "converged",
    "iterations",
)
OPERATING_POINTS = ("mrc", "lrc", "econ", "md", "max_level", "at_mach")
COST_INDEX_UNITS = ("boeing", "airbus")
COST_INDEX_MAX = 999.0
ALTITUDE_RANGE_FT = (-2000.0, 65616.0)
WEIGHT_RANGE_LB = (0.0, 2.0e6)
AREA_RANGE_FT2 = (0.0, 2.0e4)
SWEEP_RANGE_DEG = (0.0, 60.0)
BACKENDS = ("auto", "numba", "numpy")
FEASIBILITY_RTOL = 1e-9


@dataclass(frozen=True)
class Conditions:
    """Validated inputs of a cruise evaluation, in SI, broadcast to one shape."""

    aircraft: Aircraft
    engine: Engine
    fuel_law: str
    altitude_m: np.ndarray
    weight_n: np.ndarray
    area_m2: np.ndarray
    sweep_rad: np.ndarray
    technology_factor: np.ndarray
    thickness_ratio: np.ndarray
    wave: np.ndarray
    isa_dev_k: np.ndarray
    final_weight_n: np.ndarray
    engines_operating: int
    rating_thrust_lb: float
    prandtl_glauert: bool
    law_c_exponent: float
    tsfc_ref_factor: float

    @property
    def shape(self):
        return self.weight_n.shape


def _cost_index_fuel_rate_n_per_s(cost_index, unit: str):
    """Time cost as an equivalent fuel weight flow: Boeing CI is 100 lb/h, Airbus CI kg/min."""
    if unit == "boeing":
        return cost_index * 100.0 * LB_TO_N / 3600.0
    return cost_index * LB_TO_N / LB_TO_KG / 60.0


def check_fuel(fuel_lb, aircraft: Aircraft) -> np.ndarray:
    """The fuel on board, in (0, the airplane's fuel capacity] lb: more than its tanks hold is an
    error, not a longer range (a larger tank is a different airplane file)."""
    fuel_lb = check_positive("fuel_lb", fuel_lb, "lb")
    try:
        return check_range("fuel_lb", fuel_lb, 0.0, aircraft.fuel_capacity_lb, "lb", low_open=True)
    except ValueError as error:
        raise ValueError(
            f"{error}, the fuel capacity (fuel_capacity_lb) of aircraft {aircraft.name!r}"
        ) from None


def _weight_below_fuel(final_weight, weight, fuel_weight, reserve, fuel_lb) -> str:
    """The message for a weight at or below the usable fuel (the Breguet end weight ≤ 0)."""
    first = np.argwhere(final_weight <= 0.0)[0]
    w, f, r = (
        np.broadcast_to(v, final_weight.shape)[tuple(first)] for v in (weight, fuel_weight, reserve)
    )
    fuel = f"fuel_lb = {format_number(f)} lb" + (
        " (the tanks' capacity)" if fuel_lb is None else ""
    )
    return (
        f"weight_lb = {format_number(w)} lb is outside the valid range for {fuel} and "
        f"reserve_fraction = {format_number(r)}: it must exceed the usable fuel "
        f"(1 - reserve_fraction)·fuel_lb = {format_number((1.0 - r) * f)} lb"
    )


def conditions(
    aircraft: Aircraft | str = "reference",
    engine: Engine | str | None = None,
    *,
    altitude_ft=33000.0,
    weight_lb=None,
    wing_area_ft2=None,
    sweep_deg=None,
    korn_technology_factor=None,
    thickness_ratio=None,
    fuel_law: str = "d",
    wave_drag=True,
    isa_dev_c=0.0,
    fuel_lb=None,
    reserve_fraction=0.10,
    engines_operating: int | None = None,
    rating: str = "mct",
    prandtl_glauert: bool = False,
    law_c_exponent: float = fuel.LAW_C_EXPONENT,
    tsfc_ref_factor: float = fuel.LAW_C_TSFC_REF_FACTOR,
    shape: tuple = (),
) -> Conditions:
    """Check every input (ValueError naming field, value and valid range) and convert to SI.

    All arrays are broadcast together and with `shape` (e.g. that of a cost-index array).
    """
    if not isinstance(aircraft, Aircraft):
        aircraft = load_aircraft(aircraft)
    if not isinstance(engine, Engine):
        engine = aircraft.engine(engine)
    check_choice("fuel_law", fuel_law, fuel.FUEL_LAWS)
    check_choice("rating", rating, thrust.RATINGS)
    altitude = check_range("altitude_ft", altitude_ft, *ALTITUDE_RANGE_FT, "ft")
    weight = aircraft.mtow_lb if weight_lb is None else weight_lb
    weight = check_range("weight_lb", weight, *WEIGHT_RANGE_LB, "lb", low_open=True)
    area = aircraft.area_ft2 if wing_area_ft2 is None else wing_area_ft2
    area = check_range("wing_area_ft2", area, *AREA_RANGE_FT2, "ft2", low_open=True)
    sweep = aircraft.sweep_deg if sweep_deg is None else sweep_deg
    sweep = check_range("sweep_deg", sweep, *SWEEP_RANGE_DEG, "deg")
    tech = (
        aircraft.korn_technology_factor
        if korn_technology_factor is None
        else korn_technology_factor
    )
    tech = check_range("korn_technology_factor", tech, 0.7, 1.0)
    tc = aircraft.thickness_ratio if thickness_ratio is None else thickness_ratio
    tc = check_range("thickness_ratio", tc, 0.0, 0.25, low_open=True)
    isa_dev = check_range("isa_dev_c", isa_dev_c, -50.0, 50.0, "C")
    fuel_weight = aircraft.fuel_capacity_lb if fuel_lb is None else fuel_lb
    fuel_weight = check_fuel(fuel_weight, aircraft)
    reserve = check_range("reserve_fraction", reserve_fraction, 0.0, 1.0, high_open=True)
    wave = np.asarray(wave_drag)
    if wave.dtype != bool:
        raise ValueError(f"wave_drag = {wave_drag!r} must be true or false")
    operating = engine.count if engines_operating is None else engines_operating
    if isinstance(operating, bool) or not isinstance(operating, int | np.integer):
        raise ValueError(f"engines_operating = {operating!r} must be a whole number")
    if not 1 <= operating <= engine.count:
        raise ValueError(
            f"engines_operating = {operating} is outside the valid range [1, {engine.count}]"
        )
    check_range("law_c_exponent", law_c_exponent, 0.0, 2.0)
    check_range("tsfc_ref_factor", tsfc_ref_factor, 0.1, 5.0)
    final_weight = weight - (1.0 - reserve) * fuel_weight
    if np.any(final_weight <= 0.0):
        raise ValueError(_weight_below_fuel(final_weight, weight, fuel_weight, reserve, fuel_lb))
    arrays = np.broadcast_arrays(
        altitude, weight, area, sweep, tech, tc, wave, isa_dev, final_weight, np.empty(shape)
    )[:-1]
    altitude, weight, area, sweep, tech, tc, wave, isa_dev, final_weight = arrays
    rated = engine.mct_thrust_lb if rating == "mct" else engine.toga_thrust_lb
    return Conditions(
        aircraft=aircraft,
        engine=engine,
        fuel_law=fuel_law,
        altitude_m=altitude * FT_TO_M,
        weight_n=weight * LB_TO_N,
        area_m2=area * FT2_TO_M2,
        sweep_rad=np.radians(sweep),
        technology_factor=tech,
        thickness_ratio=tc,
        wave=wave.astype(float),
        isa_dev_k=isa_dev,
        final_weight_n=final_weight * LB_TO_N,
        engines_operating=int(operating),
        rating_thrust_lb=float(rated),
        prandtl_glauert=bool(prandtl_glauert),
        law_c_exponent=float(law_c_exponent),
        tsfc_ref_factor=float(tsfc_ref_factor),
    )


@dataclass(frozen=True)
class Model:
    """Conditions turned into the solver's constants (see `objective.Params`)."""

    cond: Conditions
    atmosphere: Atmosphere
    params: Params
    tsfc_scale_per_s: np.ndarray  # TSFC = tsfc_scale · φ(M), 1/s
    korn: tuple  # (M_DD,0, κ/cos³Λ) of eq 12 at each point (`drag.korn_constants`)

    @cached_property
    def thrust_static_n(self) -> np.ndarray:
        """n_e·T_rated·σ^s (eq 24), computed on first use (only thrust fields need it), in the
        order of `thrust.thrust_available_n`'s product, so that T_a = this × the speed lapse
        to the bit."""
        cond = self.cond
        static_n = cond.rating_thrust_lb * LB_TO_N
        sigma = np.asarray(self.atmosphere.sigma)
        return cond.engines_operating * static_n * sigma**cond.engine.thrust_sigma_exponent

    @cached_property
    def fused_field_terms(self) -> tuple:
        """The per-condition terms of the fused point-field evaluation (`fields_kernel`)."""
        from .fields_kernel import condition_terms

        return condition_terms(self)


def build_model(cond: Conditions, atmosphere: Atmosphere | None = None, korn=None) -> Model:
    """Atmosphere, lift constant k (eq 15), Korn/Lock constants (eqs 12, 16) and fuel-law scale
    (eqs 25–26) for each point.

    `atmosphere` (the ISA state at cond's altitudes) and `korn` (`drag.korn_constants` at cond's
    sweeps) may be passed when already known, broadcast to cond's shape: a sweep computes them
    once per altitude and sweep value of its spec and gathers them for its points.
    """
    ac, eng = cond.aircraft, cond.engine
    atm = isa(cond.altitude_m, cond.isa_dev_k) if atmosphere is None else atmosphere
    k = cond.weight_n / (0.5 * GAMMA * atm.pressure_pa * cond.area_m2)
    if korn is None:
        korn = drag.korn_constants(
            cond.sweep_rad, cond.technology_factor, cond.thickness_ratio, ac.korn_slope
        )
    mdd0, korn_slope = korn
    offset = drag.drag_rise_offset(ac.lock_exponent_m, ac.lock_factor_z, ac.drag_rise_slope)
    law = fuel.fuel_law_code(cond.fuel_law)
    n = {0: 0.0, 1: 0.0, 2: cond.law_c_exponent, 3: eng.fuel_law_exponent_n}[law]
    params = Params(
        k=k,
        cd0=ac.cd0,
        k_induced=ac.k_induced,
        k_camber=ac.k_camber,
        prandtl_glauert=1.0 if cond.prandtl_glauert else 0.0,
        c0=mdd0 - offset,
        e=korn_slope,
        f_sqrt_k=ac.lift_factor_f * np.sqrt(k),
        z=ac.lock_factor_z,
        m=ac.lock_exponent_m,
        law=law,
        n=n,
    )
    coefficient = fuel.tsfc_coefficient(
        cond.fuel_law, eng.tsfc0_per_h / 3600.0, cond.tsfc_ref_factor
    )
    temperature_factor = 1.0 if cond.fuel_law == "a" else np.sqrt(atm.theta)
    return Model(cond, atm, params, coefficient * temperature_factor + 0.0 * k, korn)


def thrust_coefficients(model: Model):
    """(t0, d1, d2) of eq 24 in Mach form, scaled by k/W, for `excess_thrust_residual`."""
    eng = model.cond.engine
    scale = model.atmosphere.speed_of_sound_m_s / SPEED_UNITS_M_S[eng.thrust_speed_unit]
    t0 = model.thrust_static_n * model.params.k / model.cond.weight_n
    return t0, eng.thrust_d1 * scale, eng.thrust_d2 * scale**2


def cost_ratio(model: Model, cost_index, unit: str):
    """ĉ of `econ_residual`: the time cost over the fuel-flow scale TSFC_coef·θ-factor·W/k
    (eqs 25–26)."""
    rate = _cost_index_fuel_rate_n_per_s(cost_index, unit)
    return rate * model.params.k / (model.tsfc_scale_per_s * model.cond.weight_n)


class _FieldsAtMach:
    """The point fields at given Mach numbers, each computed on first use (eq 9–10, 12, 21,
    24–27), so that a caller asking for a few fields pays only for those and what they need."""

    def __init__(self, model: Model, mach, root: Root | None):
        self.model, self.root = model, root
        self.mach = np.asarray(mach, dtype=float)

    @cached_property
    def cl(self):
        cond = self.model.cond
        return drag.lift_coefficient(
            cond.weight_n, self.model.atmosphere.pressure_pa, self.mach, cond.area_m2
        )

    @cached_property
    def parts(self) -> drag.DragBreakdown:
        cond, ac = self.model.cond, self.model.cond.aircraft
        return drag.drag_breakdown(
            self.mach,
            self.cl,
            cd0=ac.cd0,
            k_induced=ac.k_induced,
            k_camber=ac.k_camber,
            sweep_rad=cond.sweep_rad,
            technology_factor=cond.technology_factor,
            thickness_ratio=cond.thickness_ratio,
            korn_slope=ac.korn_slope,
            lock_m=ac.lock_exponent_m,
            lock_z=ac.lock_factor_z,
            lift_factor_f=ac.lift_factor_f,
            drag_rise_slope=ac.drag_rise_slope,
            wave_drag=cond.wave > 0.0,
            prandtl_glauert=cond.prandtl_glauert,
            korn=self.model.korn,
        )

    @cached_property
    def cd(self):
        return self.parts.cd

    @cached_property
    def drag_n(self):
        cond = self.model.cond
        return (
            0.5 * GAMMA * self.model.atmosphere.pressure_pa * self.mach**2 * cond.area_m2 * self.cd
        )

    @cached_property
    def tas_m_s(self):
        return self.mach * self.model.atmosphere.speed_of_sound_m_s

    @cached_property
    def tsfc_per_s(self):
        model = self.model
        return model.tsfc_scale_per_s * fuel.speed_factor(
            model.cond.fuel_law, self.mach, model.params.n
        )

    @cached_property
    def thrust_n(self):
        cond, eng = self.model.cond, self.model.cond.engine
        return thrust.thrust_available_n(
            self.model.atmosphere.sigma,
            self.tas_m_s,
            static_thrust_n=cond.rating_thrust_lb * LB_TO_N,
            d1=eng.thrust_d1,
            d2=eng.thrust_d2,
            engines_operating=cond.engines_operating,
            sigma_exponent=eng.thrust_sigma_exponent,
            speed_unit=eng.thrust_speed_unit,
        )

    @cached_property
    def thrust_margin_lb(self):
        return (self.thrust_n - self.drag_n) / LB_TO_N

    def field(self, name: str):
        """One of POINT_FIELDS."""
        if name in _CACHED_FIELDS:
            return getattr(self, name)
        cond = self.model.cond
        if name == "tas_kt":
            return self.tas_m_s / KT_TO_M_S
        if name == "sar_nm_per_1000lb":
            sar = specific_air_range_m_per_n(self.tas_m_s, self.tsfc_per_s, self.drag_n)
            return sar_si_to_nm_per_1000lb(sar)
        if name == "range_nm":
            range_m = breguet_range_m(
                self.tas_m_s, self.tsfc_per_s, self.cl / self.cd, cond.weight_n, cond.final_weight_n
            )
            return range_m / NM_TO_M
        if name == "fuel_flow_lb_per_h":
            return self.tsfc_per_s * self.drag_n / LB_TO_N * 3600.0
        if name == "drag_lb":
            return self.drag_n / LB_TO_N
        if name == "thrust_available_lb":
            return self.thrust_n / LB_TO_N
        if name == "thrust_feasible":  # the max-level point sits on T = D: allow for rounding
            tolerance = FEASIBILITY_RTOL * np.abs(self.thrust_n / LB_TO_N)
            return self.thrust_margin_lb >= -tolerance
        if name == "above_mmo":
            return self.mach > cond.aircraft.mmo
        if name == "converged":
            return np.isfinite(self.mach) if self.root is None else self.root.converged
        if name == "iterations":
            if self.root is None:
                return np.zeros(self.mach.shape, dtype=np.int64)
            return self.root.iterations
        return getattr(self.parts, name)  # the drag breakdown: cd_*, mach_cr, mach_dd, ...


_CACHED_FIELDS = frozenset({"mach", "cl", "cd", "thrust_margin_lb"})  # attributes of the same name


def evaluate_at_mach(
    model: Model,
    mach,
    root: Root | None = None,
    fields=POINT_FIELDS,
    backend: str = "auto",
    per_condition_last: bool = False,
) -> dict[str, np.ndarray]:
    """The point fields (default: all of POINT_FIELDS) at the given Mach; NaN where Mach is NaN.

    Only the requested `fields` and what they depend on are computed. `root` supplies
    `converged` and `iterations` (without it: converged where Mach is finite, 0 iterations).
    With `per_condition_last`, `mach` (and `root`) have the conditions' shape plus a last axis
    of Mach numbers per condition (a sweep's cost indices), which the results keep.
    On the numba backend the drag, thrust, fuel and range fields come out of one fused pass
    (`fields_kernel`), the same operations as this numpy path (agreeing to rounding of pow).
    """
    unknown = [name for name in fields if name not in POINT_FIELDS]
    if unknown:
        raise ValueError(f"fields: unknown point field(s) {unknown}; valid: {list(POINT_FIELDS)}")
    numba = resolve_backend(backend) == "numba"
    if per_condition_last and np.shape(mach)[:-1] != model.cond.shape:
        raise ValueError(
            f"mach shape {np.shape(mach)}: expected the conditions' {model.cond.shape} + (count,)"
        )
    if per_condition_last and not numba:  # the last axis first: plain broadcasting
        moved = None if root is None else Root(*(np.moveaxis(a, -1, 0) for a in root))
        first = evaluate_at_mach(model, np.moveaxis(mach, -1, 0), moved, fields, backend)
        return {name: np.moveaxis(value, 0, -1) for name, value in first.items()}
    at = _FieldsAtMach(model, mach, root)
    shape = (
        at.mach.shape
        if per_condition_last
        else np.broadcast_shapes(at.mach.shape, model.cond.shape)
    )
    fused = {}
    if numba:
        from .fields_kernel import evaluate_fields

        fused = evaluate_fields(model, at.mach, fields, FEASIBILITY_RTOL, per_condition_last)
    return {
        name: fused[name] if name in fused else np.broadcast_to(at.field(name), shape)
        for name in fields
    }


def resolve_backend(backend: str) -> str:
    """`auto` picks the compiled kernel when numba is importable, else the numpy path."""
    check_choice("backend", backend, BACKENDS)
    if backend != "auto":
        return backend
    try:
        from . import kernel  # noqa: F401
    except ImportError:
        return "numpy"
    return "numba"


def solve_speeds(
    model: Model, cost_ratio_value=None, backend: str = "auto", lrc: bool = True
) -> dict[str, Root]:
    """MRC, LRC (unless `lrc=False`; the kernel always solves it with ECON) and, with a cost
    ratio, ECON roots, by the numba kernel or the numpy solver."""
    wave = model.cond.wave
    if resolve_backend(backend) == "numba":
        from .kernel import solve_mrc_lrc_econ

        return solve_mrc_lrc_econ(model.params, wave, cost_ratio_value, lrc=lrc)
    mrc = solve_mrc(model.params, wave)
    roots = {"mrc": mrc}
    if lrc:
        roots["lrc"] = solve_lrc(model.params, wave, mrc)
    if cost_ratio_value is not None:
        roots["econ"] = solve_econ(model.params, wave, mrc, cost_ratio_value)
    return roots


def solve_speeds_many(
    model: Model, cost_ratios, backend: str = "auto", lrc: bool = True
) -> tuple[dict[str, Root], list[Root]]:
    """MRC (and LRC) once per point and ECON for each of several cost ratios: (roots, [ECON
    root per ratio]), the same numbers as `solve_speeds` with each ratio in turn."""
    wave = model.cond.wave
    if resolve_backend(backend) == "numba":
        from .kernel import solve_mrc_lrc_econ_multi

        out = solve_mrc_lrc_econ_multi(model.params, wave, cost_ratios, lrc=lrc)
        return {k: v for k, v in out.items() if k != "econ"}, out["econ"]
    roots = solve_speeds(model, None, backend, lrc)
    econ = [solve_econ(model.params, wave, roots["mrc"], ratio) for ratio in cost_ratios]
    return roots, econ


def solve_envelope(model: Model, backend: str = "auto") -> dict[str, Root]:
    """M_MD and the thrust-limited maximum level-flight Mach (MCT), on the chosen backend."""
    wave, thrust_terms = model.cond.wave, thrust_coefficients(model)
    if resolve_backend(backend) == "numba":
        from .envelope_kernel import solve_min_drag_max_level

        roots = solve_min_drag_max_level(model.params, wave, thrust_terms)
    else:
        min_drag = solve_min_drag(model.params, wave)
        roots = {
            "md": min_drag,
            "max_level": solve_max_level(model.params, wave, thrust_terms, min_drag),
        }
    roots["max_level"] = _max_level_behind_md(model.params, wave, thrust_terms, roots)
    return roots


BEHIND_MD_GRID = np.linspace(0.3, 1.0, 36)  # the scan below M_MD, as fractions of M_MD


def _max_level_behind_md(p: Params, wave, thrust_terms, roots: dict[str, Root]) -> Root:
    """The max level where thrust is below the drag at M_MD but not at some lower Mach.

    The thrust of eq 24 falls with speed, so the greatest excess thrust lies below M_MD; near a
    ceiling (one engine out, say) level flight may then exist only below M_MD, where the
    [M_MD, M_HI] bracket of `solve_max_level` cannot see it. Candidates are the points without
    a max level whose excess thrust at M_MD is negative but could turn positive below it: the
    drag is least at M_MD, so the excess below it gains at most the thrust's gain. For those:
    scan BEHIND_MD_GRID·M_MD, place the peak by a parabola through the best three grid points,
    and where the excess there is positive solve τ − R = 0 between it and M_MD — the fastest
    level-flight Mach. Elsewhere there is no level flight at all.
    """
    md, level = roots["md"], roots["max_level"]
    unsolved = md.converged & ~level.converged
    if not unsolved.any():
        return level
    sub, sub_wave, sub_thrust = _at_points(unsolved, p, wave, thrust_terms)
    mach_md = md.mach[unsolved]
    margin_md, _ = excess_thrust_residual(mach_md, sub, sub_wave, sub_thrust)
    gain = _thrust_gain_below(mach_md, sub_thrust)
    candidate = (margin_md < 0.0) & (margin_md + gain > 0.0)
    if not candidate.any():
        return level
    sub, sub_wave, sub_thrust = _at_points(candidate, sub, sub_wave, sub_thrust)
    mach_md = mach_md[candidate]
    peak = _excess_peak(mach_md, sub, sub_wave, sub_thrust)
    peak_excess, _ = excess_thrust_residual(peak, sub, sub_wave, sub_thrust)
    found = newton_bracketed(
        excess_thrust_residual, sub, sub_wave, sub_thrust, peak, mach_md, mach_md, peak_excess > 0.0
    )
    where = np.flatnonzero(unsolved)[candidate]  # the candidates' flat indices
    mach, converged, iterations = (np.array(a) for a in level)  # copies, 0-d for one point
    for array, values in ((mach, found.mach), (converged, found.converged)):
        array.reshape(-1)[where] = values
    iterations.reshape(-1)[where] += found.iterations
    return Root(mach, converged, iterations)


def _thrust_gain_below(mach_md, thrust_terms):
    """The most τ (eq 24) rises from M_MD over BEHIND_MD_GRID·M_MD: τ is a parabola in M, so at
    the scan's low end or at its vertex (where inside)."""
    _, d1, d2 = thrust_terms
    low = BEHIND_MD_GRID[0] * mach_md
    vertex = np.where(d2 > 0.0, -d1 / (2.0 * np.where(d2 > 0.0, d2, 1.0)), low)
    machs = (low, np.clip(vertex, low, mach_md), mach_md)
    tau = [thrust_ratio_jet(m, thrust_terms)[0] for m in machs]
    return np.maximum(np.maximum(tau[0], tau[1]) - tau[2], 0.0)


def _excess_peak(mach_md, p, wave, thrust_terms):
    """The Mach of the greatest excess thrust over BEHIND_MD_GRID·M_MD: the vertex of the
    parabola through the best grid point and its neighbours (the grid's end, at an end)."""
    grid = BEHIND_MD_GRID[:, None] * mach_md
    excess, _ = excess_thrust_residual(grid, p, wave, thrust_terms)
    argmax = np.argmax(excess, axis=0)
    best = np.clip(argmax, 1, grid.shape[0] - 2)
    columns = np.arange(mach_md.size)
    f0, f1, f2 = (excess[best + k, columns] for k in (-1, 0, 1))
    h = (BEHIND_MD_GRID[1] - BEHIND_MD_GRID[0]) * mach_md
    curvature = f0 - 2.0 * f1 + f2
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = np.where(curvature < 0.0, 0.5 * h * (f0 - f2) / curvature, 0.0)
    vertex = grid[best, columns] + np.clip(offset, -h, h)
    return np.where(argmax == grid.shape[0] - 1, mach_md, vertex)


def _at_points(mask, p: Params, wave, thrust_terms):
    """The model constants, wave flags and thrust terms at the points of `mask` (a scalar stays
    a scalar)."""

    def at(value):
        array = np.asarray(value)
        return value if array.ndim == 0 else np.broadcast_to(array, mask.shape)[mask]

    return Params(*map(at, p)), at(wave), tuple(map(at, thrust_terms))


@dataclass(frozen=True)
class CruiseResult:
    """Operating points → field → array. `columns()` flattens to `<point>_<field>`."""

    points: dict[str, dict[str, np.ndarray]]
    conditions: Conditions

    def __getitem__(self, point: str) -> dict[str, np.ndarray]:
        return self.points[point]

    def columns(self, points=None) -> dict[str, np.ndarray]:
        """Flat `{"mrc_mach": ..., "lrc_range_nm": ...}` for tables and parquet."""
        chosen = points or self.points.keys()
        return {f"{pt}_{name}": np.ravel(v) for pt in chosen for name, v in self.points[pt].items()}

    def point(self, index=()) -> dict[str, dict]:
        """One condition as plain Python values (what `mrc point --json` prints)."""
        return {
            pt: {name: _plain(np.asarray(v)[index]) for name, v in fields.items()}
            for pt, fields in self.points.items()
        }


def max_level_absent_cause(md: dict) -> str:
    """Why there is no max level, from the M_MD point (`md`, one point's fields): "no M_MD"
    where M_MD itself has no root in the model's range; "no level flight" where thrust is below
    the drag at M_MD and at every Mach (above the ceiling of these engines at this rating: the
    max level is also searched below M_MD); else "beyond M 0.999" (thrust still exceeds the
    drag at the model's upper bound)."""
    if not md["converged"]:
        return "no M_MD"
    return "no level flight" if md["thrust_margin_lb"] < 0.0 else "beyond M 0.999"


def _plain(value):
    value = np.asarray(value).item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def cruise_points(
    aircraft: Aircraft | str = "reference",
    engine: Engine | str | None = None,
    *,
    cost_index=None,
    cost_index_unit: str = "boeing",
    mach=None,
    points=("mrc", "lrc", "md", "max_level"),
    backend: str = "auto",
    **inputs,
) -> CruiseResult:
    """Solve the cruise operating points for arrays of conditions.

    `inputs` are those of `conditions` (altitude_ft, weight_lb, wing_area_ft2, sweep_deg,
    fuel_law, wave_drag, isa_dev_c, fuel_lb, reserve_fraction, …). Returns MRC, LRC, M_MD and
    max-level points, ECON when `cost_index` is given and `at_mach` when `mach` is given.
    """
    for name in points:
        check_choice("points", name, OPERATING_POINTS)
    check_choice("cost_index_unit", cost_index_unit, COST_INDEX_UNITS)
    ci = None
    if cost_index is not None:
        ci = check_range("cost_index", cost_index, 0.0, COST_INDEX_MAX)
    at = None
    if mach is not None:
        at = check_range("mach", mach, 0.0, 1.0, low_open=True, high_open=True)
    shape = np.broadcast_shapes(np.shape(ci), np.shape(at))
    cond = conditions(aircraft, engine, shape=shape, **inputs)
    model = build_model(cond)
    ratio = None if ci is None else cost_ratio(model, ci, cost_index_unit)
    roots = solve_speeds(model, ratio, backend)
    result = {
        name: evaluate_at_mach(model, roots[name].mach, roots[name], backend=backend)
        for name in roots
    }
    if "md" in points or "max_level" in points:
        for name, root in solve_envelope(model, backend).items():
            result[name] = evaluate_at_mach(model, root.mach, root, backend=backend)
    if at is not None:
        result["at_mach"] = _within_korn_range(evaluate_at_mach(model, at, backend=backend))
    order = [
        p for p in OPERATING_POINTS if p in result and (p in points or p in ("econ", "at_mach"))
    ]
    return CruiseResult({p: result[p] for p in order}, cond)


def _within_korn_range(fields: dict) -> dict:
    """The fields at a requested Mach, or ValueError where that Mach is so slow that C_L puts
    the Korn drag-divergence Mach (eq 12) at or below 0: the drag model has no meaning there."""
    bad = np.asarray(fields["mach_dd"]) <= 0.0
    if bad.any():
        first = tuple(np.argwhere(bad)[0])
        mach, cl = (np.asarray(fields[name])[first] for name in ("mach", "cl"))
        raise ValueError(
            f"mach = {format_number(mach)} is below the drag model's range at this weight, "
            f"altitude and wing area: C_L = {cl:.4g} puts the Korn M_DD (eq 12) at "
            f"{np.asarray(fields['mach_dd'])[first]:.4g}, which must be > 0"
        )
    return fields


def mach_curve(aircraft: Aircraft | str = "reference", engine=None, *, mach, **inputs):
    """Point fields along a Mach array for one condition (charts: SAR, range, drag vs Mach)."""
    at = check_range("mach", mach, 0.0, 1.0, low_open=True, high_open=True)
    model = build_model(conditions(aircraft, engine, **inputs))
    return evaluate_at_mach(model, at)


__all__ = [
    "POINT_FIELDS",
    "LRC_SAR_FRACTION",
    "CruiseResult",
    "conditions",
    "cruise_points",
    "mach_curve",
]
