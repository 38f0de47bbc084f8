"""Airplanes and engines as TOML data files (`data/aircraft/*.toml`, `data/engines/*.toml`).

Files are in the paper's units (lb, ft, ft², deg, per hour); `load_aircraft` checks every field
(a finite number in its range, a whole engine count), refuses unknown keys (with a did-you-mean)
and fields that contradict each other (MLW above MTOW, fuel capacity not below MTOW, aspect ratio
not span²/area within 1 %, a drag polar whose minimum is not > 0, eq 24's speed-lapse factor
outside (0, 1.5] up to the sea-level speed of sound), naming the file, the field, the value and
what is valid.
"""

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atmosphere import A_SL
from .units import SPEED_UNITS_M_S
from .validation import format_number

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
AIRCRAFT_DIR = DATA_DIR / "aircraft"
ENGINE_DIR = DATA_DIR / "engines"

# field: (low, high, low_open) — the range a file value must lie in
AIRCRAFT_FIELDS = {
    "mass": {
        "mtow_lb": (1e3, 2e6, True),
        "mlw_lb": (1e3, 2e6, True),
        "fuel_capacity_lb": (0.0, 1e6, True),
    },
    "wing": {
        "area_ft2": (0.0, 2e4, True),
        "span_ft": (0.0, 500.0, True),
        "aspect_ratio": (0.0, 30.0, True),
        "oswald_e": (0.0, 1.0, True),
        "sweep_deg": (0.0, 60.0, False),
        "thickness_ratio": (0.0, 0.25, True),
        "korn_technology_factor": (0.7, 1.0, False),
        "korn_slope": (0.0, 0.3, False),
        "mmo": (0.0, 1.0, True),
    },
    "polar": {
        "cd0": (0.0, 0.2, True),
        "k_induced": (0.0, 1.0, True),
        "k_camber": (-0.1, 0.1, False),
    },
    "wave_drag": {
        "lock_exponent_m": (2.0, 8.0, False),
        "lock_factor_z": (0.0, 1e3, True),
        "lift_factor_f": (0.0, 0.1, False),
        "drag_rise_slope": (0.0, 1.0, True),
    },
}
ENGINE_FIELDS = {
    "bpr": (0.0, 30.0, False),
    "count": (1, 8, False),
    "toga_thrust_lb": (0.0, 2e5, True),
    "mct_thrust_lb": (0.0, 2e5, True),
    "tsfc0_per_h": (0.0, 3.0, True),
    "fuel_law_exponent_n": (0.0, 2.0, False),
    "thrust_d1": (-1.0, 0.0, False),
    "thrust_d2": (0.0, 1.0, False),
    "thrust_sigma_exponent": (0.0, 2.0, False),
}
ENGINE_DEFAULTS = {"thrust_sigma_exponent": 0.7}  # the project's choice for eq 24 (thrust.py)
SPEED_UNITS = ("ft/s", "kt", "m/s")
TEXT_KEYS = ("name", "description")
AIRCRAFT_KEYS = (*TEXT_KEYS, "default_engine", "engines", "engine", *AIRCRAFT_FIELDS)
ENGINE_KEYS = (*TEXT_KEYS, "thrust_speed_unit", *ENGINE_FIELDS)
ASPECT_RATIO_TOLERANCE = 0.01  # aspect_ratio must match span_ft²/area_ft2 within 1 %
LAPSE_HIGH = 1.5  # eq 24's speed-lapse factor must lie in (0, LAPSE_HIGH] from V = 0 to A_SL


@dataclass(frozen=True)
class Engine:
    """One turbofan type of Table 3 and its eq 24/25 parameters."""

    name: str
    description: str
    bpr: float
    count: int
    toga_thrust_lb: float
    mct_thrust_lb: float
    tsfc0_per_h: float
    fuel_law_exponent_n: float
    thrust_d1: float
    thrust_d2: float
    thrust_speed_unit: str = "ft/s"
    thrust_sigma_exponent: float = 0.7


