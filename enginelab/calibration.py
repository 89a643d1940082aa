"""Friction calibration for users with measurements: fit, identifiability, leave-one-out.

``calibrate_friction(engine, data, parameters=[...])`` fits engine-file parameters of the
Rezeka–Henein friction model to measured FMEP points and reports what the data determine:

* the fitted values, and any that ended on a bound (a fit on a bound is not a result);
* the sensitivity matrix J_ij = d ln FMEP_i / d ln x_j at the fit, its singular values and
  the parameter combinations they belong to (a singular value near 0 is a combination the
  data cannot see: ``rings.fitting_factor`` K and ``rings.radial_thickness_mm`` t enter the
  model only as K t^3, so their columns are proportional, 1 : 3);
* the correlation matrix of the fitted parameters from (J^T J)^-1;
* the leave-one-out prediction error: each point refitted without itself and predicted.

Data (:func:`read_friction_data`): a table with one row per operating point, columns
``speed_rpm``, ``load`` (fraction of the rated power) and ``fmep_bar`` (from a Willans line,
a motoring test, or brake torque with indicated traces), and optionally ``trace``: the path
of a measured cylinder-pressure trace (any format :func:`enginelab.read_trace` reads; its
``pressure`` column, or ``absolute=``, says absolute or gauge where the trace's header does
not) that then replaces the engine model's trace at that point.
Points without a trace are simulated with :func:`enginelab.simulate_steady` (the engine
file needs the thermodynamic tables); because friction moves the fuel and so the
pressures, the fit is then repeated on re-simulated traces until the values settle.

:meth:`CalibrationResult.write` writes a new engine file (the fitted values with a
``CALIBRATED`` note); it refuses to overwrite the engine file it started from.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import friction as _fr
from . import units
from .engine import Engine
from .errors import EngineDataError, InputError

#: Default bounds of parameters that have no ``range`` in the engine file.
DEFAULT_BOUNDS = {"friction.scale": (0.2, 5.0)}
#: A fitted value within this fraction of its bound interval counts as "on the bound".
BOUND_TOL = 1e-3


# ============================================================================ data
@dataclass
class FrictionPoint:
    """One measured operating point; ``theta_deg``/``p_gauge`` set once the trace is known."""

    speed_rpm: float
    load: float
    fmep: float  # [Pa]
    name: str = ""
    trace: str | None = None
    theta_deg: np.ndarray | None = None
    p_gauge: np.ndarray | None = None  # (n_cyl, n_theta) [Pa]
    simulated: bool = False
    # the trace's pressures: absolute (True), gauge (False), or None: its header says
    absolute: bool | None = None


def read_friction_data(data, *, absolute=None) -> list[FrictionPoint]:
    """Measured FMEP points from a CSV path, a DataFrame or a list of dicts.

    Columns ``speed_rpm`` [rpm], ``load`` [-] (fraction of the rated power), ``fmep_bar``
    [bar], optional ``name``, ``trace`` (path of a pressure trace, relative to the CSV) and
    ``pressure`` (``absolute`` or ``gauge``: how that trace's pressures are referenced, where
    its header does not say). A file is a CSV in any dialect
    :func:`enginelab.traces.read_table` reads (``;`` and the decimal comma of a spreadsheet's
    export) or an .xlsx workbook. ``absolute`` (True / False = gauge) is the reference of every
    trace whose row has no ``pressure``.
    """
    base = Path(".")
    if isinstance(data, str | Path):
        path = Path(data)
        if not path.exists():
            raise InputError(
                f"{path}: no such friction-data file; give a CSV or .xlsx with speed_rpm, load, fmep_bar"
            )
        base = path.parent
        from .traces import read_table

        df = read_table(path)  # ';' and the decimal comma of a spreadsheet's CSV, or .xlsx
    elif isinstance(data, pd.DataFrame):
        df = data
    elif isinstance(data, list | tuple):
        if data and isinstance(data[0], FrictionPoint):
            return list(data)
        df = pd.DataFrame(list(data))
    else:
        raise InputError(
            f"friction data must be a CSV path, a DataFrame or a list of dicts, got {type(data).__name__}"
        )
    df = df.rename(columns=lambda c: str(c).strip())
    missing = [c for c in ("speed_rpm", "load", "fmep_bar") if c not in df.columns]
    if missing:
        raise InputError(
            f"friction data lacks column(s) {missing}; give speed_rpm, load (fraction), fmep_bar"
        )
    if len(df) == 0:
        raise InputError(
            "friction data has no rows; give at least one (speed_rpm, load, fmep_bar) point"
        )
    pts = []
    for i, row in df.iterrows():
        vals = {}
        for c in ("speed_rpm", "load", "fmep_bar"):
            try:
                v = float(row[c])
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v) or v <= 0:
                raise InputError(
                    f"friction data row {i + 1}: {c} = {row[c]!r} must be a number > 0"
                )
            vals[c] = v
        if vals["load"] > 1.5:
            raise InputError(
                f"friction data row {i + 1}: load = {vals['load']:g}; give it as a fraction of the rated power (0-1.1)"
            )
        tr = row.get("trace") if "trace" in df.columns else None
        tr = (
            None
            if tr is None or (isinstance(tr, float) and math.isnan(tr)) or str(tr).strip() == ""
            else str(base / str(tr))
        )
        name = (
            str(row["name"])
            if "name" in df.columns
            else f"{vals['load']:.0%} {vals['speed_rpm']:g} rpm"
        )
        ref = absolute
        word = row.get("pressure") if "pressure" in df.columns else None
        if word is not None and not (isinstance(word, float) and math.isnan(word)):
            word = str(word).strip().lower()
            if word not in ("absolute", "gauge", ""):
                raise InputError(
                    f"friction data row {i + 1}: pressure = {row['pressure']!r}; write absolute "
                    "or gauge (how the row's trace is referenced), or leave it empty"
                )
            ref = {"absolute": True, "gauge": False}.get(word, absolute)
        pts.append(
            FrictionPoint(
                vals["speed_rpm"],
                vals["load"],
                vals["fmep_bar"] * units.BAR,
                name,
                tr,
                absolute=ref,
            )
        )
    return pts


def thesis_points() -> list[FrictionPoint]:
    """The thesis' three steady FMEPs (2.0 / 2.34 / 2.7 bar at 50 / 75 / 100 %, NTUA 2007 section 7.1)."""
    from .engine_model import operating_line_speed
    from .studies import steady_cases, thesis_targets

    fmep = thesis_targets()["fmep_bar"]
    return [
        FrictionPoint(
            operating_line_speed(c["load_fraction"]),
            c["load_fraction"],
            fmep[c["name"]] * units.BAR,
            c["name"],
        )
        for c in steady_cases()
    ]


