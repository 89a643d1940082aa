"""Report figures: drawn by forked renderers beside the simulation and the tables, the same
bytes as drawn in-process; failures reach the caller; every panel names its quantity and unit.
The workbook: read back by openpyxl, the same numbers as the CSV tables."""

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from enginelab import _report_figures as rf
from enginelab import _xlsx, cli, report
from enginelab.errors import InputError
from enginelab.studies import run_study

openpyxl = pytest.importorskip("openpyxl")


@pytest.fixture(scope="module")
def study():
    return run_study("steady", progress=False)


def _pngs(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("fig_*.png"))}


def _forks_elsewhere(request) -> bool:
    """True if this test ran (and passed) in a fresh interpreter instead of here.

    A process with threads (left behind by the browser or Dask tests of the same session)
    refuses to fork, so the forked renderers are tested in a new process that has none.
    """
    if report._can_fork():
        return False
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", request.node.nodeid],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert " passed" in run.stdout and "skipped" not in run.stdout, run.stdout[-2000:]
    return True


def test_forked_figures_equal_the_in_process_ones(study, tmp_path, monkeypatch, request):
    if _forks_elsewhere(request):
        return
    figures = report.ReportFigures(tmp_path / "fork")
    assert figures.pool is not None  # the figures are being drawn by the renderers
    figures.add(study, final=True)
    figures.finish()
    monkeypatch.setenv("ENGINELAB_REPORT_FORK", "0")
    report.write_report(study, tmp_path / "inline")
    forked, inline = _pngs(tmp_path / "fork"), _pngs(tmp_path / "inline")
    # three steady points: two component figures each, the pie, the correlation bars
    assert len(inline) == 8
    assert forked == inline
    assert not list((tmp_path / "fork").glob(".*"))  # no temporary file left


@pytest.mark.parametrize("fork", ["1", "0"])
def test_a_failure_in_a_renderer_reaches_the_caller(study, tmp_path, monkeypatch, fork):
    def broken(**data):
        raise ValueError("no figure today")

    monkeypatch.setenv("ENGINELAB_REPORT_FORK", fork)
    monkeypatch.setattr(rf, "_pie", broken)  # before the fork: the renderers inherit it
    # RuntimeError from a forked renderer; the ValueError itself where the figures run in-process
    expected = RuntimeError if report._can_fork() else ValueError
    with pytest.raises(expected, match="no figure today"):
        report.write_report(study, tmp_path)
    # the tables and the other figures were written all the same, no temporary file left
    assert (tmp_path / "summary.md").exists()
    assert not list(tmp_path.glob(".*"))


def test_figures_have_axis_labels_with_units(study, tmp_path, monkeypatch):
    """The shared panel grid refills titles and labels: each figure names its own quantities."""
    seen = []
    orig = rf.save_figure

    def spy(fig, path, dpi=rf.FIGURE_DPI):
        seen.append(
            (
                path.name,
                [ax.get_ylabel() for ax in fig.axes],
                [ax.get_xlabel() for ax in fig.axes],
                fig.texts[0].get_text() if fig.texts else "",
            )
        )
        orig(fig, path, dpi)

    monkeypatch.setattr(rf, "save_figure", spy)
    report.write_figures(study, tmp_path)
    grid = [s for s in seen if "components" in s[0]]
    assert len(grid) == 6
    for name, ylabels, xlabels, title in grid:
        assert ylabels[:7] == ["torque [N m]"] * 7 and ylabels[7] == "p [bar]", name
        assert xlabels[-2:] == ["crank angle of cylinder 1 [°CA]"] * 2, name
        assert ("cylinder 1" in title) == ("cyl1" in name), name
    bars = dict((s[0], s[1]) for s in seen)["fig_fmep_correlations.png"]
    assert bars == ["FMEP [bar]"]


def test_run_study_hands_over_each_result_and_each_figure_once():
    seen = []
    res = run_study("50-75", progress=False, on_result=seen.append)
    # computed from the top down (75 % starts 50 %), each handed over when it is in
    assert [(list(p.steady), list(p.transients)) for p in seen] == [
        (["75%"], []),
        (["75%", "50%"], []),
        (["75%", "50%"], ["50-75"]),
    ]
    assert seen[-1].transients["50-75"] is res.transients["50-75"]
    # handed over as ReportFigures does: every figure once, the correlation bars only when
    # every steady point is in (with the load step)
    done, paths, keys = set(), [], []
    for part in [*seen, res]:
        jobs = report.figure_jobs(part, "out", done, final=part is res)
        done |= set(jobs)
        keys.append(sorted(jobs))
        paths += [j[1]["path"].name for js in jobs.values() for j in js]
    assert keys == [
        ["steady 75%"],
        ["steady 50%"],
        ["correlations", "transient 50-75"],
        [],
    ]
    whole = report.figure_jobs(res, "out")
    assert sorted(paths) == sorted(j[1]["path"].name for js in whole.values() for j in js)
    assert len(paths) == len(set(paths)) == 7


