"""`mrc point` output: the table, and the JSON object of the issue."""

import json

import pytest

from mrc_core import POINT_FIELDS, cruise_points

REQUIRED = {
    "mach",
    "tas_kt",
    "sar_nm_per_1000lb",
    "range_nm",
    "fuel_flow_lb_per_h",
    "cl",
    "cd",
    "wave_drag_fraction",
    "mach_cr",
    "mach_dd",
    "thrust_margin_lb",
    "converged",
    "iterations",
}


def test_point_json_has_every_operating_point_and_field(run_mrc):
    out = run_mrc("point", "--cost-index", "100", "--mach", "0.8", "--json", check=True)
    data = json.loads(out.stdout)
    assert list(data) == ["mrc", "lrc", "econ", "md", "max_level", "at_mach"]
    for point in data.values():
        assert REQUIRED <= set(point)
        assert set(point) == set(POINT_FIELDS)
    assert data["mrc"]["mach"] == pytest.approx(0.778, abs=0.002)
    assert data["mrc"]["range_nm"] == pytest.approx(5931, rel=0.005)
    assert data["at_mach"]["mach"] == 0.8
    assert data["mrc"]["mach"] < data["econ"]["mach"] < data["max_level"]["mach"]


def test_point_json_equals_api(run_mrc):
    args = ["--altitude-ft", "37000", "--weight-lb", "350000", "--engine", "uhbpr"]
    out = run_mrc("point", *args, "--fuel-law", "c", "--no-wave-drag", "--json", check=True)
    api = cruise_points(
        engine="uhbpr", altitude_ft=37000, weight_lb=350000, fuel_law="c", wave_drag=False
    ).point()
    assert json.loads(out.stdout) == json.loads(json.dumps(api))


def test_point_table_default_reference_case(run_mrc):
    out = run_mrc("point", "--cost-index", "100", check=True)
    lines = out.stdout.splitlines()
    assert "reference / HBPR x2 MCT, 33,000 ft" in lines[0]
    labels = [line.split()[0] for line in lines[3:]]
    assert labels == ["MRC", "LRC", "ECON", "M_MD", "max"]
    assert "0.7779" in lines[3]
    # the M_MO flag, as the explorer's status shows it: CI 999's ECON and the max level exceed
    fast = run_mrc("point", "--cost-index", "999", check=True).stdout.splitlines()
    assert fast[1].split()[-3:] == ["M_MO", "conv", "iter"]  # "> M_MO" is third from the end
    flags = {row.split()[0]: row.split()[-3] for row in fast[3:8]}
    assert flags == {"MRC": "no", "LRC": "no", "ECON": "YES", "M_MD": "no", "max": "YES"}


def test_unconverged_points_are_flagged_not_printed_as_numbers(run_mrc):
    """Law (b) without wave drag: LRC lies beyond M 0.999, so it is flagged, with no Mach."""
    out = run_mrc("point", "--fuel-law", "b", "--no-wave-drag", "--json", check=True)
    lrc = json.loads(out.stdout)["lrc"]
    assert lrc["converged"] is False and lrc["mach"] is None
    flags = ("converged", "thrust_feasible", "above_mmo", "iterations")
    assert all(value is None for name, value in lrc.items() if name not in flags)  # cd_wave too
    table = run_mrc("point", "--fuel-law", "b", "--no-wave-drag", check=True).stdout
    notes = [line for line in table.splitlines() if line.startswith("not converged")]
    assert len(notes) == 1 and notes[0].endswith(": LRC")


def test_one_engine_inoperative_reduces_max_level_mach(run_mrc):
    low = ["--altitude-ft", "20000", "--weight-lb", "350000", "--json"]
    aeo = json.loads(run_mrc("point", *low, check=True).stdout)
    oei = json.loads(run_mrc("point", *low, "--engines-operating", "1", check=True).stdout)
    assert oei["max_level"]["converged"] and aeo["max_level"]["converged"]
    assert oei["max_level"]["mach"] < aeo["max_level"]["mach"]
    assert oei["mrc"]["thrust_margin_lb"] < aeo["mrc"]["thrust_margin_lb"]


def test_no_max_level_says_why(run_mrc):
    """Above its one-engine ceiling the airplane has no max level because thrust is below the
    drag at M_MD; without wave drag, because thrust still exceeds it at M 0.999."""
    oei = run_mrc("point", "--engines-operating", "1", check=True).stdout
    md = json.loads(run_mrc("point", "--engines-operating", "1", "--json", check=True).stdout)
    assert md["md"]["thrust_margin_lb"] < 0 and md["max_level"]["converged"] is False
    margin = f"{md['md']['thrust_margin_lb']:,.0f}"
    assert f"thrust is below the drag at every Mach (margin at M_MD {margin} lb)" in oei
    free = run_mrc("point", "--no-wave-drag", check=True).stdout
    assert "no max level: thrust exceeds the drag up to M 0.999" in free
    assert "no max level" not in run_mrc("point", check=True).stdout
    tiny_wing = run_mrc("point", "--wing-area-ft2", "100", check=True).stdout
    assert "no max level: M_MD has no root in the model's range" in tiny_wing
    # level flight only below M_MD (thrust lapses with speed): a max level, not "no level flight"
    behind = ("--altitude-ft", "36549.8", "--weight-lb", "303564", "--engine", "uhbpr")
    behind += ("--engines-operating", "1", "--rating", "toga", "--json")
    near_ceiling = json.loads(run_mrc("point", *behind, check=True).stdout)
    assert near_ceiling["md"]["thrust_margin_lb"] < 0 and near_ceiling["max_level"]["converged"]
    assert near_ceiling["max_level"]["mach"] < near_ceiling["md"]["mach"]


def test_toga_rating_raises_max_level_mach_and_max_level_is_feasible(run_mrc):
    mct = json.loads(run_mrc("point", "--json", check=True).stdout)["max_level"]
    toga = json.loads(run_mrc("point", "--rating", "toga", "--json", check=True).stdout)
    assert toga["max_level"]["mach"] > mct["mach"]
    assert mct["thrust_feasible"] and abs(mct["thrust_margin_lb"]) < 1e-3


def test_compile_notice_once_on_a_numba_cache_miss(capsys):
    """A first run on a machine compiles the kernels for minutes: the command line says so,
    once, on stderr (numba fires its compile event on a cache miss only)."""
    numba = pytest.importorskip("numba")
    from numba.core import event

    from mrc_core import cli

    cli.announce_compiles()
    listener = cli._registered[0]
    try:
        listener.shown = False
        numba.njit(lambda x: x + 1)(1)  # not cached: compiled here
        numba.njit(lambda x: x + 2)(1)
        assert capsys.readouterr().err.count(cli.COMPILE_NOTICE) == 1
    finally:
        event.unregister("numba:compile", listener)
        cli._registered.clear()


def test_no_compile_notice_when_the_kernels_are_cached(run_mrc):
    """The session fixture has compiled (or loaded) the kernels: a point prints no notice."""
    out = run_mrc("point", "--cost-index", "50", "--json")
    assert out.returncode == 0 and out.stderr == ""


def test_version_and_bare_command(run_mrc):
    from importlib import metadata

    import mrc_core

    version = run_mrc("--version", check=True)
    assert metadata.version("mrc") == mrc_core.__version__  # pyproject.toml and the package
    assert version.stdout.strip() == f"mrc {mrc_core.__version__}"
    bare = run_mrc()
    assert bare.returncode == 2 and bare.stdout == ""
    for command in ("point", "critical-mach", "sweep", "summarize", "report"):
        assert command in bare.stderr