def attach_traces(engine, points, *, simulate=True) -> list[FrictionPoint]:
    """Give every point its cylinder pressures (measured trace, or the engine model's).

    Points with ``trace`` are read with :func:`enginelab.read_trace` (expanded to all
    cylinders by the firing order); the others, if ``simulate``, are run with
    :func:`enginelab.simulate_steady` at their load and speed (highest load first, each
    starting from the previous result). Returns the same list.
    """
    eng = Engine.load(engine)
    todo = []
    for pt in points:
        if pt.trace is not None:
            from .traces import pressure_columns, read_trace

            tr = read_trace(pt.trace, engine=eng, absolute=pt.absolute)
            cols = pressure_columns(tr, "gauge")
            th = (
                tr["theta_deg"].to_numpy()
                if "theta_deg" in tr.columns
                else tr.index.to_numpy(dtype=float)
            )
            pt.theta_deg = np.ascontiguousarray(th, dtype=float)
            pt.p_gauge = np.ascontiguousarray(
                np.vstack([tr[c].to_numpy(dtype=float) for c in cols])
            )
            pt.simulated = False
        elif pt.p_gauge is not None and not pt.simulated:
            continue  # a trace given directly (arrays)
        elif simulate:
            todo.append(pt)
        elif pt.p_gauge is None:
            raise InputError(
                f"friction point {pt.name}: no pressure trace; give a 'trace' column or let it be simulated"
            )
    if todo:
        from .engine_model import simulate_steady

        try:
            eng.require_model()
        except EngineDataError as exc:
            raise EngineDataError(
                f"friction point {todo[0].name} has no trace, so the engine model would simulate "
                f"it: {exc}; or give every point a 'trace' column (a measured pressure trace)"
            ) from None

        prev = None
        for pt in sorted(todo, key=lambda p: -p.load):
            prev = simulate_steady(eng, load=pt.load, speed_rpm=pt.speed_rpm, start=prev)
            pt.theta_deg, pt.p_gauge = steady_trace(eng, prev)
            pt.simulated = True
    return points