def test_partial_studies_hand_over_each_figure_once(study):
    """Steady points handed over one by one, then the whole study: every job exactly once."""
    done, paths = set(), []
    for k in range(1, len(study.steady) + 1):
        part = type(study)(study.engine, dict(list(study.steady.items())[:k]))
        jobs = report.figure_jobs(part, "out", done, final=False)
        assert "correlations" not in jobs  # needs every steady point
        done |= set(jobs)
        paths += [j[1]["path"].name for js in jobs.values() for j in js]
    jobs = report.figure_jobs(study, "out", done, final=True)
    paths += [j[1]["path"].name for js in jobs.values() for j in js]
    whole = report.figure_jobs(study, "out")
    assert sorted(paths) == sorted(j[1]["path"].name for js in whole.values() for j in js)
    assert len(paths) == len(set(paths)) == 8


def test_study_command_writes_every_figure_once(tmp_path, capsys, request):
    """`enginelab study 50-75`: each result's figures handed over as it comes, drawn once."""
    if _forks_elsewhere(request):
        return
    out = tmp_path / "rep"
    assert cli.main(["study", "50-75", "-o", str(out), "--no-progress"]) == 0
    assert "writing the report" in capsys.readouterr().out
    expected = {
        "fig_steady_50pct_cyl1_components.png",
        "fig_steady_50pct_engine_components.png",
        "fig_steady_75pct_cyl1_components.png",
        "fig_steady_75pct_engine_components.png",
        "fig_fmep_correlations.png",  # no 100 % point: no pie
        "fig_transient_50_75_speed.png",
        "fig_transient_50_75_components.png",
    }
    assert set(_pngs(out)) == expected
    assert all(p.stat().st_size > 10_000 for p in out.glob("fig_*.png"))
    assert not list(out.glob(".*"))


def test_workbook_reads_back_as_the_csv_tables(study, tmp_path, monkeypatch):
    """The workbook (enginelab._xlsx) read by openpyxl holds exactly the CSVs' numbers."""
    monkeypatch.setenv("ENGINELAB_REPORT_FORK", "0")
    report.write_report(study, tmp_path)
    book = pd.read_excel(tmp_path / "enginelab_study.xlsx", sheet_name=None, index_col=0)
    assert list(book)[:1] == ["summary"] and "steady 100% summary" in book
    for name in ("100%", "75%", "50%"):
        csv = pd.read_csv(tmp_path / f"steady_{name.replace('%', 'pct')}_crank.csv", index_col=0)
        sheet = book[f"steady {name}"]
        assert sheet.shape == (720, 18)
        # pandas reads a whole-number cell as int: the index 0, 1, ... compares by value
        pd.testing.assert_frame_equal(
            sheet, csv, check_exact=True, check_dtype=False, check_index_type=False
        )
    corr = pd.read_csv(tmp_path / "fmep_correlations.csv", index_col=0)
    pd.testing.assert_frame_equal(book["correlations"], corr, check_exact=True)
    wb = openpyxl.load_workbook(tmp_path / "enginelab_study.xlsx", read_only=False)
    for ws in wb.worksheets:  # a header row that stays in view, in bold
        assert ws.freeze_panes == "A2" and ws["A1"].font.b and ws["B1"].font.b, ws.title


def test_workbook_cells_of_every_kind(tmp_path):
    df = pd.DataFrame(
        {
            "x": [0.1, -2.5e-300, float("nan"), float("inf")],
            "ok": [True, False, True, False],
            "n": [1, -7, 2**40, 0],
            "text": ["a & b", "<p>", "", None],
        },
        index=pd.Index(["r1", "r2", "r3", "r4"]),
    )
    path = tmp_path / "t.xlsx"
    _xlsx.write_xlsx(path, [("kinds", df, True), ('a "b"', df[["n"]], False)])
    wb = openpyxl.load_workbook(path)
    ws = wb["kinds"]
    rows = [[c.value for c in r] for r in ws.iter_rows()]
    assert rows[0] == [None, "x", "ok", "n", "text"]
    assert rows[1] == ["r1", 0.1, True, 1, "a & b"]
    assert rows[2] == ["r2", -2.5e-300, False, -7, "<p>"]
    assert rows[3][1] is None and rows[3][3] == 2**40  # NaN: an empty cell
    assert rows[4][1] == "inf" and rows[4][4] is None  # as pandas' inf_rep; None: empty
    assert [[c.value for c in r] for r in wb['a "b"'].iter_rows()] == [
        ["n"],
        [1],
        [-7],
        [2**40],
        [0],
    ]


