"""The study report: tables (CSV + one Excel workbook), figures and ``summary.md``.

``write_report(study, out_dir)`` writes, for a :class:`~enginelab.studies.StudyResult`:

* ``steady_<case>_crank.csv``: per degCA, each friction component and the total for
  cylinder 1 and for the engine, with p and V of cylinder 1 (thesis figs 18-38);
* ``transient_<case>_cycles.csv``: per cycle time, speed, TC speed, charge air, fuel,
  IMEP, BMEP, FMEP and each component's cycle-mean torque per cylinder and for the engine
  (figs 15-17, 39-62);
* ``enginelab_study.xlsx``: a sheet per case and a summary sheet;
* ``fig_*.png``: every figure class of the thesis' chapter 7, units on every axis;
* ``summary.md``: the thesis' numbers beside enginelab's, with the difference.

Every file is written to a temporary name in the same folder and renamed when complete.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import _report_figures as _rf
from . import correlations as _corr
from . import engine_results as _er
from . import friction as _fr
from ._xlsx import write_xlsx
from .atomic import atomic_write
from .errors import InputError
from .kinematics import mean_piston_speed
from .studies import load_acceptance_limits, thesis_targets
from .units import BAR, KW

# short labels of the components (the one table: friction.COMPONENT_LABELS)
COMPONENT_LABELS = {k: _fr.COMPONENT_LABELS[k][0] for k in _fr.COMPONENTS}

# What the thesis reports (NTUA 2007, chapter 7), held against enginelab's results: read from
# data/studies/thesis_targets.toml (the one place of these numbers).
THESIS = thesis_targets()
# the class rules of a load step (data/studies/load_acceptance.toml)
LIMITS = load_acceptance_limits()


# ------------------------------------------------------------------ atomic writes
# the one writer of the package (enginelab.atomic): whole files, the user's umask
_atomic = atomic_write


def _make_folder(out):
    """Create the report folder ``out`` (and its parents), or a one-line InputError."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{out}: cannot create the report folder here ({exc.strerror}); "
            "choose another output path"
        ) from None


def _csv(df, path):
    _atomic(path, lambda t: df.to_csv(t, index=True))


# the figures are drawn from plain data by enginelab._report_figures (matplotlib lives there)
FIGURE_DPI = _rf.FIGURE_DPI
save_figure = _rf.save_figure


# ------------------------------------------------------------------ tables
def steady_crank_table(res) -> pd.DataFrame:
    """Per degCA: the six components and the total of cylinder 1 and of the engine [N m]."""
    c = res.crank.iloc[:-1]
    out = pd.DataFrame(
        {"theta_deg": c["theta_deg"], "cyl1_p_bar": c["cyl1_p_bar"], "cyl1_V_dm3": c["cyl1_V_dm3"]}
    )
    for name in _fr.COMPONENTS:
        out[f"cyl1_{name}_Nm"] = c[f"cyl1_{name}_Nm"]
    out["cyl1_total_Nm"] = c["cyl1_friction_total_Nm"]
    for name in _fr.COMPONENTS:
        out[f"engine_{name}_Nm"] = c[f"engine_{name}_Nm"]
    out["engine_total_Nm"] = c["engine_friction_total_Nm"]
    out["engine_gas_torque_Nm"] = c["torque_gas_Nm"]
    out["engine_brake_torque_Nm"] = c["torque_brake_Nm"]
    return out.set_index("theta_deg")


TRANSIENT_COLUMNS = [
    "time_s",
    "speed_rpm",
    "speed_setpoint_rpm",
    "tc_speed_rpm",
    "charge_air_pressure_bar",
    "fuel_per_cycle_mg",
    "limiter_active",
    "imep_bar",
    "bmep_bar",
    "fmep_bar",
    "surge_margin_min",
]


def transient_cycle_table(tr) -> pd.DataFrame:
    """Per cycle: the quantities of the thesis' figs 15-17 and 39-62."""
    c = tr.cycle
    cols = list(TRANSIENT_COLUMNS)
    for name in _fr.COMPONENTS:
        cols.append(f"torque_{name}_Nm")
        cols += sorted(
            [k for k in c.columns if k.startswith(f"torque_{name}_cyl")],
            key=lambda s: int(s.split("cyl")[1].split("_")[0]),
        )
    return c[cols]