def steady_trace(engine, result):
    """(theta_deg, p_gauge (n_cyl, n)) of one cycle of a :class:`SteadyResult` [deg, Pa]."""
    c = result.crank.iloc[:-1]
    z = engine.engine.cylinders
    th = np.ascontiguousarray(c["theta_deg"].to_numpy(dtype=float))
    p = np.vstack([c[f"cyl{k}_p_bar"].to_numpy(dtype=float) for k in range(1, z + 1)])
    return th, np.ascontiguousarray(p * units.BAR - engine.crankshaft.crankcase_pressure)


def points_from_steady(engine, steady: dict) -> list[FrictionPoint]:
    """The thesis points with the traces of already-run steady results (``{name: SteadyResult}``)."""
    eng = Engine.load(engine)
    pts = []
    for p in thesis_points():
        if p.name in steady:
            p.theta_deg, p.p_gauge = steady_trace(eng, steady[p.name])
            p.simulated = True
            pts.append(p)
    return pts


def point_fmep(engine, pt: FrictionPoint, components=False):
    """Model FMEP of one point on its attached trace [Pa] (a Series per component if ``components``)."""
    df = _fr.engine_friction(pt.theta_deg, pt.p_gauge, engine, pt.speed_rpm)
    b = _fr.fmep_breakdown(df, engine.geometry.total_swept_volume)
    return b["fmep_Pa"] if components else float(b.loc["total", "fmep_Pa"])


# ============================================================================ parameters
def _file_node(engine, key):
    node = engine.raw
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _file_value(engine, key):
    node = _file_node(engine, key)
    return node.get("value") if isinstance(node, dict) else node


def _file_range(engine, key):
    node = _file_node(engine, key)
    if isinstance(node, dict) and isinstance(node.get("range"), list) and len(node["range"]) == 2:
        lo, hi = node["range"]
        return float(lo), float(hi)
    return None


def parameter_start(engine, key) -> float:
    """Current file-unit value of a dotted engine-file key (``friction.scale`` defaults to 1)."""
    v = _file_value(engine, key)
    if v is None:
        if key == "friction.scale":
            return 1.0
        raise InputError(
            f"calibrate_friction: parameter {key!r} is not in {engine.source}; "
            "give a 'section.key' of the engine file (e.g. 'friction.scale', 'rings.fitting_factor')"
        )
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InputError(f"calibrate_friction: parameter {key!r} = {v!r} is not a number")
    return float(v)


def parameter_bounds(engine, key, bounds=None):
    """(lo, hi) in file units: ``bounds[key]``, else the file's ``range``, else :data:`DEFAULT_BOUNDS`."""
    if bounds and key in bounds:
        lo, hi = bounds[key]
    else:
        r = _file_range(engine, key) or DEFAULT_BOUNDS.get(key)
        if r is None:
            raise InputError(
                f"calibrate_friction: no bounds for {key!r}; pass bounds={{{key!r}: (lo, hi)}} "
                "or give the key a range = [lo, hi] in the engine file"
            )
        lo, hi = r
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise InputError(
            f"calibrate_friction: bounds of {key!r} must be 0 < lo < hi, got ({lo}, {hi})"
        )
    return lo, hi


