"""calibrate_friction on synthetic data with known parameters; identifiability; the new engine file."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pandas as pd
import pytest
from _synthetic import analytic_trace as _trace  # tests/_synthetic.py

import enginelab as el
from enginelab import units
from enginelab.calibration import (
    FrictionPoint,
    calibrate_friction,
    identifiability,
    point_fmep,
    read_friction_data,
)
from enginelab.errors import InputError

ENG = el.Engine.load("man-5l16-24")


def _points(truth, specs):
    pts = []
    for name, speed, pmax in specs:
        th, pg = _trace(ENG, pmax)
        pt = FrictionPoint(speed, 0.5, 1.0, name, None, th, pg, False)
        pt.fmep = point_fmep(truth, pt)
        pts.append(pt)
    return pts


SPECS = [("a", 800.0, 110.0), ("b", 1000.0, 145.0), ("c", 1200.0, 180.0), ("d", 1100.0, 120.0)]


def test_recovers_known_parameters_and_loo_is_exact_on_exact_data():
    truth = ENG.replace({"friction.scale": 1.3, "valve_train.spring_load_N": 700.0})
    pts = _points(truth, SPECS)
    res = calibrate_friction(ENG, pts, ["friction.scale", "valve_train.spring_load_N"])
    assert res.values["friction.scale"] == pytest.approx(1.3, rel=1e-5)
    assert res.values["valve_train.spring_load_N"] == pytest.approx(700.0, rel=1e-5)
    assert res.on_bound == []
    assert np.max(np.abs(res.points["error"])) < 1e-8
    assert len(res.loo) == 4 and np.max(np.abs(res.loo["error"])) < 1e-6
    assert res.identifiable == 2
    assert ENG.raw["valve_train"]["spring_load_N"]["value"] == 550  # start engine untouched


def test_loo_error_sees_a_bad_point():
    truth = ENG.replace({"friction.scale": 1.3, "valve_train.spring_load_N": 700.0})
    pts = _points(truth, SPECS)
    pts[1].fmep *= 1.05  # one point 5 % off the model
    res = calibrate_friction(ENG, pts, ["friction.scale", "valve_train.spring_load_N"])
    loo = res.loo.set_index("name")["error"]
    # predicted without itself, the bad point misses by about its 5 % (the others much less)
    assert -0.08 < loo["b"] < -0.02
    assert abs(loo["a"]) < abs(loo["b"]) and abs(loo["c"]) < abs(loo["b"])


def test_fit_on_subset_predicts_the_rest():
    truth = ENG.replace({"friction.scale": 0.9})
    pts = _points(truth, SPECS)
    res = calibrate_friction(ENG, pts, ["friction.scale"], fit_on=["c"], leave_one_out=False)
    assert res.values["friction.scale"] == pytest.approx(0.9, rel=1e-6)
    pr = res.points.set_index("name")
    assert not pr.loc["a", "used_in_fit"] and pr.loc["c", "used_in_fit"]
    assert np.max(np.abs(pr["error"])) < 1e-8  # the model is exact here, so are the predictions


def test_k_and_t_enter_only_as_k_t_cubed():
    pts = _points(ENG, SPECS)
    ident = identifiability(
        ENG, pts, ["rings.fitting_factor", "rings.radial_thickness_mm"], simulate=False
    )
    J = ident["sensitivity"]
    np.testing.assert_allclose(
        J["rings.radial_thickness_mm"], 3.0 * J["rings.fitting_factor"], rtol=1e-6
    )
    s = ident["singular_values"]
    assert ident["rank"] == 1 and s[-1] < 1e-6 * s[0]
    # the unseen combination is d ln K : d ln t = 3 : -1
    v = ident["combinations"].iloc[:, 1].to_numpy()
    assert abs(v[0] / v[1]) == pytest.approx(3.0, rel=1e-4)


def test_bound_hit_is_reported():
    truth = ENG.replace({"friction.scale": 1.3})
    pts = _points(truth, SPECS[:2])
    start = ENG.replace({"friction.scale": 1.0})
    res = calibrate_friction(start, pts, ["friction.scale"], bounds={"friction.scale": (0.5, 1.1)})
    assert res.values["friction.scale"] == pytest.approx(1.1, rel=1e-6)
    assert res.on_bound == ["friction.scale"]
    assert "ON A BOUND" in res.summary()


def test_write_new_file_never_the_start_file(tmp_path):
    bundled = ENG.source
    before = hashlib.sha256(open(bundled, "rb").read()).hexdigest()
    truth = ENG.replace({"friction.scale": 1.25})
    res = calibrate_friction(ENG, _points(truth, SPECS[:2]), ["friction.scale"])
    out = res.write(tmp_path / "new.toml")
    new = el.Engine.load(out)
    assert new.friction.scale == pytest.approx(1.25, rel=1e-5)
    assert "CALIBRATED" in new.notes["friction.scale"]["note"]
    with pytest.raises(InputError, match="refusing to overwrite"):
        res.write(bundled)
    assert hashlib.sha256(open(bundled, "rb").read()).hexdigest() == before


def test_read_friction_data_csv_and_errors(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("speed_rpm,load,fmep_bar\n1200,1.0,2.7\n952.46,0.5,2.0\n")
    pts = read_friction_data(f)
    assert [p.fmep for p in pts] == [2.7 * units.BAR, 2.0 * units.BAR]
    f.write_text("speed_rpm,fmep_bar\n1200,2.7\n")
    with pytest.raises(InputError, match="lacks column"):
        read_friction_data(f)
    f.write_text("speed_rpm,load,fmep_bar\n1200,100,2.7\n")
    with pytest.raises(InputError, match="fraction"):
        read_friction_data(f)
    with pytest.raises(InputError, match="not in"):
        calibrate_friction(ENG, _points(ENG, SPECS[:1]), ["rings.no_such_key"])
    with pytest.raises(InputError, match="cannot determine"):
        calibrate_friction(
            ENG, _points(ENG, SPECS[:1]), ["friction.scale", "valve_train.spring_load_N"]
        )


def test_friction_data_as_a_spreadsheet_exports_it(tmp_path):
    """';' with the decimal comma (a German or Greek Excel's CSV), tab, and .xlsx read the
    same points as the plain CSV."""
    plain = tmp_path / "d.csv"
    plain.write_text("name,speed_rpm,load,fmep_bar\nA,1200,1.0,2.7\nB,952.46,0.5,2.05\n")
    want = [(p.name, p.speed_rpm, p.load, p.fmep) for p in read_friction_data(plain)]
    semi = tmp_path / "semi.csv"
    semi.write_bytes(
        "# Prüfstand, Messung 3\nname;speed_rpm;load;fmep_bar\nA;1200;1,0;2,7\nB;952,46;0,5;2,05\n".encode(
            "cp1252"
        )
    )
    tab = tmp_path / "tab.txt"
    tab.write_text("name\tspeed_rpm\tload\tfmep_bar\nA\t1200\t1.0\t2.7\nB\t952.46\t0.5\t2.05\n")
    book = tmp_path / "d.xlsx"
    pd.read_csv(plain).to_excel(book, index=False)
    for f in (semi, tab, book):
        got = [(p.name, p.speed_rpm, p.load, p.fmep) for p in read_friction_data(f)]
        assert got == want, f.name  # the same text gives the same doubles


def test_thesis_points_one_parameter_on_100_percent():
    """The bundled engine: friction.scale fitted at 100 % (simulated traces), 50/75 % predicted."""
    res = calibrate_friction(ENG, None, ["friction.scale"], fit_on=["100%"], leave_one_out=False)
    pr = res.points.set_index("name")
    assert pr.loc["100%", "error"] == pytest.approx(0.0, abs=2e-3)
    assert res.on_bound == []
    # the bundled file carries the scale this fit gives (tools/calibrate_friction.py --apply)
    assert ENG.friction.scale == pytest.approx(res.values["friction.scale"], rel=5e-3)
    assert math.isfinite(pr.loc["50%", "error"]) and math.isfinite(pr.loc["75%", "error"])


def test_cli_calibrate_writes_a_new_file(tmp_path, capsys):
    from enginelab import cli

    data = tmp_path / "fmep.csv"
    data.write_text("name,speed_rpm,load,fmep_bar\n100%,1200,1.0,2.7\n50%,952.46,0.5,2.0\n")
    out = tmp_path / "cal.toml"
    rc = cli.main(
        ["calibrate", str(data), "--engine", "man-5l16-24", "-o", str(out), "--fit-on", "100%"]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "PREDICTED" in text and "friction.scale" in text
    assert el.Engine.load(out).friction.scale == pytest.approx(ENG.friction.scale, rel=5e-3)
    assert cli.main(["calibrate", str(data), "-o", ENG.source]) == 2  # never the bundled file


def test_measured_traces_without_a_reference_in_their_header(tmp_path, capsys):
    """A trace whose header does not say absolute or gauge (an indicating system's 'P_Zyl1' in
    'bar') is referenced by the row's `pressure` column or by absolute= / --absolute, as
    `enginelab friction --absolute` does; without either the message names the way."""
    from enginelab import cli

    sample = el._paths.TRACES_DIR / "sample_1200rpm_100pct.csv"
    raw = pd.read_csv(sample, comment="#")
    plain = tmp_path / "p.csv"
    raw.rename(columns={"p_cyl1_abs [bar]": "P_Zyl1 [bar]"}).to_csv(plain, index=False)
    labelled = tmp_path / "labelled.csv"
    raw.to_csv(labelled, index=False)
    data = tmp_path / "fmep.csv"
    data.write_text("name,speed_rpm,load,fmep_bar,trace\nA,1200,1.0,2.7,labelled.csv\n")
    want = calibrate_friction(ENG, data, leave_one_out=False).values["friction.scale"]
    data.write_text("name,speed_rpm,load,fmep_bar,trace\nA,1200,1.0,2.7,p.csv\n")
    with pytest.raises(InputError, match="absolute or gauge"):
        calibrate_friction(ENG, data, leave_one_out=False)
    got = calibrate_friction(ENG, data, leave_one_out=False, absolute=True)
    assert got.values["friction.scale"] == want
    data.write_text("name,speed_rpm,load,fmep_bar,trace,pressure\nA,1200,1.0,2.7,p.csv,absolute\n")
    assert calibrate_friction(ENG, data, leave_one_out=False).values["friction.scale"] == want
    # read as gauge, the same numbers are 1.013 bar higher: the ring and bearing terms see more
    data.write_text("name,speed_rpm,load,fmep_bar,trace,pressure\nA,1200,1.0,2.7,p.csv,gauge\n")
    assert calibrate_friction(ENG, data, leave_one_out=False).values["friction.scale"] < want
    data.write_text("name,speed_rpm,load,fmep_bar,trace,pressure\nA,1200,1.0,2.7,p.csv,abs\n")
    with pytest.raises(InputError, match="write absolute or gauge"):
        read_friction_data(data)
    data.write_text("name,speed_rpm,load,fmep_bar,trace\nA,1200,1.0,2.7,p.csv\n")
    out = tmp_path / "cal.toml"
    assert cli.main(["calibrate", str(data), "-o", str(out), "--absolute"]) == 0
    assert el.Engine.load(out).friction.scale == pytest.approx(want, rel=1e-5)


def test_a_point_without_a_trace_on_a_friction_only_file_says_why(tmp_path):
    """With an engine file that has no engine-model tables, a point without a trace cannot be
    simulated: the message names the point and the way out, before anything runs."""
    from enginelab.errors import EngineDataError

    sample = el._paths.TRACES_DIR / "sample_1200rpm_100pct.csv"
    pd.read_csv(sample, comment="#").to_csv(tmp_path / "t.csv", index=False)
    data = tmp_path / "fmep.csv"
    data.write_text("name,speed_rpm,load,fmep_bar,trace\nA,1200,1.0,2.7,t.csv\nB,1000,0.5,2.0,\n")
    mine = el.Engine.load(el._paths.ENGINE_TEMPLATE)
    with pytest.raises(EngineDataError, match=r"friction point B has no trace.*missing table"):
        calibrate_friction(mine, data, leave_one_out=False)
    data.write_text("name,speed_rpm,load,fmep_bar,trace\nA,1200,1.0,2.7,t.csv\n")
    assert calibrate_friction(mine, data, leave_one_out=False).on_bound == []
