"""Airplane and engine TOML files: every defect gets one ValueError naming the file, the field,
the value and what is valid; the command line prints it as one `error:` line with exit 2."""

import re

import pytest

from mrc_core import load_aircraft, load_engine
from mrc_core.aircraft import AIRCRAFT_DIR, ENGINE_DIR, ENGINE_KEYS

REFERENCE = (AIRCRAFT_DIR / "reference.toml").read_text()
HBPR = (ENGINE_DIR / "hbpr.toml").read_text()


def airplane(tmp_path, *edits, text=REFERENCE):
    """Write the reference airplane with each (old, new) replaced; returns the path."""
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "aircraft" / "plane.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text)
    return path


def engine(tmp_path, *edits, text=HBPR):
    """Write hbpr.toml with edits beside the airplane (`../engines/`), where it is found first."""
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "engines" / "hbpr.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text)
    return path


def refused(path, message):
    """The ValueError load_aircraft(path) raises contains `message` and the file name."""
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        load_aircraft(path)
    assert str(path) in str(error.value)
    return str(error.value)


def test_builtin_files_pass_and_use_only_known_keys():
    aircraft = load_aircraft()
    assert aircraft.span_ft**2 / aircraft.area_ft2 == pytest.approx(aircraft.aspect_ratio, 0.01)
    for name in ("hbpr", "uhbpr"):
        assert load_engine(name).count == 2
    import tomllib

    for path in ENGINE_DIR.glob("*.toml"):
        assert set(tomllib.loads(path.read_text())) <= set(ENGINE_KEYS)


# 1. NaN and infinity


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("cd0 = 0.020", "cd0 = nan", "field polar.cd0 = nan must be a finite number"),
        ("lock_factor_z = 20", "lock_factor_z = inf", "field wave_drag.lock_factor_z = inf must"),
        ("mtow_lb = 400000", "mtow_lb = -inf", "field mass.mtow_lb = -inf must be a finite"),
    ],
)
def test_airplane_nan_and_inf_refused(tmp_path, old, new, message):
    refused(airplane(tmp_path, (old, new)), message)


def test_engine_nan_refused(tmp_path):
    path = engine(tmp_path, ("tsfc0_per_h = 0.40", "tsfc0_per_h = nan"))
    with pytest.raises(ValueError, match=re.escape(f"{path}: field tsfc0_per_h = nan must be")):
        load_aircraft(airplane(tmp_path))
    with pytest.raises(ValueError, match="field tsfc0_per_h = nan must be a finite number"):
        load_engine(path)


# 2. engine count


def test_fractional_engine_count_refused(tmp_path):
    engine(tmp_path, ("count = 2", "count = 1.9"))
    refused_text = "field count = 1.9 must be a whole number"
    with pytest.raises(ValueError, match=re.escape(refused_text)):
        load_aircraft(airplane(tmp_path))


def test_whole_float_engine_count_accepted(tmp_path):
    engine(tmp_path, ("count = 2", "count = 2.0"))
    hbpr = load_aircraft(airplane(tmp_path)).engine("hbpr")
    assert hbpr.count == 2 and isinstance(hbpr.count, int)


# 3. structure errors


ENGINES_LINE = 'engines = ["hbpr", "uhbpr"]'


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (ENGINES_LINE, "engines = 5", "field engines = 5 must be a list of engine names"),
        (ENGINES_LINE, 'engines = "hbpr"', "field engines = 'hbpr' must be a list of engine names"),
        (ENGINES_LINE, "engines = [5]", "field engines = [5] must be a list of engine names"),
        (
            ENGINES_LINE,
            ENGINES_LINE + '\nengine = "x"',
            "field engine = 'x' must be a table of [engine.NAME] tables",
        ),
        (
            ENGINES_LINE,
            ENGINES_LINE + "\nengine = {x = 5}",
            "field engine.x = 5 must be a table [engine.x] of engine fields",
        ),
        ('name = "reference"', "name = 42", "field name = 42 must be a string"),
    ],
)
def test_structure_errors_refused(tmp_path, old, new, message):
    refused(airplane(tmp_path, (old, new)), message)


def test_default_engine_must_be_a_name(tmp_path):
    path = airplane(tmp_path, ('default_engine = "hbpr"', "default_engine = 5"))
    refused(path, "field default_engine = 5 must be a string")
    path = airplane(tmp_path, ('default_engine = "hbpr"', 'default_engine = "ge90"'))
    refused(path, "default_engine = 'ge90' is not among its engines: hbpr, uhbpr")