# ============================================================================ result
@dataclass
class CalibrationResult:
    """What :func:`calibrate_friction` returns."""

    engine: Engine  # the calibrated engine (in memory)
    start_engine: Engine
    parameters: list
    start: dict
    values: dict
    bounds: dict
    on_bound: list
    points: pd.DataFrame  # per point: measured, model, error (fit)
    sensitivity: pd.DataFrame  # d ln FMEP_i / d ln x_j at the fit
    singular_values: np.ndarray
    combinations: pd.DataFrame  # right singular vectors (rows: parameters)
    correlation: pd.DataFrame
    loo: pd.DataFrame  # per point: measured, predicted without it, error
    iterations: int = 1
    notes: list = field(default_factory=list)

    @property
    def identifiable(self) -> int:
        """Number of parameter combinations the data determine (singular values > 1e-6 of the largest)."""
        s = self.singular_values
        return int(np.sum(s > 1e-6 * s.max())) if s.size else 0

    def summary(self) -> str:
        """A plain-text report (what the CLI prints)."""
        lines = ["fitted parameters:"]
        for k in self.parameters:
            lo, hi = self.bounds[k]
            flag = "  ON A BOUND" if k in self.on_bound else ""
            lines.append(
                f"  {k} = {self.values[k]:.6g}  (start {self.start[k]:.6g}, bounds {lo:g}..{hi:g}){flag}"
            )
        lines.append(
            "points: measured / model FMEP [bar], error (fit = used in the fit, PREDICTED = not)"
        )
        for _, r in self.points.iterrows():
            tag = "fit" if r["used_in_fit"] else "PREDICTED"
            lines.append(
                f"  {r['name']}: {r['measured_bar']:.3f} / {r['model_bar']:.3f}  {r['error']:+.2%}  {tag}"
            )
        if len(self.loo):
            lines.append("leave-one-out: measured / predicted without the point [bar], error")
            for _, r in self.loo.iterrows():
                lines.append(
                    f"  {r['name']}: {r['measured_bar']:.3f} / {r['predicted_bar']:.3f}  {r['error']:+.2%}"
                )
        lines.append(
            f"identifiable combinations: {self.identifiable} of {len(self.parameters)} "
            f"(singular values of d lnFMEP / d ln x: {', '.join(f'{s:.3g}' for s in self.singular_values)})"
        )
        if len(self.parameters) > 1:
            lines.append("correlation matrix of the fitted parameters:")
            lines.append(self.correlation.round(3).to_string())
        lines.extend(self.notes)
        return "\n".join(lines)

    def write(self, path, *, note=None) -> Path:
        """Write the calibrated engine as a new TOML file (the start file's text with the fitted lines replaced)."""
        out = Path(path)
        src = Path(self.start_engine.source)
        _check_output(out, src)
        text = src.read_text() if src.exists() else None
        if text is None:
            raise InputError(
                f"{self.start_engine.source}: the start engine has no file to copy; load it from a TOML file"
            )
        for k in self.parameters:
            lo, hi = self.bounds[k]
            msg = note or (
                f"CALIBRATED (enginelab.calibrate_friction): fitted to {len(self.points)} FMEP point(s), "
                f"bounds {lo:g}..{hi:g}, start {self.start[k]:.6g}"
            )
            text = _set_toml_value(text, k, self.values[k], msg)
        out.write_text(text)
        return out


def _check_output(out: Path, src: Path):
    from ._paths import ENGINES_DIR

    if src.exists() and out.resolve() == src.resolve():
        raise InputError(
            f"{out}: refusing to overwrite the engine file the calibration started from; give another -o path"
        )
    if out.resolve().parent == ENGINES_DIR.resolve():
        raise InputError(
            f"{out}: refusing to write into the bundled engines ({ENGINES_DIR}); give another -o path"
        )


def _fmt_toml(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(round(v, 6)) if abs(v) >= 1e-3 else f"{v:.6g}"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_toml(x) for x in v) + "]"
    return str(v)


