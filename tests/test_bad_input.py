"""Every bad input gets one clear message naming the field, the value and the valid range."""

import json

import pytest

from mrc_core import cruise_points, load_aircraft
from mrc_core.critical_mach import critical_mach_from_cp

API_CASES = [
    ({"weight_lb": -1.0}, "weight_lb = -1 lb is outside the valid range (0, 2,000,000] lb"),
    ({"weight_lb": 0.0}, "weight_lb = 0 lb is outside the valid range (0, 2,000,000] lb"),
    ({"wing_area_ft2": 0.0}, "wing_area_ft2 = 0 ft2 is outside the valid range (0, 20,000] ft2"),
    ({"fuel_lb": -5.0}, "fuel_lb = -5 lb is outside the valid range (0, inf) lb"),
    (
        {"fuel_lb": 399999.0},
        "fuel_lb = 399,999 lb is outside the valid range (0, 161,000] lb, the fuel capacity "
        "(fuel_capacity_lb) of aircraft 'reference'",
    ),
    ({"fuel_lb": 0.0}, "fuel_lb = 0 lb is outside the valid range (0, inf) lb"),
    ({"sweep_deg": 61.0}, "sweep_deg = 61 deg is outside the valid range [0, 60] deg"),
    ({"sweep_deg": -1.0}, "sweep_deg = -1 deg is outside the valid range [0, 60] deg"),
    (
        {"altitude_ft": 70000.0},
        "altitude_ft = 70,000 ft is outside the valid range [-2,000, 65,616] ft",
    ),
    ({"altitude_ft": float("nan")}, "altitude_ft = nan ft is outside the valid range"),
    ({"mach": 1.0}, "mach = 1 is outside the valid range (0, 1)"),
    ({"mach": 0.0}, "mach = 0 is outside the valid range (0, 1)"),
    ({"fuel_law": "e"}, "fuel_law = 'e' is not one of: a, b, c, d"),
    ({"aircraft": "concorde"}, "aircraft = 'concorde' is not a built-in aircraft (reference)"),
    ({"engine": "ge90"}, "engine = 'ge90' is not one of this airplane's engines: hbpr, uhbpr"),
    ({"cost_index": 1000.0}, "cost_index = 1,000 is outside the valid range [0, 999]"),
    ({"cost_index": -1.0}, "cost_index = -1 is outside the valid range [0, 999]"),
    ({"cost_index_unit": "kg"}, "cost_index_unit = 'kg' is not one of: boeing, airbus"),
    ({"isa_dev_c": 60.0}, "isa_dev_c = 60 C is outside the valid range [-50, 50] C"),
    ({"reserve_fraction": 1.0}, "reserve_fraction = 1 is outside the valid range [0, 1)"),
    ({"engines_operating": 3}, "engines_operating = 3 is outside the valid range [1, 2]"),
    (
        {"weight_lb": 100000.0},
        "weight_lb = 100,000 lb is outside the valid range for fuel_lb = 161,000 lb",
    ),
    ({"wave_drag": "yes"}, "wave_drag = 'yes' must be true or false"),
]


@pytest.mark.parametrize(("inputs", "message"), API_CASES)
def test_api_raises_value_error_naming_field(inputs, message):
    with pytest.raises(ValueError) as error:
        cruise_points(**inputs)
    assert message in str(error.value)


def test_array_input_reports_the_offending_element():
    with pytest.raises(ValueError, match="weight_lb = -3 lb"):
        cruise_points(weight_lb=[400000.0, -3.0, 300000.0])


def test_critical_mach_bad_input():
    with pytest.raises(
        ValueError, match=r"sweep_deg = 75 deg is outside the valid range \[0, 60\]"
    ):
        critical_mach_from_cp(-0.7, 75.0)
    with pytest.raises(ValueError, match=r"cp_inc = 0.2 is outside the valid range \[-3, 0\)"):
        critical_mach_from_cp(0.2, 35.0)


CLI_CASES = [
    (
        ["--weight-lb", "-400000"],
        "weight_lb = -400,000 lb is outside the valid range (0, 2,000,000]",
    ),
    (["--wing-area-ft2", "0"], "wing_area_ft2 = 0 ft2 is outside the valid range"),
    (["--fuel-lb", "0"], "fuel_lb = 0 lb is outside the valid range (0, inf)"),
    (["--fuel-lb", "161001"], "fuel_lb = 161,001 lb is outside the valid range (0, 161,000] lb"),
    (["--sweep-deg", "75"], "sweep_deg = 75 deg is outside the valid range [0, 60] deg"),
    (["--altitude-ft", "80000"], "altitude_ft = 80,000 ft is outside the valid range"),
    (["--mach", "1.5"], "mach = 1.5 is outside the valid range (0, 1)"),
    (["--fuel-law", "x"], "fuel_law = 'x' is not one of: a, b, c, d"),
    (["--aircraft", "nope"], "aircraft = 'nope' is not a built-in aircraft"),
    (["--engine", "nope"], "engine = 'nope' is not one of this airplane's engines"),
    (["--weight-lb", "heavy"], "argument --weight-lb: invalid float value: 'heavy'"),
    (
        ["--korn-technology-factor", "1.2"],
        "korn_technology_factor = 1.2 is outside the valid range [0.7, 1]",
    ),
    (["--thickness-ratio", "0"], "thickness_ratio = 0 is outside the valid range (0, 0.25]"),
    (["--rating", "max"], "rating = 'max' is not one of: toga, mct"),
    (["--engines-operating", "0"], "engines_operating = 0 is outside the valid range [1, 2]"),
    # a value just outside a bound is printed with the digits that put it outside
    (["--fuel-lb", "161000.5"], "fuel_lb = 161,000.5 lb is outside the valid range (0, 161,000]"),
    (["--sweep-deg", "60.0000001"], "sweep_deg = 60.0000001 deg is outside the valid range"),
    (["--isa-dev-c", "-1e2"], "isa_dev_c = -100 C is outside the valid range [-50, 50] C"),
    # options that would otherwise be ignored without a word
    (["--pretty"], "--pretty indents the JSON: give --json too"),
    (["--cost-index-unit", "airbus"], "--cost-index-unit airbus needs --cost-index"),
    (["--mach", "0.2"], "mach = 0.2 is below the drag model's range at this weight, altitude"),
]