def test_section_that_is_not_a_table_refused(tmp_path):
    head, _, rest = REFERENCE.partition("[wing]")
    rest = rest[rest.index("[polar]") :]
    path = airplane(tmp_path, text="wing = 5\n" + head + rest)
    refused(path, "field wing = 5 must be a table [wing]")
    path = airplane(tmp_path, text=head + rest)
    refused(path, "missing table [wing]")


def test_engine_defined_twice_refused(tmp_path):
    inline = "\n[engine.hbpr]\n" + HBPR.replace('name = "hbpr"\n', "")
    refused(airplane(tmp_path, text=REFERENCE + inline), "engine 'hbpr' is defined twice")


# 4. unknown keys


def test_misspelt_engine_field_refused_with_suggestion(tmp_path):
    engine(tmp_path, ("thrust_sigma_exponent = 0.7", "thrust_sigma_exponnt = 0.9"))
    with pytest.raises(ValueError) as error:
        load_aircraft(airplane(tmp_path))
    message = str(error.value)
    assert str(tmp_path / "engines" / "hbpr.toml") in message
    assert (
        "unknown key thrust_sigma_exponnt = 0.9 (did you mean thrust_sigma_exponent?); "
        "valid keys: name, description, thrust_speed_unit, bpr, count," in message
    )


def test_misspelt_inline_engine_field_refused(tmp_path):
    inline = "\n[engine.mine]\n" + HBPR.replace('name = "hbpr"\n', "")
    inline = inline.replace("bpr = 4.9", "bypass = 4.9")
    path = airplane(tmp_path, text=REFERENCE + inline)
    refused(path, f"{path} [engine.mine]: unknown key bypass = 4.9")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "mmo = 0.85",
            "mmo = 0.85\nmmo_typo = 0.8",
            "unknown key wing.mmo_typo = 0.8 (did you mean wing.mmo?); valid keys: area_ft2, "
            "span_ft, aspect_ratio,",
        ),
        (
            'default_engine = "hbpr"',
            'default_engine = "hbpr"\ndefault_engin = "uhbpr"',
            "unknown key default_engin = 'uhbpr' (did you mean default_engine?); valid keys: "
            "name, description, default_engine, engines, engine, mass, wing, polar, wave_drag",
        ),
        (
            "[wave_drag]",
            "[wave_drag]\n\n[wave]\nx = 1",
            "unknown table [wave] (did you mean wave_drag?)",
        ),
        ('name = "reference"', 'name = "reference"\ncolour = "red"', "unknown key colour = 'red';"),
    ],
)
def test_unknown_airplane_key_refused(tmp_path, old, new, message):
    refused(airplane(tmp_path, (old, new)), message)


def test_misspelt_section_suggests_the_right_one(tmp_path):
    path = airplane(tmp_path, ("[polar]", "[polr]"))
    refused(path, "unknown table [polr] (did you mean polar?)")


# 5. cross-field consistency


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "mlw_lb = 320000",
            "mlw_lb = 400001",
            "field mass.mlw_lb = 400,001 exceeds mass.mtow_lb = 400,000",
        ),
        (
            "fuel_capacity_lb = 161000",
            "fuel_capacity_lb = 400000",
            "field mass.fuel_capacity_lb = 400,000 must be below mass.mtow_lb = 400,000",
        ),
        (
            "aspect_ratio = 7.85",
            "aspect_ratio = 9.5",
            "field wing.aspect_ratio = 9.5 disagrees with wing.span_ft = 156 and "
            "wing.area_ft2 = 3,100, whose aspect ratio span_ft²/area_ft2 is 7.85 "
            "(they must agree within 1 %)",
        ),
        (
            "span_ft = 156.0",
            "span_ft = 160.0",
            "wing.span_ft = 160 and wing.area_ft2 = 3,100, whose aspect ratio "
            "span_ft²/area_ft2 is 8.258",
        ),
    ],
)
def test_inconsistent_fields_refused(tmp_path, old, new, message):
    refused(airplane(tmp_path, (old, new)), message)


def test_mlw_equal_to_mtow_and_aspect_ratio_within_one_percent_pass(tmp_path):
    path = airplane(tmp_path, ("mlw_lb = 320000", "mlw_lb = 400000"), ("7.85", "7.9"))
    assert load_aircraft(path).aspect_ratio == 7.9