def _set_toml_value(text: str, key: str, value: float, note: str) -> str:
    """Replace (or add) ``key`` of its [section] in TOML text with an inline table carrying ``note``."""
    import tomllib

    *secs, name = key.split(".")
    section = ".".join(secs)
    lines = text.split("\n")
    start = None
    for i, ln in enumerate(lines):
        if re.match(rf"^\[{re.escape(section)}\]\s*(#.*)?$", ln.strip()):
            start = i
            break
    if start is None:
        lines += [
            "",
            f"[{section}]",
            f"{name} = {{ value = {_fmt_toml(value)}, note = {_fmt_toml(note)} }}",
        ]
        return "\n".join(lines)
    end = len(lines)
    for j in range(start + 1, len(lines)):
        if lines[j].strip().startswith("["):
            end = j
            break
    for j in range(start + 1, end):
        if re.match(rf"^{re.escape(name)}\s*=", lines[j]):
            old = tomllib.loads(lines[j])[name]
            entry = dict(old) if isinstance(old, dict) else {}
            entry["value"] = value
            entry["note"] = note
            entry.setdefault("source", "calibration")
            body = ", ".join(f"{k} = {_fmt_toml(v)}" for k, v in entry.items())
            lines[j] = f"{name} = {{ {body} }}"
            return "\n".join(lines)
    ins = end
    while ins > start + 1 and lines[ins - 1].strip() == "":
        ins -= 1
    lines.insert(
        ins,
        f'{name} = {{ value = {_fmt_toml(value)}, note = {_fmt_toml(note)}, source = "calibration" }}',
    )
    return "\n".join(lines)


# ============================================================================ fit
def _model_vector(engine, points, keys, x):
    e = engine.replace(dict(zip(keys, x))) if keys else engine
    return np.array([point_fmep(e, p) for p in points])


def _fit(engine, points, keys, x0, lo, hi):
    from scipy.optimize import least_squares

    meas = np.array([p.fmep for p in points])
    z0 = np.log(x0)

    def res(z):
        return _model_vector(engine, points, keys, np.exp(z)) / meas - 1.0

    sol = least_squares(
        res, z0, bounds=(np.log(lo), np.log(hi)), x_scale=1.0, xtol=1e-10, ftol=1e-12, gtol=1e-12
    )
    return np.exp(sol.x)


def _sensitivity(engine, points, keys, x, h=1e-4):
    """d ln FMEP_i / d ln x_j by central differences in ln x."""
    J = np.empty((len(points), len(keys)))
    for j in range(len(keys)):
        up, dn = x.copy(), x.copy()
        up[j] *= math.exp(h)
        dn[j] *= math.exp(-h)
        J[:, j] = (
            np.log(_model_vector(engine, points, keys, up))
            - np.log(_model_vector(engine, points, keys, dn))
        ) / (2 * h)
    return J


