"""Sweeps of steady operating points: serial, on local processes, or on a Dask cluster.

:func:`sweep` runs :func:`enginelab.engine_model.simulate_steady` over a table of cases
(loads, speeds and engine-file overrides) and returns one tidy row per case: the case's
columns, the steady summary quantities, and how the point ended (``status``, ``cause``,
``cycles``). A point that does not converge is never dropped: it is kept with the physical
reason the driver could not meet the load (:func:`classify`).

The cases are run in *chains*: points of one engine, sorted by speed and load, run one
after the other, each starting from its neighbour's converged state (a warm start). The
chains are cut the same way whatever the executor, so ``serial``, ``processes`` and
``dask`` give the same numbers to the last bit. Within a chain at one speed, a load above
one that the fuel limit refused is refused too, without a run: more power at the same
speed needs more fuel per cycle (the refusal names the load that showed the limit).

Why Dask for the distributed path, and how the numba cache reaches the workers, is in
docs/design.md ("Sweeps and engine maps on Dask").
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import warnings

import numpy as np
import pandas as pd

from .engine import Engine
from .errors import BeyondFuelLimitError, InputError, SimulationError

EXECUTORS = ("serial", "processes", "dask")

#: Column names of a cases table that are not engine-file overrides.
CASE_COLUMNS = ("load", "speed_rpm")

#: How a point ended (``status`` column).
CONVERGED = "converged"
REFUSED = "refused"  # the engine cannot run there; ``cause`` says why
FAILED = "failed"  # the integration left the physical range; ``cause`` has the message

#: The start of a ``cause`` of a point held by a fuel limit (the engine cannot deliver the
#: load there; more cycles or a smaller step would not change that).
FUEL_LIMIT_CAUSES = ("fuel-rack", "charge-air")
#: A fuel per cycle within this fraction of a fuel limit counts as held by that limit [-].
_AT_LIMIT = 1e-3
#: Relative shortfall of brake power below the load that counts as "not delivered" [-]: the
#: steady driver's default tolerance (a point at 825 rpm held at the rack 0.04 % short of its
#: load once passed as not short, and was called "no periodic state")
_SHORT = 1e-4


# ============================================================================ classification
def _fuel_limits(engine: Engine, step_deg, charge_air_pressure_bar):
    """Fuel per cylinder per cycle [kg] allowed by the rack, and by the rack and the charge-air
    limiter together at this boost: the steady driver's own rule
    (:func:`enginelab.governor.fuel_limit_kernel` on the engine model's packed governor
    parameters), read here rather than computed a second time.
    """
    from . import engine_model as em
    from .governor import GOV, fuel_limit_kernel
    from .units import BAR

    step = em.DEFAULT_STEP_DEG if step_deg is None else float(step_deg)
    gp = em._model(engine, step).gov_p
    return gp[GOV.mf_max], fuel_limit_kernel(charge_air_pressure_bar * BAR, gp)


def classify(result, target_kW, step_deg=None):
    """Status and cause of a steady result: converged, or refused with its physical cause.

    Parameters
    ----------
    result : SteadyResult
    target_kW : float
        The brake power the point was asked for [kW].
    step_deg : float, optional
        The crank-angle step the point was run with [deg].

    Returns
    -------
    (status, cause) : (str, str)
        ``("converged", "")``, or ``("refused", cause)`` where the cause is one of: the
        fuel-rack limit (the fuel per cycle sits at the rack and the brake power is short of
        the load), the charge-air (smoke) limiter (the fuel is held by the boost pressure),
        surge (the cycle-mean operating point of the compressor lies left of its surge
        line, or the compressor crosses the surge line within every cycle so that the cycle
        does not repeat), no periodic state (the cycle alternates from cycle to cycle at
        fixed fuel, with no trend), or the turbocharger (its speed still drifts).
    """
    c = result.cycle
    last = c.iloc[-6:]
    fuel = float(last["fuel_per_cycle_mg"].iloc[-1]) * 1e-6
    p_b = float(last["brake_power_kW"].iloc[-1])
    short = p_b < target_kW * (1.0 - _SHORT)
    rack, smoke = _fuel_limits(
        result.engine, step_deg, float(last["charge_air_pressure_bar"].iloc[-1])
    )
    if short and fuel >= rack * (1.0 - _AT_LIMIT):
        return REFUSED, (
            f"fuel-rack limit: the rack ({rack * 1e6:.0f} mg per cylinder per cycle) holds the "
            f"brake power at {p_b:.0f} kW, short of {target_kW:.0f} kW at this speed"
        )
    if short and fuel >= smoke * (1.0 - _AT_LIMIT):
        return REFUSED, (
            f"charge-air (smoke) limiter: the boost of {last['charge_air_pressure_bar'].iloc[-1]:.2f} "
            f"bar allows {smoke * 1e6:.0f} mg per cylinder per cycle, which holds the brake power at "
            f"{p_b:.0f} kW, short of {target_kW:.0f} kW at this speed"
        )
    sm = float(result.summary.loc["surge_margin", "value"])
    if sm < 0:
        return REFUSED, (
            f"surge: the compressor's cycle-mean operating point is left of the surge line "
            f"(margin {sm:+.3f})"
        )
    if result.converged:
        return CONVERGED, ""
    sm_min = float(last["surge_margin_min"].max())
    if sm_min < 0:
        return REFUSED, (
            "surge: the compressor crosses its surge line within every cycle "
            f"(lowest margin in each of the last cycles <= {sm_min:+.2f}), so the cycle does not "
            f"repeat to the tolerance (TC speed varies by "
            f"{np.ptp(last['tc_speed_rpm']):.1f} rpm from cycle to cycle)"
        )
    tc = last["tc_speed_rpm"].to_numpy()
    pb = last["brake_power_kW"].to_numpy()
    drift = abs(tc[-3:].mean() - tc[:3].mean())
    if drift < 0.5 * np.ptp(tc):
        return REFUSED, (
            "no periodic state: the cycle does not repeat, it alternates from cycle to cycle "
            f"(brake power within {100 * np.ptp(pb) / pb.mean():.2f} %, TC speed within "
            f"{np.ptp(tc):.1f} rpm over the last {len(last)} cycles) with no trend"
        )
    return REFUSED, (
        "turbocharger: the TC speed still drifts at the cycle limit "
        f"({(tc[-1] - tc[0]) / (len(tc) - 1):+.1f} rpm per cycle over the last {len(tc)} cycles)"
    )


# ============================================================================ one chain
_ENGINES: dict = {}


def _engine_token(eng) -> str:
    """A key of the engine's content (file data and source), the same in every process.

    (It was the id of the base engine and the override group's number: a later sweep of the same
    engine object with other overrides reused the earlier group's cached engine.)
    """
    text = json.dumps([str(eng.source), eng.raw], sort_keys=True, default=repr)
    return hashlib.sha1(text.encode()).hexdigest()


def _engine(payload):
    """The engine of a task, rebuilt once per worker process (keyed by its token)."""
    token, raw, source = payload
    eng = _ENGINES.get(token)
    if eng is None:
        eng = Engine(raw, source=source)
        _ENGINES.clear()
        _ENGINES[token] = eng
    return eng


#: A warm start helps only from a near neighbour. Measured at 1000 rpm, loads 0.4-0.8: from
#: 0.05 away it saves 9-10 of 65-76 cycles, from 0.1 away 1-2, and from 0.25 away (50 -> 75 %
#: on the operating line) it costs 8 (70 against 62 cold): the load-scaled cold start is closer.
WARM_START_MAX_LOAD_STEP = 0.1
WARM_START_MAX_SPEED_STEP = 0.05  # relative [-]


def _near(prev, load, speed):
    return (
        prev is not None
        and abs(prev.load - load) <= WARM_START_MAX_LOAD_STEP + 1e-12
        and abs(prev.speed_rpm - speed) <= WARM_START_MAX_SPEED_STEP * speed
    )


def run_chain(payload, points, options):
    """Run a chain of steady points, each warm-started from the previous one if it converged near.

    Parameters
    ----------
    payload : tuple
        ``(token, raw, source)`` of the engine (its file values; see :meth:`Engine.replace`).
    points : list of (int, float, float)
        ``(row, load, speed_rpm)`` in run order.
    options : dict
        Keyword arguments of ``simulate_steady`` (``step_deg``, ``max_cycles``, ``tol``).

    Returns
    -------
    list of dict
        One record per point: ``row``, ``status``, ``cause``, ``cycles`` and the summary
        quantities (NaN for a point that did not run).
    """
    from .engine_model import simulate_steady

    eng = _engine(payload)
    out = []
    prev = None
    limited = None  # (speed, load, cause) of a fuel-limit refusal in this chain
    for row, load, speed in points:
        target = load * eng.engine.rated_power / 1e3
        rec = {"row": row, "status": "", "cause": "", "cycles": 0}
        if limited is not None and speed == limited[0] and load > limited[1]:
            rec["status"] = REFUSED
            rec["cause"] = (
                f"{limited[2].split(':')[0]}: above load {limited[1]:.3g}, which it already "
                f"limits at this speed"
            )
            out.append(rec)
            continue
        try:
            start = prev if _near(prev, load, speed) else None
            # warnings off: the row's status and cause say it; a point held by a fuel limit
            # ends as soon as its cycle repeats at the limit (the driver's own rule)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = simulate_steady(eng, load, speed, start=start, **options)
        except BeyondFuelLimitError as exc:  # the rack's upper bound, before any cycle
            rec.update(status=REFUSED, cause=f"fuel-rack limit: {exc}")
            out.append(rec)
            prev = None
            continue
        except InputError as exc:
            rec.update(status=REFUSED, cause=str(exc))
            out.append(rec)
            prev = None
            continue
        except SimulationError as exc:
            rec.update(status=FAILED, cause=str(exc))
            out.append(rec)
            prev = None
            continue
        status, cause = classify(res, target, options.get("step_deg"))
        rec.update(status=status, cause=cause, cycles=res.cycles_all_steps)
        rec.update(res.summary["value"].to_dict())
        # lowest surge margin within the last cycle (the summary has the cycle mean)
        rec["surge_margin_min"] = float(res.cycle["surge_margin_min"].iloc[-1])
        if status == REFUSED and cause.startswith(FUEL_LIMIT_CAUSES):
            limited = (speed, load, cause)
        out.append(rec)
        prev = res if status == CONVERGED else None
    return out


# ============================================================================ executors
def _warm_worker():
    from .warm import warm

    warm(quiet=True, clear=False)  # make warm / enginelab.warm cleared a stale cache
    return os.getpid()


def _default_executor(n_tasks):
    return "processes" if (os.cpu_count() or 1) > 1 and n_tasks > 1 else "serial"


def _run_serial(tasks, bar):
    out = []
    for t in tasks:
        out.extend(run_chain(*t))
        bar.update(len(t[1]))
    return out


def _run_processes(tasks, bar, workers):
    import multiprocessing as mp
    import threading
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # fork (POSIX) where it is safe: the workers inherit the compiled kernels of this process
    # if it has them. A process with other threads (a Jupyter kernel) spawns instead: a
    # forked copy of a lock another thread holds is never released. Spawned workers load
    # numba's on-disk cache once each (about 2 s).
    single = all(t.name in ("MainThread", "tqdm_monitor") for t in threading.enumerate())
    fork = single and "fork" in mp.get_all_start_methods()
    ctx = mp.get_context("fork" if fork else "spawn")
    workers = workers or min(os.cpu_count() or 1, len(tasks))
    out = []
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futs = {pool.submit(run_chain, *t): len(t[1]) for t in tasks}
        for f in as_completed(futs):
            out.extend(f.result())
            bar.update(futs[f])
    return out


def _run_dask(tasks, bar, workers, address):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:  # pragma: no cover - depends on the installation
        raise InputError(
            "executor='dask' needs dask.distributed: pip install 'enginelab[distributed]'"
        ) from None
    cluster = None
    if isinstance(address, Client):
        client, own = address, False
    elif address:
        client, own = Client(address), True
    else:
        cluster = LocalCluster(
            n_workers=workers or (os.cpu_count() or 1),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        client, own = Client(cluster), True
    try:
        client.run(_warm_worker)  # each worker loads (or builds) the numba cache once
        futs = [client.submit(run_chain, *t, pure=False) for t in tasks]
        sizes = {f.key: len(t[1]) for f, t in zip(futs, tasks)}
        out = []
        for f in as_completed(futs):
            out.extend(f.result())
            bar.update(sizes[f.key])
        return out
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


# ============================================================================ public
def _cases_frame(cases):
    if isinstance(cases, dict):
        cases = pd.DataFrame(cases)
    if not isinstance(cases, pd.DataFrame):
        raise InputError(
            "cases must be a pandas DataFrame (columns load, speed_rpm and engine-file keys "
            f"such as 'heat_transfer.multiplier'), got {type(cases).__name__}"
        )
    if "load" not in cases.columns:
        raise InputError(
            "cases needs a 'load' column (fraction of the rated power); "
            f"it has {list(cases.columns)}"
        )
    if len(cases) == 0:
        raise InputError("cases is empty: give at least one row")
    bad = [c for c in cases.columns if c not in CASE_COLUMNS and "." not in str(c)]
    if bad:
        raise InputError(
            f"cases column(s) {bad} are neither load/speed_rpm nor engine-file keys "
            "'section.key' (as in Engine.replace); rename or drop them"
        )
    return cases


def plan(engine, cases, chain_length=8):
    """The chains a sweep runs: ``(payload, points, key)`` per chain, the same for every executor.

    Rows are grouped by their engine overrides, sorted by speed then load, and cut into
    chains of at most ``chain_length`` points (``None``: one chain per speed).
    """
    from .engine_model import operating_line_speed

    engine = Engine.load(engine)
    over = [c for c in cases.columns if c not in CASE_COLUMNS]
    if "speed_rpm" in cases.columns:
        speeds = pd.to_numeric(cases["speed_rpm"], errors="coerce").to_numpy(float)
    else:
        speeds = np.full(len(cases), np.nan)
    loads = pd.to_numeric(cases["load"], errors="coerce").to_numpy(float)
    rows = []
    for i in range(len(cases)):
        L = loads[i]
        if not math.isfinite(L):
            raise InputError(
                f"cases row {cases.index[i]!r}: load {cases['load'].iloc[i]!r} is not a number"
            )
        n = speeds[i] if math.isfinite(speeds[i]) else operating_line_speed(L)
        key = tuple((c, cases[c].iloc[i]) for c in over)
        rows.append((key, float(n), float(L), i))
    groups: dict = {}
    for key, n, L, i in rows:
        groups.setdefault(key, []).append((n, L, i))
    chains = []
    for key, pts in groups.items():
        eng = engine.replace({c: _py(v) for c, v in key}) if key else engine
        payload = (_engine_token(eng), eng.raw, eng.source)
        pts.sort()
        if chain_length is None:
            by_speed: dict = {}
            for n, L, i in pts:
                by_speed.setdefault(n, []).append((i, L, n))
            chains.extend((payload, v, key) for v in by_speed.values())
        else:
            for j in range(0, len(pts), chain_length):
                chains.append((payload, [(i, L, n) for n, L, i in pts[j : j + chain_length]], key))
    return chains


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


def sweep(
    engine,
    cases,
    *,
    executor=None,
    workers=None,
    address=None,
    chain_length=8,
    progress=True,
    step_deg=None,
    max_cycles=150,
    tol=1.0e-4,
):
    """Run steady points over a table of cases; one tidy summary row per case.

    Parameters
    ----------
    engine : Engine or str
        The engine (name or TOML path); overrides in ``cases`` apply to copies of it.
    cases : pandas.DataFrame
        One row per point: ``load`` (fraction of the rated power), optional ``speed_rpm``
        [rpm] (missing or NaN: the operating line, :func:`~enginelab.engine_model.operating_line_speed`),
        and any engine-file key as a column ``"section.key"`` in file units (the keys of
        :meth:`Engine.replace`, e.g. ``"heat_transfer.multiplier"``).
    executor : {"serial", "processes", "dask"} or distributed.Client, optional
        Where the chains run. Default: ``"processes"`` on a multi-core machine, else
        ``"serial"``. ``"dask"`` starts a loopback ``LocalCluster`` unless ``address``
        names a running scheduler (``"tcp://host:8786"``); a ``Client`` is used as given.
    workers : int, optional
        Local processes or LocalCluster workers (default: the number of cores).
    address : str or distributed.Client, optional
        Scheduler address for ``executor="dask"``.
    chain_length : int or None
        Points per warm-started chain (the unit of work sent to a worker); None: one
        chain per speed (what :func:`~enginelab.enginemap.engine_map` uses).
    progress : bool
        Show a tqdm progress bar over points.
    step_deg, max_cycles, tol
        Passed to ``simulate_steady``.

    Returns
    -------
    pandas.DataFrame
        The cases' columns (input order and index), then ``speed_rpm`` as run, ``status``
        (``"converged"``, ``"refused"`` or ``"failed"``), ``cause`` (empty when converged),
        ``cycles`` (cycles run, 0 when not run) and the summary quantities of
        ``SteadyResult.summary`` (NaN where the point did not run). ``attrs["units"]``
        maps each quantity to its unit, ``attrs["executor"]`` and ``attrs["wall_s"]``
        record how it ran.
    """
    from tqdm.auto import tqdm

    engine = Engine.load(engine)
    engine.require_model()
    cases = _cases_frame(cases)
    if chain_length is not None and (int(chain_length) != chain_length or chain_length < 1):
        raise InputError(f"chain_length must be a whole number >= 1 or None, got {chain_length!r}")
    chains = plan(engine, cases, chain_length)
    options = {"step_deg": step_deg, "max_cycles": max_cycles, "tol": tol}
    tasks = [(payload, pts, options) for payload, pts, _ in chains]
    if executor is None:
        executor = _default_executor(len(tasks))
    is_client = type(executor).__name__ == "Client"
    if not is_client and executor not in EXECUTORS:
        raise InputError(f"executor must be one of {EXECUTORS} or a dask Client, got {executor!r}")
    t0 = time.perf_counter()
    bar = tqdm(total=len(cases), desc="steady points", unit="pt", disable=not progress)
    try:
        if executor == "serial":
            recs = _run_serial(tasks, bar)
        elif executor == "processes":
            recs = _run_processes(tasks, bar, workers)
        else:
            recs = _run_dask(tasks, bar, workers, executor if is_client else address)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    speed_run = {i: n for _, pts, _ in chains for i, _, n in pts}
    res = pd.DataFrame(recs).set_index("row").sort_index()
    # the summary's speed_rpm is the cycle-mean speed as run; the table keeps the set speed
    qty = [c for c in res.columns if c not in ("status", "cause", "cycles", "speed_rpm")]
    out = cases.reset_index(drop=True).copy()
    out["speed_rpm"] = [speed_run[i] for i in range(len(cases))]
    out["status"] = res["status"].to_numpy()
    out["cause"] = res["cause"].to_numpy()
    out["cycles"] = res["cycles"].astype(int).to_numpy()
    for q in qty:
        out[q] = res[q].astype(float).to_numpy()
    out.index = cases.index
    from .engine_results import _SUMMARY_UNITS

    out.attrs["units"] = {
        q: _SUMMARY_UNITS.get(q) or ("bar" if q.endswith("_bar") else "") for q in qty
    }
    out.attrs["executor"] = "dask" if is_client else executor
    out.attrs["wall_s"] = wall
    return out


__all__ = ["sweep", "classify", "plan", "run_chain", "EXECUTORS", "CONVERGED", "REFUSED", "FAILED"]