@dataclass(frozen=True)
class Aircraft:
    """An airplane of Tables 1–2 with its wave-drag model (eq 10, 12) and its engines."""

    name: str
    description: str
    mtow_lb: float
    mlw_lb: float
    fuel_capacity_lb: float
    area_ft2: float
    span_ft: float
    aspect_ratio: float
    oswald_e: float
    sweep_deg: float
    thickness_ratio: float
    korn_technology_factor: float
    korn_slope: float
    mmo: float
    cd0: float
    k_induced: float
    k_camber: float
    lock_exponent_m: float
    lock_factor_z: float
    lift_factor_f: float
    drag_rise_slope: float
    default_engine: str
    engines: dict[str, Engine] = field(default_factory=dict)

    def engine(self, name: str | None = None) -> Engine:
        """The named engine (default: the airplane's default engine)."""
        key = (name or self.default_engine).lower()
        if key not in self.engines:
            options = ", ".join(sorted(self.engines))
            raise ValueError(f"engine = {name!r} is not one of this airplane's engines: {options}")
        return self.engines[key]


def _check_value(source: str, name: str, value, low, high, low_open):
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{source}: field {name} = {value!r} must be a number")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{source}: field {name} = {value!r} must be a finite number")
    below = value <= low if low_open else value < low
    if below or value > high:
        left = "(" if low_open else "["
        raise ValueError(
            f"{source}: field {name} = {value!r} is outside the valid range "
            f"{left}{format_number(low)}, {format_number(high)}]"
        )
    return float(value)


def _check_whole(source: str, name: str, value) -> int:
    if not float(value).is_integer():
        raise ValueError(f"{source}: field {name} = {value!r} must be a whole number")
    return int(value)


def _check_keys(source: str, table: dict, allowed, prefix: str = "") -> None:
    """Refuse a key not in `allowed` (a misspelt field must not fall back to a default)."""
    for key, value in table.items():
        if key in allowed:
            continue
        what = f"table [{prefix}{key}]" if isinstance(value, dict) else f"key {prefix}{key}"
        shown = "" if isinstance(value, dict) else f" = {value!r}"
        match = _closest(key, allowed)
        hint = f" (did you mean {prefix}{match}?)" if match else ""
        raise ValueError(f"{source}: unknown {what}{shown}{hint}; valid keys: {', '.join(allowed)}")


def _closest(key: str, allowed) -> str | None:
    """The valid key `key` most likely misspells: a close match, else one it starts with."""
    match = difflib.get_close_matches(key, allowed, n=1)
    prefixes = sorted((k for k in allowed if key.startswith(k)), key=len)
    return match[0] if match else (prefixes[-1] if prefixes else None)


def _text(source: str, data: dict, key: str, default: str) -> str:
    value = data.get(key, default)
    if not isinstance(value, str):
        raise ValueError(f"{source}: field {key} = {value!r} must be a string")
    return value


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not valid TOML ({error})") from None
    except UnicodeDecodeError as error:
        raise ValueError(f"{path}: not UTF-8 text, as TOML must be ({error.reason})") from None
    except OSError as error:
        raise ValueError(f"{path}: cannot be read ({error.strerror})") from None


def _resolve(name_or_path: str | Path, folder: Path, kind: str) -> Path:
    text = str(name_or_path)
    candidate = Path(text)
    if candidate.suffix == ".toml" or candidate.exists():
        if not candidate.exists():
            raise ValueError(f"{kind} file {text!r} does not exist")
        return candidate
    builtin = folder / f"{text.lower()}.toml"
    if not builtin.exists():
        options = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise ValueError(f"{kind} = {text!r} is not a built-in {kind} ({options}) or a .toml file")
    return builtin


def load_engine(name_or_path: str | Path, search_dir: Path | None = None) -> Engine:
    """Load an engine by built-in name (`hbpr`, `uhbpr`) or from a TOML file path."""
    path = _resolve(name_or_path, search_dir or ENGINE_DIR, "engine")
    return engine_from_mapping(_read_toml(path), str(path), path.stem)