def calibrate_friction(
    engine,
    data=None,
    parameters=("friction.scale",),
    bounds=None,
    *,
    fit_on=None,
    max_iterations=6,
    tol=1e-3,
    leave_one_out=True,
    absolute=None,
) -> CalibrationResult:
    """Fit friction parameters of an engine file to measured FMEP points.

    Parameters
    ----------
    engine : Engine or str
        Start engine (bundled name or TOML path); never modified.
    data : str, DataFrame, list, optional
        FMEP points (:func:`read_friction_data`); default the thesis' three
        (:func:`thesis_points`).
    parameters : sequence of str
        Dotted engine-file keys in file units, e.g. ``"friction.scale"``,
        ``"rings.fitting_factor"``, ``"valve_train.spring_load_N"``,
        ``"friction.coefficients.ring_mixed.c_opt"``.
    bounds : dict, optional
        ``{key: (lo, hi)}`` in file units (> 0); default the file's ``range`` of the key.
    fit_on : sequence of str, optional
        Names of the points the fit uses; the others are only predicted (the ``points``
        table says which). Default: all.
    max_iterations : int
        Fit / re-simulate rounds when some traces come from the engine model.
    tol : float
        Relative change of every value between rounds that ends them.
    leave_one_out : bool
        Also refit without each fitted point and predict it (needs at least
        len(parameters) + 1 fitted points).
    absolute : bool, optional
        The measured traces' pressures are absolute (True) or gauge (False), where neither
        the trace's header nor the row's ``pressure`` column says (:func:`read_friction_data`).

    Returns
    -------
    CalibrationResult
    """
    eng0 = Engine.load(engine)
    keys = list(parameters)
    if not keys:
        raise InputError(
            "calibrate_friction: give at least one parameter, e.g. parameters=['friction.scale']"
        )
    if len(set(keys)) != len(keys):
        raise InputError(f"calibrate_friction: parameters {keys} name one twice")
    points = thesis_points() if data is None else read_friction_data(data, absolute=absolute)
    x0 = np.array([parameter_start(eng0, k) for k in keys])
    bd = {k: parameter_bounds(eng0, k, bounds) for k in keys}
    lo = np.array([bd[k][0] for k in keys])
    hi = np.array([bd[k][1] for k in keys])
    if np.any(x0 < lo) or np.any(x0 > hi):
        bad = [k for k, v, a, b in zip(keys, x0, lo, hi) if not a <= v <= b]
        raise InputError(
            f"calibrate_friction: start value of {bad} lies outside its bounds; widen the bounds or fix the file"
        )
    names_all = [p.name for p in points]
    if fit_on is not None:
        unknown = [n for n in fit_on if n not in names_all]
        if unknown:
            raise InputError(
                f"calibrate_friction: fit_on names {unknown} are not among the points {names_all}"
            )
    fitp = [p for p in points if fit_on is None or p.name in fit_on]
    if len(fitp) < len(keys):
        raise InputError(
            f"calibrate_friction: {len(fitp)} point(s) cannot determine {len(keys)} parameters; "
            "give fewer parameters or more points"
        )
    x = x0.copy()
    cur = eng0
    attach_traces(cur, points)
    sim = any(p.simulated for p in points)
    it = 0
    for it in range(1, max_iterations + 1):
        x_new = _fit(eng0, fitp, keys, np.clip(x, lo, hi), lo, hi)
        change = np.max(np.abs(x_new / x - 1.0))
        x = x_new
        cur = eng0.replace(dict(zip(keys, x)))
        if not sim or (it > 1 and change < tol):
            break
        attach_traces(cur, [p for p in points if p.simulated])
    notes = []
    if sim and it == max_iterations:
        notes.append(
            f"note: re-simulation stopped after {max_iterations} rounds (last change {change:.2e})"
        )
    meas = np.array([p.fmep for p in points])
    model = _model_vector(eng0, points, keys, x)
    names = [p.name for p in points]
    pts = pd.DataFrame(
        {
            "name": names,
            "speed_rpm": [p.speed_rpm for p in points],
            "load": [p.load for p in points],
            "measured_bar": meas / units.BAR,
            "model_bar": model / units.BAR,
            "error": model / meas - 1.0,
            "used_in_fit": [p in fitp for p in points],
        }
    )
    width = np.log(hi) - np.log(lo)
    on_bound = [
        k
        for k, v, a, b, w in zip(keys, x, lo, hi, width)
        if min(math.log(v / a), math.log(b / v)) < BOUND_TOL * w
    ]
    J = _sensitivity(eng0, fitp, keys, x)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    comb = pd.DataFrame(Vt.T, index=keys, columns=[f"s={v:.3g}" for v in s])
    JtJ = J.T @ J
    try:
        cov = np.linalg.inv(JtJ) if s.min() > 1e-6 * s.max() else np.linalg.pinv(JtJ)
        d = np.sqrt(np.abs(np.diag(cov)))
        corr = cov / np.outer(d, d)
    except np.linalg.LinAlgError:
        corr = np.full((len(keys), len(keys)), np.nan)
    corr = pd.DataFrame(corr, index=keys, columns=keys)
    loo_rows = []
    if leave_one_out and len(fitp) - 1 >= len(keys):
        for i, p in enumerate(fitp):
            rest = [q for j, q in enumerate(fitp) if j != i]
            xi = _fit(eng0, rest, keys, x, lo, hi)
            pred = point_fmep(eng0.replace(dict(zip(keys, xi))), p)
            loo_rows.append(
                {
                    "name": p.name,
                    "measured_bar": p.fmep / units.BAR,
                    "predicted_bar": pred / units.BAR,
                    "error": pred / p.fmep - 1.0,
                    **{k: v for k, v in zip(keys, xi)},
                }
            )
    elif leave_one_out:
        notes.append("note: leave-one-out needs more points than parameters + 1; not computed")
    return CalibrationResult(
        engine=cur,
        start_engine=eng0,
        parameters=keys,
        start=dict(zip(keys, x0.tolist())),
        values=dict(zip(keys, x.tolist())),
        bounds=bd,
        on_bound=on_bound,
        points=pts,
        sensitivity=pd.DataFrame(J, index=[p.name for p in fitp], columns=keys),
        singular_values=s,
        combinations=comb,
        correlation=corr,
        loo=pd.DataFrame(loo_rows),
        iterations=it,
        notes=notes,
    )