# 6. drag polar minimum


def test_camber_making_the_polar_minimum_negative_refused(tmp_path):
    path = airplane(tmp_path, ("k_camber = 0.0", "k_camber = -0.1"))
    refused(
        path,
        "fields polar.cd0 = 0.02, polar.k_camber = -0.1 (polar.k_induced = 0.045) give the drag "
        "polar a minimum C_D0 − K_camber²/(4K) = -0.03556 at C_L = 1.111; it must be > 0",
    )


def test_moderate_or_positive_camber_passes(tmp_path):
    """-0.05 keeps the minimum positive; +0.1 puts it at a negative C_L, never flown."""
    assert load_aircraft(airplane(tmp_path, ("k_camber = 0.0", "k_camber = -0.05"))).k_camber
    assert load_aircraft(airplane(tmp_path, ("k_camber = 0.0", "k_camber = 0.1"))).k_camber


# 7. speed-lapse factor of eq 24


@pytest.mark.parametrize(
    ("edits", "message"),
    [
        (
            [("thrust_d2 = 5.5e-7", "thrust_d2 = 0.5")],
            r"fields thrust_d1 = -0\.00085, thrust_d2 = 0\.5 \(thrust_speed_unit ft/s\) give the "
            r"speed-lapse factor 1 \+ d1·V \+ d2·V² = 1\.622 at V = 1\.116 ft/s, outside the valid "
            r"range \(0, 1\.5\] for V from 0 to 1116\.45 ft/s \(the speed of sound at sea level\)",
        ),
        (
            [("thrust_d1 = -8.5e-4", "thrust_d1 = -0.005"), ("5.5e-7", "0"), ('"ft/s"', '"m/s"')],
            r"fields thrust_d1 = -0\.005, thrust_d2 = 0\.0 \(thrust_speed_unit m/s\) give the "
            r"speed-lapse factor 1 \+ d1·V \+ d2·V² = -0\.0004\d* at V = 200\.1 m/s, outside "
            r"the valid range \(0, 1\.5\] for V from 0 to 340\.294 m/s",
        ),
        (  # the minimum, -1e-9 at the vertex V = 1000 ft/s, lies between the sampled speeds
            [("thrust_d1 = -8.5e-4", "thrust_d1 = -0.002000000001"), ("5.5e-7", "1e-6")],
            r"fields thrust_d1 = -0\.002000000001, thrust_d2 = 1e-06 "
            r"\(thrust_speed_unit ft/s\) give the speed-lapse factor 1 \+ d1·V \+ d2·V² = -1e-09 "
            r"at V = 1000 ft/s",
        ),
    ],
)
def test_absurd_speed_lapse_refused(tmp_path, edits, message):
    path = engine(tmp_path, *edits)
    with pytest.raises(ValueError, match=re.escape(str(path)) + ": " + message):
        load_aircraft(airplane(tmp_path))


def test_speed_lapse_in_knots_passes(tmp_path):
    engine(tmp_path, ('"ft/s"', '"kt"'))
    assert load_aircraft(airplane(tmp_path)).engine("hbpr").thrust_speed_unit == "kt"


# the command line: one `error:` line, exit status 2, no traceback


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("cd0 = 0.020", "cd0 = nan", "field polar.cd0 = nan must be a finite number"),
        (ENGINES_LINE, "engines = 5", "field engines = 5 must be a list of engine names"),
        ("mmo = 0.85", "mmo = 0.85\nmmo_typo = 1", "unknown key wing.mmo_typo = 1 (did you mean"),
    ],
)
def test_cli_reports_file_errors_on_one_line(tmp_path, run_mrc, old, new, message):
    path = airplane(tmp_path, (old, new))
    out = run_mrc("point", "--aircraft", path)
    assert out.returncode == 2
    assert out.stderr.startswith(f"error: {path}: ")
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1 and out.stdout == ""


def test_cli_reports_engine_file_errors(tmp_path, run_mrc):
    engine(tmp_path, ("count = 2", "count = 1.9"))
    out = run_mrc("point", "--aircraft", airplane(tmp_path))
    assert out.returncode == 2
    assert out.stderr.startswith("error: ")
    assert "field count = 1.9 must be a whole number" in out.stderr
    assert "Traceback" not in out.stderr


def test_file_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes((AIRCRAFT_DIR / "reference.toml").read_bytes() + b'# "Fl\xfcgel"\n')
    refused(path, "not UTF-8 text, as TOML must be")