def engine_from_mapping(data: dict, source: str, default_name: str) -> Engine:
    """Build an Engine from a TOML table, naming `source` and the field in any error."""
    _check_keys(source, data, ENGINE_KEYS)
    values = {}
    for name, (low, high, low_open) in ENGINE_FIELDS.items():
        value = data.get(name, ENGINE_DEFAULTS.get(name))
        if value is None:
            raise ValueError(f"{source}: missing field {name}")
        values[name] = _check_value(source, name, value, low, high, low_open)
    values["count"] = _check_whole(source, "count", data["count"])
    unit = data.get("thrust_speed_unit", "ft/s")
    if unit not in SPEED_UNITS:
        raise ValueError(
            f"{source}: field thrust_speed_unit = {unit!r} is not one of {', '.join(SPEED_UNITS)}"
        )
    if values["mct_thrust_lb"] > values["toga_thrust_lb"]:
        raise ValueError(
            f"{source}: field mct_thrust_lb = {values['mct_thrust_lb']:g} exceeds "
            f"toga_thrust_lb = {values['toga_thrust_lb']:g}"
        )
    _check_speed_lapse(source, values["thrust_d1"], values["thrust_d2"], unit)
    return Engine(
        name=_text(source, data, "name", default_name).lower(),
        description=_text(source, data, "description", ""),
        thrust_speed_unit=unit,
        **values,
    )


def _check_speed_lapse(source: str, d1: float, d2: float, unit: str) -> None:
    """Eq 24's factor 1 + d1·V + d2·V² must stay in (0, 1.5] from V = 0 to the sea-level speed
    of sound; sampled finely, with the parabola's vertex (its minimum) among the speeds."""
    v_max = A_SL / SPEED_UNITS_M_S[unit]
    speeds = np.linspace(0.0, v_max, 2001)
    if d2 > 0.0:
        speeds = np.sort(np.append(speeds, min(-d1 / (2.0 * d2), v_max)))
    lapse = 1.0 + d1 * speeds + d2 * speeds**2
    bad = (lapse <= 0.0) | (lapse > LAPSE_HIGH)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{source}: fields thrust_d1 = {d1!r}, thrust_d2 = {d2!r} (thrust_speed_unit "
            f"{unit}) give the speed-lapse factor 1 + d1·V + d2·V² = {lapse[i]:.4g} at "
            f"V = {speeds[i]:.4g} {unit}, outside the valid range (0, {LAPSE_HIGH:g}] for V "
            f"from 0 to {v_max:.6g} {unit} (the speed of sound at sea level)"
        )


def load_aircraft(name_or_path: str | Path = "reference") -> Aircraft:
    """Load an airplane by built-in name (`reference`) or from a TOML file path.

    Engines listed in the file's `engines` are looked up beside the file (`../engines/`), then
    among the built-in engines; an `[engine.NAME]` table defines one inline.
    """
    path = _resolve(name_or_path, AIRCRAFT_DIR, "aircraft")
    data = _read_toml(path)
    source = str(path)
    _check_keys(source, data, AIRCRAFT_KEYS)
    values = _aircraft_fields(source, data)
    _check_masses(source, values)
    _check_wing_geometry(source, values)
    _check_polar(source, values)
    engines = _aircraft_engines(source, data, path.parent.parent / "engines")
    return Aircraft(
        name=_text(source, data, "name", path.stem),
        description=_text(source, data, "description", ""),
        default_engine=_default_engine(source, data, engines),
        engines=engines,
        **values,
    )


def _aircraft_fields(source: str, data: dict) -> dict:
    values = {}
    for section, fields in AIRCRAFT_FIELDS.items():
        table = _section(source, data, section)
        _check_keys(source, table, tuple(fields), prefix=f"{section}.")
        for name, (low, high, low_open) in fields.items():
            if name not in table:
                raise ValueError(f"{source}: missing field {section}.{name}")
            values[name] = _check_value(
                source, f"{section}.{name}", table[name], low, high, low_open
            )
    return values


def _section(source: str, data: dict, section: str) -> dict:
    if section not in data:
        raise ValueError(f"{source}: missing table [{section}]")
    table = data[section]
    if not isinstance(table, dict):
        raise ValueError(f"{source}: field {section} = {table!r} must be a table [{section}]")
    return table