def identifiability(engine, data=None, parameters=(), *, simulate=True) -> dict:
    """What a set of FMEP points can determine among ``parameters`` (no fit).

    Returns ``{"sensitivity": DataFrame d lnFMEP_i / d ln x_j, "singular_values": array,
    "combinations": DataFrame (right singular vectors, one column per singular value),
    "rank": int}``; the rank counts singular values above 1e-6 of the largest and can be at
    most the number of points.
    """
    eng = Engine.load(engine)
    keys = list(parameters)
    points = thesis_points() if data is None else read_friction_data(data)
    attach_traces(eng, points, simulate=simulate)
    x = np.array([parameter_start(eng, k) for k in keys])
    zero = [k for k, v in zip(keys, x) if v <= 0]
    if zero:
        raise InputError(f"identifiability: {zero} are 0; log-sensitivities need values > 0")
    J = _sensitivity(eng, points, keys, x)
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    return {
        "sensitivity": pd.DataFrame(J, index=[p.name for p in points], columns=keys),
        "singular_values": s,
        "combinations": pd.DataFrame(Vt.T, index=keys, columns=[f"s={v:.3g}" for v in s]),
        "rank": int(np.sum(s > 1e-6 * s.max())) if s.size else 0,
        "points": points,
    }


# ============================================================================ command line
def build_cli(p):
    """Arguments of ``enginelab calibrate DATA --engine E -o NEW.toml`` (registered in cli.py)."""
    p.add_argument(
        "data",
        help="CSV or .xlsx of measured points: speed_rpm, load (fraction), fmep_bar[, name, trace, "
        "pressure (absolute|gauge: the trace's)]; ',' ';' or tab, decimal point or comma",
    )
    p.add_argument(
        "--engine", default="man-5l16-24", help="start engine: bundled name or TOML path"
    )
    p.add_argument(
        "-o", "--output", required=True, help="new engine file to write (never the start file)"
    )
    p.add_argument(
        "--parameter",
        action="append",
        dest="parameters",
        help="engine-file key to fit, e.g. friction.scale (repeat for more; default friction.scale)",
    )
    p.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="bounds of a parameter in file units (default: the key's range in the file)",
    )
    p.add_argument(
        "--fit-on", action="append", help="name of a point to fit on (others are predicted)"
    )
    ref = p.add_mutually_exclusive_group()
    ref.add_argument(
        "--absolute",
        action="store_true",
        help="the traces' pressures are absolute (where neither a header nor a 'pressure' column says)",
    )
    ref.add_argument("--gauge", action="store_true", help="the traces' pressures are gauge")

    def run(args):
        bounds = {}
        for b in args.bounds:
            try:
                k, rng = b.split("=")
                lo, hi = (float(v) for v in rng.split(":"))
            except ValueError:
                raise InputError(
                    f"--bounds {b!r}: write KEY=LO:HI, e.g. friction.scale=0.5:2"
                ) from None
            bounds[k] = (lo, hi)
        _check_output(Path(args.output), Path(Engine.load(args.engine).source))
        res = calibrate_friction(
            args.engine,
            args.data,
            parameters=args.parameters or ["friction.scale"],
            bounds=bounds or None,
            fit_on=args.fit_on,
            absolute=True if args.absolute else (False if args.gauge else None),
        )
        out = res.write(args.output)
        print(res.summary())
        print(f"wrote {out}")
        return 0

    return run