def test_a_laid_out_sheet_has_its_formats_a_frozen_bold_header_and_widths(tmp_path):
    df = pd.DataFrame(
        {
            "cycle [-]": [1, 2, 3],
            "p [bar]": [1.23456789, 2.0, float("nan")],
            "S [-]": [1e-6, 2.5e-7, 3e-5],
            "value": [1200.0, 0.1234567, 7.0],
            "unit": ["rpm", "bar", "%"],
            "note": ["a text of twenty-six chars", "", None],
        }
    )
    fmt = _xlsx.unit_formats(df, "General")
    assert fmt["cycle [-]"] == "0" and fmt["p [bar]"] == "0.000" and fmt["S [-]"] == "General"
    assert fmt["value"] == ["0.0", "0.000", "0.00"] and "unit" not in fmt and "note" not in fmt
    fmt["S [-]"] = '0.00E+00" x"'  # a custom format with a quote in it
    path = tmp_path / "t.xlsx"
    _xlsx.write_xlsx(path, [("laid out", df, False, fmt), ("plain", df, False)])
    wb = openpyxl.load_workbook(path)
    ws = wb["laid out"]
    assert ws.freeze_panes == "A2" and all(c.font.b for c in ws[1])
    assert [c.number_format for c in ws[2]][:3] == ["0", "0.000", '0.00E+00" x"']
    assert [ws.cell(row=r, column=4).number_format for r in (2, 3, 4)] == ["0.0", "0.000", "0.00"]
    assert ws["B2"].value == 1.23456789 and ws["B4"].value is None and ws["C3"].value == 2.5e-7
    # widths: the header, or the longest text below it; numbers do not widen a column
    widths = {k: ws.column_dimensions[k].width for k in "ABF"}
    assert widths == {"A": 12, "B": 12, "F": len("a text of twenty-six chars") + 2}
    plain = wb["plain"]
    assert plain.freeze_panes is None and not plain["A1"].font.b
    assert plain["B2"].number_format == "General"


def test_a_failed_study_leaves_whole_figures_and_no_temporary_file(study, tmp_path, request):
    if _forks_elsewhere(request):
        return
    with pytest.raises(KeyError, match="the transients failed"):
        with report.ReportFigures(tmp_path / "a") as figures:
            figures.add(study)  # the steady points' figures and the pie: not final
            raise KeyError("the transients failed")
    assert figures.pool is None  # the renderers are done and reaped
    assert len(_pngs(tmp_path / "a")) == 7  # what was handed over is drawn whole
    assert not list((tmp_path / "a").glob(".*"))
    with pytest.raises(KeyError):
        with report.ReportFigures(tmp_path / "b"):
            raise KeyError("bad input")  # nothing handed over: no folder made
    assert not (tmp_path / "b").exists()


def test_an_unusable_report_folder_is_a_one_line_input_error(study, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("not a folder")
    with pytest.raises(InputError, match="a_file: cannot create the report folder"):
        report.write_report(study, f)
    with pytest.raises(InputError, match="choose another output path"):
        with report.ReportFigures(f / "sub") as figures:
            figures.add(study)  # what run_study's on_result does after the first point
    assert f.read_text() == "not a folder"


def test_the_report_gives_the_correlations_as_a_markdown_table(study):
    """summary.md's correlation section is a table of the correlation_table's numbers, not
    pandas' fixed-width text (written without the optional tabulate, it was a paragraph)."""
    text = report.summary_markdown(study)
    section = text.split("## FMEP against the correlations (thesis fig. 64)\n\n", 1)[1]
    rows = section.split("\n\n", 1)[0].splitlines()
    table = report.correlation_table(study)
    assert rows[0] == "| quantity | " + " | ".join(table.index) + " |"
    assert len(rows) == 2 + len(report.CORRELATION_ROWS)
    cf = next(r for r in rows if r.startswith("| FMEP, Chen & Flynn 1965 [bar] |"))
    cells = [c.strip() for c in cf.strip("|").split("|")]
    assert cells[1:] == [f"{v:.3f}" for v in table["chen_flynn_1965_bar"]]
