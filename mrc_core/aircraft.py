"""Airplanes and engines as TOML data files (`data/aircraft/*.toml`, `data/engines/*.toml`).

Files are in the paper's units (lb, ft, ft², deg, per hour); `load_aircraft` checks every field
and names the file, the field, the value and the valid range of anything wrong.
"""

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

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
    below = value <= low if low_open else value < low
    if below or value > high:
        left = "(" if low_open else "["
        raise ValueError(
            f"{source}: field {name} = {value!r} is outside the valid range "
            f"{left}{format_number(low)}, {format_number(high)}]"
        )
    return float(value)


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not valid TOML ({error})") from None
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
    values = {}
    for name, (low, high, low_open) in ENGINE_FIELDS.items():
        value = data.get(name, ENGINE_DEFAULTS.get(name))
        if value is None:
            raise ValueError(f"{source}: missing field {name}")
        values[name] = _check_value(source, name, value, low, high, low_open)
    values["count"] = int(values["count"])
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
    return Engine(
        name=str(data.get("name", default_name)).lower(),
        description=str(data.get("description", "")),
        thrust_speed_unit=unit,
        **values,
    )


def load_aircraft(name_or_path: str | Path = "reference") -> Aircraft:
    """Load an airplane by built-in name (`reference`) or from a TOML file path.

    Engines listed in the file's `engines` are looked up beside the file (`../engines/`), then
    among the built-in engines; an `[engine.NAME]` table defines one inline.
    """
    path = _resolve(name_or_path, AIRCRAFT_DIR, "aircraft")
    data = _read_toml(path)
    source = str(path)
    values = {}
    for section, fields in AIRCRAFT_FIELDS.items():
        table = data.get(section)
        if not isinstance(table, dict):
            raise ValueError(f"{source}: missing table [{section}]")
        for name, (low, high, low_open) in fields.items():
            if name not in table:
                raise ValueError(f"{source}: missing field {section}.{name}")
            values[name] = _check_value(
                source, f"{section}.{name}", table[name], low, high, low_open
            )
    engines = {}
    local_dir = path.parent.parent / "engines"
    for engine_name in data.get("engines", []):
        local = local_dir / f"{engine_name}.toml"
        engine = load_engine(local if local.exists() else engine_name)
        engines[engine.name] = engine
    for engine_name, table in data.get("engine", {}).items():
        engine = engine_from_mapping(table, f"{source} [engine.{engine_name}]", engine_name)
        engines[engine.name] = engine
    if not engines:
        raise ValueError(f"{source}: no engines (list names in `engines` or add [engine.NAME])")
    default_engine = str(data.get("default_engine", next(iter(engines)))).lower()
    if default_engine not in engines:
        raise ValueError(f"{source}: default_engine = {default_engine!r} is not among its engines")
    return Aircraft(
        name=str(data.get("name", path.stem)),
        description=str(data.get("description", "")),
        default_engine=default_engine,
        engines=engines,
        **values,
    )


def builtin_aircraft() -> list[str]:
    """Names of the built-in airplanes."""
    return sorted(p.stem for p in AIRCRAFT_DIR.glob("*.toml"))