def test_cli_choices_ignore_case(run_mrc):
    """--fuel-law D, --rating TOGA, --cost-index-unit Airbus and --engine UHBPR are accepted."""
    args = ["--fuel-law", "D", "--rating", "TOGA", "--engine", "UHBPR", "--json"]
    upper = run_mrc("point", *args, "--cost-index", "50", "--cost-index-unit", "Airbus")
    lower = [a.lower() for a in args] + ["--cost-index", "50", "--cost-index-unit", "airbus"]
    assert upper.returncode == 0, upper.stderr
    assert upper.stdout == run_mrc("point", *lower, check=True).stdout


@pytest.mark.parametrize(("args", "message"), CLI_CASES)
def test_cli_exits_2_with_one_clear_line(run_mrc, args, message):
    out = run_mrc("point", *args)
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1
    assert out.stdout == ""


def test_critical_mach_cli_bad_sweep(run_mrc):
    out = run_mrc("critical-mach", "--cp-inc", "-0.7", "--sweep-deg", "61")
    assert out.returncode == 2
    assert "sweep_deg = 61 deg is outside the valid range [0, 60] deg" in out.stderr


MALFORMED_FILES = [
    ("name = 'x'\n[mass\n", "not valid TOML"),
    ("name = 'x'\n", "missing table [mass]"),
    (
        "engines=['hbpr']\n[mass]\nmtow_lb=400000\nmlw_lb=320000\nfuel_capacity_lb=161000\n",
        "missing table [wing]",
    ),
]


def reference_text():
    from mrc_core.aircraft import AIRCRAFT_DIR

    return (AIRCRAFT_DIR / "reference.toml").read_text()


@pytest.mark.parametrize(("text", "message"), MALFORMED_FILES)
def test_malformed_airplane_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_aircraft(path)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "cd0 = 0.020",
            "cd0 = -0.02",
            "field polar.cd0 = -0.02 is outside the valid range (0, 0.2]",
        ),
        (
            "sweep_deg = 35",
            "sweep_deg = 80",
            "field wing.sweep_deg = 80 is outside the valid range",
        ),
        ("area_ft2 = 3100", "area_ft2 = 'big'", "field wing.area_ft2 = 'big' must be a number"),
        ("lock_exponent_m = 4 ", "lock_exponent_m = 1 ", "field wave_drag.lock_exponent_m = 1"),
        ("k_induced = 0.045\n", "", "missing field polar.k_induced"),
    ],
)
def test_bad_airplane_field(tmp_path, old, new, message, run_mrc):
    text = reference_text()
    assert old in text
    path = tmp_path / "plane.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ValueError) as error:
        load_aircraft(path)
    assert message in str(error.value)
    assert str(path) in str(error.value)
    out = run_mrc("point", "--aircraft", path)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


def test_airplane_file_with_inline_engine(tmp_path, run_mrc):
    text = reference_text().replace('engines = ["hbpr", "uhbpr"]', "")
    text = text.replace('default_engine = "hbpr"', 'default_engine = "mine"')
    text += """
[engine.mine]
bpr = 6.0
count = 2
toga_thrust_lb = 60000
mct_thrust_lb = 54000
tsfc0_per_h = 0.38
fuel_law_exponent_n = 0.8
thrust_d1 = -8.5e-4
thrust_d2 = 5.5e-7
"""
    path = tmp_path / "mine.toml"
    path.write_text(text)
    out = run_mrc("point", "--aircraft", path, "--json", check=True)
    assert json.loads(out.stdout)["mrc"]["converged"] is True
    bad = path.read_text().replace("tsfc0_per_h = 0.38", "tsfc0_per_h = 0")
    path.write_text(bad)
    with pytest.raises(ValueError, match=r"\[engine.mine\]: field tsfc0_per_h = 0 is outside"):
        load_aircraft(path)


def test_unknown_point_field_is_named():
    from mrc_core.cruise import build_model, conditions, evaluate_at_mach

    model = build_model(conditions())
    with pytest.raises(ValueError, match=r"fields: unknown point field\(s\) \['range_km'\]"):
        evaluate_at_mach(model, 0.8, fields=("mach", "range_km"))