def _check_masses(source: str, v: dict) -> None:
    mtow = format_number(v["mtow_lb"])
    if v["mlw_lb"] > v["mtow_lb"]:
        raise ValueError(
            f"{source}: field mass.mlw_lb = {format_number(v['mlw_lb'])} exceeds "
            f"mass.mtow_lb = {mtow} (the landing weight cannot exceed the take-off weight)"
        )
    if v["fuel_capacity_lb"] >= v["mtow_lb"]:
        raise ValueError(
            f"{source}: field mass.fuel_capacity_lb = {format_number(v['fuel_capacity_lb'])} "
            f"must be below mass.mtow_lb = {mtow}"
        )


def _check_wing_geometry(source: str, v: dict) -> None:
    implied = v["span_ft"] ** 2 / v["area_ft2"]
    if abs(v["aspect_ratio"] - implied) > ASPECT_RATIO_TOLERANCE * implied:
        raise ValueError(
            f"{source}: field wing.aspect_ratio = {format_number(v['aspect_ratio'])} disagrees "
            f"with wing.span_ft = {format_number(v['span_ft'])} and wing.area_ft2 = "
            f"{format_number(v['area_ft2'])}, whose "
            f"aspect ratio span_ft²/area_ft2 is {implied:.4g} (they must agree within 1 %)"
        )


def _check_polar(source: str, v: dict) -> None:
    """C_D0 + K_camber·C_L + K·C_L² (eq 9, drag.py) must stay > 0 for C_L ≥ 0: its minimum
    there is C_D0 − K_camber²/(4K) at C_L = −K_camber/(2K) when K_camber < 0, else C_D0."""
    cd0, k_camber, k_induced = v["cd0"], v["k_camber"], v["k_induced"]
    minimum = cd0 - k_camber**2 / (4.0 * k_induced)
    if k_camber < 0.0 and minimum <= 0.0:
        raise ValueError(
            f"{source}: fields polar.cd0 = {cd0!r}, polar.k_camber = {k_camber!r} "
            f"(polar.k_induced = {k_induced!r}) give the drag polar a minimum "
            f"C_D0 − K_camber²/(4K) = {minimum:.4g} at C_L = {-k_camber / (2.0 * k_induced):.4g}; "
            "it must be > 0"
        )


def _aircraft_engines(source: str, data: dict, local_dir: Path) -> dict[str, Engine]:
    engines = {}
    for engine in _listed_engines(source, data, local_dir) + _inline_engines(source, data):
        if engine.name in engines:
            raise ValueError(
                f"{source}: engine {engine.name!r} is defined twice (in engines or [engine.NAME])"
            )
        engines[engine.name] = engine
    if not engines:
        raise ValueError(f"{source}: no engines (list names in `engines` or add [engine.NAME])")
    return engines


def _listed_engines(source: str, data: dict, local_dir: Path) -> list[Engine]:
    names = data.get("engines", [])
    if not isinstance(names, list) or not all(isinstance(name, str) for name in names):
        raise ValueError(f"{source}: field engines = {names!r} must be a list of engine names")
    engines = []
    for name in names:
        local = local_dir / f"{name}.toml"
        engines.append(load_engine(local if local.exists() else name))
    return engines


def _inline_engines(source: str, data: dict) -> list[Engine]:
    tables = data.get("engine", {})
    if not isinstance(tables, dict):
        raise ValueError(
            f"{source}: field engine = {tables!r} must be a table of [engine.NAME] tables"
        )
    engines = []
    for name, table in tables.items():
        if not isinstance(table, dict):
            raise ValueError(
                f"{source}: field engine.{name} = {table!r} must be a table [engine.{name}] "
                "of engine fields"
            )
        engines.append(engine_from_mapping(table, f"{source} [engine.{name}]", name))
    return engines


def _default_engine(source: str, data: dict, engines: dict[str, Engine]) -> str:
    name = _text(source, data, "default_engine", next(iter(engines))).lower()
    if name not in engines:
        raise ValueError(
            f"{source}: default_engine = {name!r} is not among its engines: "
            f"{', '.join(sorted(engines))}"
        )
    return name


def builtin_aircraft() -> list[str]:
    """Names of the built-in airplanes."""
    return sorted(p.stem for p in AIRCRAFT_DIR.glob("*.toml"))