def correlation_table(study) -> pd.DataFrame:
    """FMEP of the crank-angle model against the three correlations at the steady points [bar]."""
    eng = study.engine
    rows = []
    for name, r in study.steady.items():
        n = r.speed_rpm
        cm = mean_piston_speed(eng.geometry.stroke, n)
        pmax = r["p_max_bar"] * BAR
        rows.append(
            {
                "case": name,
                "speed_rpm": n,
                "p_max_bar": r["p_max_bar"],
                "mean_piston_speed_m_s": cm,
                "enginelab_fmep_bar": r["fmep_bar"],
                "thesis_fmep_bar": THESIS["fmep_bar"].get(name, float("nan")),
                "chen_flynn_1965_bar": _corr.chen_flynn_1965(pmax, cm) / BAR,
                "millington_hartles_1968_bar": _corr.millington_hartles_1968(
                    eng.geometry.compression_ratio, n, cm
                )
                / BAR,
                "winterbone_tennant_1981_bar": _corr.winterbone_tennant_1981(n, pmax) / BAR,
            }
        )
    return pd.DataFrame(rows).set_index("case")


#: Rows of the report's correlation table: :func:`correlation_table` column -> (label, format).
CORRELATION_ROWS = {
    "speed_rpm": ("speed [rpm]", ".0f"),
    "p_max_bar": ("p_max [bar]", ".1f"),
    "mean_piston_speed_m_s": ("mean piston speed [m/s]", ".2f"),
    "thesis_fmep_bar": ("FMEP, thesis [bar]", ".2f"),
    "enginelab_fmep_bar": ("FMEP, enginelab (Rezeka-Henein) [bar]", ".3f"),
    "chen_flynn_1965_bar": ("FMEP, Chen & Flynn 1965 [bar]", ".3f"),
    "millington_hartles_1968_bar": ("FMEP, Millington & Hartles 1968 [bar]", ".3f"),
    "winterbone_tennant_1981_bar": ("FMEP, Winterbone & Tennant 1981 [bar]", ".3f"),
}


def shares(res) -> pd.Series:
    """Component shares of the FMEP [-] of a steady result."""
    v = pd.Series({n: res[f"fmep_{n}_bar"] for n in _fr.COMPONENTS})
    return v / v.sum()


def comparison_table(study) -> pd.DataFrame:
    """The side-by-side table: quantity, thesis, enginelab, difference."""
    rows = []

    def add(q, thesis, ours, unit, how="rel"):
        if how == "rel" and isinstance(thesis, (int, float)) and not math.isnan(thesis):
            diff = f"{(ours - thesis) / thesis * 100:+.1f} %"
        else:
            diff = ""
        rows.append(
            {"quantity": q, "thesis": thesis, "enginelab": ours, "unit": unit, "difference": diff}
        )

    for name in ("50%", "75%", "100%"):
        if name in study.steady:
            add(f"FMEP at {name}", THESIS["fmep_bar"][name], study.steady[name]["fmep_bar"], "bar")
    if "100%" in study.steady:
        s = shares(study.steady["100%"])
        add(
            "ring share (viscous + mixed) at 100 %",
            f"> {100 * THESIS['ring_share_min']:g} %",
            100 * (s["ring_viscous"] + s["ring_mixed"]),
            "%",
            how="none",
        )
        add(
            "valve-train share at 100 %",
            f"~ {100 * THESIS['valve_share']:g} %",
            100 * s["valve_train"],
            "%",
            how="none",
        )
        add("auxiliaries share at 100 %", "small", 100 * s["auxiliaries"], "%", how="none")
        r = study.steady["100%"]
        rated = study.engine.engine  # the rated-point data of the engine file (thesis 6.1)
        add("brake power at 100 %", rated.rated_power / KW, r["brake_power_kW"], "kW")
        p_rated = getattr(rated, "max_firing_pressure", float("nan"))
        add("p_max at 100 %", p_rated / BAR, r["p_max_bar"], "bar")
        add("BSFC at 100 %", getattr(rated, "bsfc_g_kWh", float("nan")), r["bsfc_g_kWh"], "g/kWh")
    m = study.metrics
    if all(k in m for k in ("50-75", "75-100", "50-100")):
        small = 0.5 * (m["50-75"].dynamic_speed_drop_pct + m["75-100"].dynamic_speed_drop_pct)
        ratio = m["50-100"].dynamic_speed_drop_pct / small if small > 0 else float("nan")
        add(
            "speed drop 50-100 / mean of the 25 % steps",
            f"~ {THESIS['speed_drop_ratio']:g}",
            ratio,
            "-",
            how="none",
        )
    if "50-75" in study.transients:
        c = study.transients["50-75"].cycle
        for comp, key in (
            ("ring_viscous", "ring_viscous_rise_50_75_Nm"),
            ("ring_mixed", "ring_mixed_rise_50_75_Nm"),
        ):
            rise = float(c[f"torque_{comp}_cyl1_Nm"].iloc[-1] - c[f"torque_{comp}_cyl1_Nm"].iloc[0])
            add(
                f"{COMPONENT_LABELS[comp]} cycle-mean torque rise 50-75 %, per cylinder",
                f"~ {THESIS[key]:g}",
                rise,
                "N m",
                how="none",
            )
    for n, mm in m.items():
        add(
            f"dynamic speed drop {n}",
            f"<= {100 * LIMITS['speed_drop_max']:g} % (class rule)",
            mm.dynamic_speed_drop_pct,
            "%",
            how="none",
        )
        add(
            f"recovery to +-{100 * LIMITS['recovery_band']:g} % {n}",
            f"<= {LIMITS['recovery_time_max_s']:g} s (class rule)",
            mm.recovery_time_s,
            "s",
            how="none",
        )
    return pd.DataFrame(rows)


def _fmt(v):
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(v)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"


def comparison_markdown(study) -> str:
    t = comparison_table(study)
    lines = ["| quantity | thesis | enginelab | unit | difference |", "|---|---|---|---|---|"]
    for _, r in t.iterrows():
        lines.append(
            f"| {r['quantity']} | {_fmt(r['thesis'])} | {_fmt(r['enginelab'])} | {r['unit']} | "
            f"{r['difference']} |"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------ figures
# Each figure is a job ``(kind, data)`` of plain arrays and strings, drawn by
# enginelab._report_figures in this process or in its forked renderers (ReportFigures).
def _steady_jobs(name, res, out):
    t = steady_crank_table(res)
    tag = name.replace("%", "pct")
    x = t.index.to_numpy(dtype=float)
    for who, label in (("cyl1", "cylinder 1"), ("engine", "engine (5 cylinders)")):
        panels = [
            (
                t[f"{who}_{comp}_Nm"].to_numpy(dtype=float),
                COMPONENT_LABELS.get(comp, "total instantaneous friction"),
                "torque [N m]",
                "C0",
            )
            for comp in [*_fr.COMPONENTS, "total"]
        ]
        panels.append(
            (t["cyl1_p_bar"].to_numpy(dtype=float), "cylinder 1 pressure", "p [bar]", "0.3")
        )
        yield (
            "grid",
            dict(
                x=x,
                panels=panels,
                xlabel="crank angle of cylinder 1 [°CA]",
                xlim=(0, 720),
                title=f"Friction components, {label}, steady {name} load at {res.speed_rpm:.2f} rpm",
                path=out / f"fig_steady_{tag}_{who}_components.png",
            ),
        )


def _transient_jobs(name, tr, out):
    c = tr.cycle
    tag = name.replace("-", "_")
    time_s = c["time_s"].to_numpy(dtype=float)
    yield (
        "speed",
        dict(
            time_s=time_s,
            speed_rpm=c["speed_rpm"].to_numpy(dtype=float),
            setpoint_rpm=c["speed_setpoint_rpm"].to_numpy(dtype=float),
            title=f"Engine speed per cycle, load step {name} %",
            path=out / f"fig_transient_{tag}_speed.png",
        ),
    )
    panels = [
        (
            c[f"torque_{comp}_cyl1_Nm"].to_numpy(dtype=float),
            f"{COMPONENT_LABELS[comp]}, cylinder 1",
            "cycle-mean torque [N m]",
            "C0",
        )
        for comp in _fr.COMPONENTS
    ]
    panels.append(
        (
            c["fmep_bar"].to_numpy(dtype=float),
            "friction mean effective pressure per cycle",
            "FMEP [bar]",
            "C0",
        )
    )
    panels.append(
        (
            c["charge_air_pressure_bar"].to_numpy(dtype=float),
            "charge-air pressure",
            "charge air [bar abs]",
            "C0",
        )
    )
    yield (
        "grid",
        dict(
            x=time_s,
            panels=panels,
            xlabel="time [s]",
            xlim=(float(time_s.min()), float(time_s.max())),
            title=f"Per-cycle friction components, load step {name} %",
            path=out / f"fig_transient_{tag}_components.png",
        ),
    )


def _pie_job(res, out):
    s = shares(res)
    return (
        "pie",
        dict(
            values=s.to_numpy(dtype=float),
            labels=[f"{COMPONENT_LABELS[k]}\n{100 * v:.1f} %" for k, v in s.items()],
            title=f"Shares of the friction at {res.load:.0%} load (FMEP {res['fmep_bar']:.2f} bar)",
            path=out / "fig_shares_pie.png",
        ),
    )


def _correlation_job(study, out):
    t = correlation_table(study)
    series = [
        ("enginelab_fmep_bar", "enginelab (Rezeka-Henein)"),
        ("thesis_fmep_bar", "thesis (Rezeka-Henein)"),
        ("chen_flynn_1965_bar", "Chen & Flynn 1965"),
        ("millington_hartles_1968_bar", "Millington & Hartles 1968"),
        ("winterbone_tennant_1981_bar", "Winterbone & Tennant 1981"),
    ]
    return (
        "bars",
        dict(
            x=np.arange(len(t), dtype=float),
            series=[(t[col].to_numpy(dtype=float), label) for col, label in series],
            ticklabels=[f"{c}\n{t.loc[c, 'speed_rpm']:.0f} rpm" for c in t.index],
            ylabel="FMEP [bar]",
            title="FMEP: crank-angle model against mean-friction correlations (thesis fig. 64)",
            path=out / "fig_fmep_correlations.png",
        ),
    )


def figure_jobs(study, out_dir, done=(), final=True):
    """The jobs of the report's figures of ``study`` as ``{key: [job, ...]}``, leaving out ``done``.

    The figures of a steady point, the pie (100 %) and those of a load step need that result
    alone: they are handed over, and drawn, as soon as it is in (:class:`ReportFigures`). The
    correlation bars need every steady point: they come with the first load step, or with
    ``final`` (the whole study).
    """
    out = Path(out_dir)
    jobs = {}
    for name, r in study.steady.items():
        if f"steady {name}" not in done:
            jobs[f"steady {name}"] = list(_steady_jobs(name, r, out))
    if "100%" in study.steady and "pie" not in done:
        jobs["pie"] = [_pie_job(study.steady["100%"], out)]
    # every steady point is in once a load step is (run_study), or at the end
    if study.steady and "correlations" not in done and (final or study.transients):
        jobs["correlations"] = [_correlation_job(study, out)]
    for name, tr in study.transients.items():
        if f"transient {name}" not in done:
            jobs[f"transient {name}"] = list(_transient_jobs(name, tr, out))
    return jobs


def write_figures(study, out_dir) -> None:
    """Write the report's figures (``fig_*.png``) of a study into ``out_dir``, in this process."""
    renderer = _rf.Renderer()
    for jobs in figure_jobs(study, out_dir).values():
        for job in jobs:
            renderer.run(job)


# threads that hold no lock the figure child needs: tqdm's monitor sleeps on its own event and
# touches only tqdm's bars, which the child does not use
_FORK_SAFE_THREADS = {"MainThread", "tqdm_monitor"}


def _can_fork() -> bool:
    """Whether the figures may be drawn in forked renderers (see :class:`ReportFigures`)."""
    import os
    import threading

    return (
        hasattr(os, "fork")
        and os.environ.get("ENGINELAB_REPORT_FORK", "1") != "0"
        and all(t.name in _FORK_SAFE_THREADS for t in threading.enumerate())
    )


class ReportFigures:
    """The report's figures, drawn by two forked renderers beside the simulation and the tables.

    Start it before the study runs and hand :meth:`add` to
    :func:`enginelab.studies.run_study` as ``on_result``: the figures of each steady point and
    load step are then drawn while the rest runs; :func:`write_report` adds what is left
    (``final``) and writes the tables meanwhile. The renderers
    (:class:`enginelab._report_figures.RendererPool`) are forked only where that is safe: a
    POSIX ``fork`` in a process with no other thread than tqdm's monitor (a forked copy of a
    lock held by another thread would never be released: Jupyter kernels, Dask). Otherwise, or
    with ``ENGINELAB_REPORT_FORK=0``, :meth:`finish` draws the figures here. A failure in a
    renderer is raised by :meth:`finish` with the renderer's message.

    Use it as a context manager: leaving on an exception waits for the renderers quietly.
    """

    def __init__(self, out_dir):
        self.out = Path(out_dir)
        self.done = set()
        self._pending = []  # jobs to draw in this process (no renderers)
        self.pool = _rf.RendererPool() if _can_fork() else None

    def add(self, study, final=False):
        """Hand over the figures of ``study`` not handed over yet (``final``: the whole study)."""
        _make_folder(self.out)
        jobs = figure_jobs(study, self.out, self.done, final)
        self.done |= set(jobs)
        flat = [job for js in jobs.values() for job in js]
        if self.pool is None:
            self._pending += flat
        elif flat:
            self.pool.submit(flat)

    def abort(self):
        """Something failed: let the renderers finish (no temporary file is left), quietly."""
        if self.pool is not None:
            self.pool.close(abort=True)
            self.pool = None
        self._pending = []

    def finish(self):
        """Wait for the figures (or draw them here); raise a renderer's failure."""
        if self.pool is None:
            renderer = _rf.Renderer()
            for job in self._pending:
                renderer.run(job)
            self._pending = []
            return
        errors, self.pool = self.pool.close(), None
        if errors:
            raise RuntimeError(f"drawing the report's figures failed: {'; '.join(errors)}")

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.abort()
        return False


# ------------------------------------------------------------------ the report
def write_report(study, out_dir="results", figures=None) -> dict:
    """Write tables, workbook, figures and summary.md of a study into ``out_dir``; return the paths.

    ``figures``: a :class:`ReportFigures` on ``out_dir`` started before the study ran (it may
    hold the steady figures already); by default one is started here.
    """
    out = Path(out_dir)
    _make_folder(out)
    if figures is None:
        figures = ReportFigures(out)
    try:
        figures.add(study, final=True)  # drawn beside the tables (forked renderers), or after
        written = _write_tables(study, out)
    except BaseException:
        figures.abort()
        raise
    figures.finish()
    return written


def _write_tables(study, out) -> dict:
    written = {}
    sheets = {}
    for name, r in study.steady.items():
        tag = name.replace("%", "pct")
        t = steady_crank_table(r)
        _csv(t, out / f"steady_{tag}_crank.csv")
        _csv(r.summary, out / f"steady_{tag}_summary.csv")
        sheets[f"steady {name}"] = t
        sheets[f"steady {name} summary"] = r.summary
    for name, tr in study.transients.items():
        t = transient_cycle_table(tr)
        _csv(t, out / f"transient_{name.replace('-', '_')}_cycles.csv")
        sheets[f"transient {name}"] = t
    if study.steady:
        ct = correlation_table(study)
        _csv(ct, out / "fmep_correlations.csv")
        sheets["correlations"] = ct
    comp = comparison_table(study)
    _csv(comp.set_index("quantity"), out / "comparison.csv")
    metrics = pd.DataFrame({n: vars(m) for n, m in study.metrics.items()}).T
    if len(metrics):
        _csv(metrics, out / "transient_metrics.csv")

    # every sheet with a bold header row frozen at the top and column widths (layout {}: the
    # numbers keep Excel's General format, the headers carry the units as name suffixes)
    book = [("summary", comp, False, {})]
    if len(metrics):
        book.append(("transient metrics", metrics, True, {}))
    book += [(sname[:31], df, True, {}) for sname, df in sheets.items()]
    _atomic(out / "enginelab_study.xlsx", lambda t: write_xlsx(t, book))
    md = summary_markdown(study)
    _atomic(out / "summary.md", lambda t: Path(t).write_text(md, encoding="utf-8"))
    written["summary"] = out / "summary.md"
    written["workbook"] = out / "enginelab_study.xlsx"
    return written


def summary_markdown(study) -> str:
    lines = [
        f"# enginelab study report: {study.engine.name}",
        "",
        "What the thesis (NTUA LME 2007, chapter 7) reports beside what enginelab computes with the bundled "
        "engine file (one set of parameters for all loads; estimated values and their reasons in "
        "`data/engines/man_5l16_24.toml`, calibration in `docs/calibration.md`).",
        "",
        comparison_markdown(study),
        "",
    ]
    if study.steady:
        lines += [
            "## Steady points",
            "",
            "| case | speed [rpm] | brake power [kW] | IMEP [bar] | FMEP [bar] | "
            "BSFC [g/kWh] | p_max [bar] | charge air [bar] | surge margin [-] | cycles | "
            "step [degCA] | first-law residual [-] | step's energy error [-] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for name, r in study.steady.items():
            b = r.balances
            lines.append(
                f"| {name} | {r.speed_rpm:.2f} | {r['brake_power_kW']:.1f} | {r['imep_bar']:.2f} | "
                f"{r['fmep_bar']:.3f} | {r['bsfc_g_kWh']:.1f} | {r['p_max_bar']:.1f} | "
                f"{r['charge_air_pressure_bar']:.2f} | {r['surge_margin']:.3f} | {r.cycles_to_converge} | "
                f"{r.step_deg:g} | {b['energy_residual']:+.1e} | {b['energy_step_correction']:.1e} |"
            )
        lines += [
            "",
            "The first-law residual is the cycle's fuel energy minus work, wall heat, net exhaust "
            "enthalpy and the change of stored energy, over the fuel energy; the step's energy "
            "error is the energy the cylinders' conservative step had to correct (the default "
            "step is halved above `engine_model.STEP_ENERGY_TOL`; docs/design.md).",
        ]
        lines += [
            "",
            "## Gas exchange and combustion",
            "",
            "pmep in Heywood's sign (> 0 = pumping loss; imep = gross imep - pmep), split into "
            "what the receivers alone would give and what the exhaust and intake strokes cost "
            "through the valves; the delivery ratio is the air through the inlet valves over the "
            "swept volume at inlet-receiver density (docs/calibration.md).",
            "",
            _er.points_markdown(study.steady, _er.GAS_EXCHANGE_ROWS),
        ]
        lines += [
            "",
            "## FMEP against the correlations (thesis fig. 64)",
            "",
            _er.points_markdown(
                {case: row for case, row in correlation_table(study).iterrows()},
                CORRELATION_ROWS,
            ),
            "",
        ]
    rated = next((r for r in study.steady.values() if abs(r.load - 1.0) < 1e-9), None)
    if rated is not None and rated.converged:
        from . import reference as _ref

        lines += [
            "## The rating against a published MAN engine",
            "",
            "The rated point beside the published planning data of a comparable MAN "
            "medium-speed engine, the MAN 32/40 (project guide 2016-02-18, table 49, ISO), at "
            "the same BMEP and banded with that guide's tolerances "
            "(`data/references/man_32_40.toml`, `enginelab.reference`; no such data of the "
            "L16/24 are public).",
            "",
            _ref.rated_point_markdown(rated),
            "",
        ]
    if study.metrics:
        lines += [
            "## Load steps",
            "",
            "| step | speed before [rpm] | min speed [rpm] | dynamic drop [%] | "
            "recovery to +-1 % [s] | settled | limiter cycles | min surge margin |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for n, m in study.metrics.items():
            lines.append(
                f"| {n} | {m.speed_before_rpm:.1f} | {m.min_speed_rpm:.1f} | {m.dynamic_speed_drop_pct:.2f} |"
                f" {m.recovery_time_s:.2f} | {m.settled} | {m.limiter_cycles} | {m.min_surge_margin:.3f} |"
            )
        lines += [
            "",
            "Class-rule limits (IACS UR M3.2, ISO 8528-5, MAN L16/24 project guide; "
            "`data/studies/load_acceptance.toml`): dynamic speed drop <= "
            f"{100 * LIMITS['speed_drop_max']:g} %, back within +-{100 * LIMITS['recovery_band']:g} % "
            f"in <= {LIMITS['recovery_time_max_s']:g} s, for standard steps of about "
            f"{100 * LIMITS['standard_step']:.0f} % of full load; the 50->100 % step is larger than "
            "that and is reported, not tuned for.",
            "",
        ]
    lines.append(f"Wall time of this study: {study.wall_time_s:.1f} s.")
    return "\n".join(lines) + "\n"
