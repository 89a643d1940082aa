"""The thesis' transient ratio shown for what it is: its sensitivity to the inputs that set it.

The ratio is the dynamic speed drop of the 50 -> 100 % load step over the mean drop of the two
25 % steps (50 -> 75, 75 -> 100); the thesis' figures 15-17 show "about twice". It depends on
inputs the thesis does not give: the smoke limiter's lambda_min
(``governor.limiter_min_air_fuel_equivalence``), the PI governor gains (``governor.kp``,
``governor.ki``) and the definition of the step (how the speed set-point moves,
``setpoint_ramp_s`` of ``data/studies/transient_*.toml``). :func:`sensitivity_table` reruns the
three transients for each variant of :func:`default_variants` (local processes) and tabulates the drops
and the ratio; :func:`write_sensitivity` writes it as ``sensitivity.md`` / ``sensitivity.csv``
(``enginelab study all --sensitivity``).
"""

from __future__ import annotations

import time

import pandas as pd

from .engine import Engine
from .errors import InputError, SimulationError

STEPS = ("50-75", "75-100", "50-100")

#: lambda_min values of the variants: 1.0 (stoichiometric, below any smoke limit: the response
#: with the smoke limiter out of play, the rack limit alone) and the range of transient smoke
#: limits of medium-speed engines quoted in the engine file's note (1.3-1.6, Watson & Janota
#: 1982 ch. 11).
LAMBDA_MIN = (1.0, 1.3, 1.4, 1.5, 1.6)
#: Factors on the engine file's PI gains.
GAIN_FACTORS = (0.5, 2.0)
#: Set-point ramp times of the variants [s] (1 ms: a step; the study files ramp over 2 s).
RAMPS_S = (1e-3, 5.0)


def default_variants(engine="man-5l16-24") -> dict:
    """The variants of the sensitivity table: ``label -> (engine-file changes, case changes)``.

    Gains are scaled from the engine file's own ``governor.kp`` / ``governor.ki``; the first
    row is the engine file as it is.
    """
    eng = Engine.load(engine)
    gov = eng.raw.get("governor", {})

    def val(key):
        v = gov.get(key)
        return float(v["value"] if isinstance(v, dict) else v)

    out = {"engine file": ({}, {})}
    key = "governor.limiter_min_air_fuel_equivalence"
    for lam in LAMBDA_MIN:
        out[f"lambda_min {lam:.1f}"] = ({key: lam}, {})
    for g in ("kp", "ki"):
        for f in GAIN_FACTORS:
            out[f"{g} x {f:g}"] = ({f"governor.{g}": f * val(g)}, {})
    for r in RAMPS_S:
        label = "set-point step (no ramp)" if r < 0.01 else f"set-point ramp {r:g} s"
        out[label] = ({}, {"setpoint_ramp_s": r})
    return out


def transient_drops(
    engine, engine_changes=None, case_changes=None, steps=STEPS, *, steady=None
) -> dict:
    """Dynamic speed drops [%] of the load steps (and the ratio when all three are run).

    Each step starts from the converged steady state of its first load (steady points run from
    100 % downwards, as :func:`enginelab.studies.run_study` does; ``steady``: those states
    already computed for this engine, ``{"50%": SteadyResult, ...}``). Returns ``{"drop A-B [%]":
    ..., "limiter cycles A-B": ..., "ratio": ...}``; the ratio is the 50-100 drop over the mean
    of the 50-75 and 75-100 drops [-].
    """
    from .studies import (
        _steady_points,
        run_load_step,
        steady_cases,
        transient_case,
        transient_scenario,
    )

    eng = Engine.load(engine)
    if engine_changes:
        eng = eng.replace(engine_changes)
    needed = set()
    for n in steps:
        a, b = n.split("-")
        needed |= {f"{a}%", f"{b}%"}
    if steady is None or not needed <= set(steady):
        steady = _steady_points(eng, False, tuple(k for k in ("50%", "75%", "100%") if k in needed))
    cases = {c["name"]: c for c in steady_cases()}
    out = {}
    for n in steps:
        case = dict(transient_case(n))
        case.update(case_changes or {})
        before = steady[case["from_case"]]
        sc = transient_scenario(eng, case, before, cases[case["to_case"]])
        _, m = run_load_step(eng, before, sc, case)
        out[f"drop {n} [%]"] = m.dynamic_speed_drop_pct
        out[f"limiter cycles {n}"] = m.limiter_cycles
    if all(f"drop {n} [%]" in out for n in STEPS):
        small = 0.5 * (out["drop 50-75 [%]"] + out["drop 75-100 [%]"])
        out["ratio"] = out["drop 50-100 [%]"] / small if small > 0 else float("nan")
    return out


def local_map(fn, jobs, *, workers=None, progress=False, desc="runs"):
    """``[fn(j) for j in jobs]`` in this process (``workers`` <= 1) or in local processes.

    The results keep the order of ``jobs``; a tqdm bar counts the finished jobs. Forks where
    that is safe (no other threads, as :mod:`enginelab.sweeps` decides), else spawns.
    """
    import multiprocessing as mp
    import threading
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm.auto import tqdm

    jobs = list(jobs)
    out = [None] * len(jobs)
    with tqdm(total=len(jobs), desc=desc, disable=not progress) as bar:
        if not workers or workers <= 1 or len(jobs) <= 1:
            for i, j in enumerate(jobs):
                out[i] = fn(j)
                bar.update()
            return out
        single = all(t.name in ("MainThread", "tqdm_monitor") for t in threading.enumerate())
        ctx = mp.get_context("fork" if single and "fork" in mp.get_all_start_methods() else "spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as ex:
            futs = {ex.submit(fn, j): i for i, j in enumerate(jobs)}
            try:
                for f in as_completed(futs):
                    out[futs[f]] = f.result()
                    bar.update()
            except BaseException:  # Ctrl-C or a failed job: do not run the queued ones first
                for f in futs:
                    f.cancel()
                raise
    return out


def _run(args):
    raw, source, label, ech, cch = args
    try:
        return transient_drops(Engine(raw, source), ech, cch)
    except (InputError, SimulationError) as exc:  # a variant the engine cannot run: say so
        return {"cause": " ".join(str(exc).split())}


def sensitivity_table(
    engine="man-5l16-24", variants=None, *, workers=2, progress=False
) -> pd.DataFrame:
    """One row per variant: the three drops [%], the limiter cycles and the ratio [-].

    ``variants``: ``label -> (engine-file changes, transient-case changes)``; default
    :func:`default_variants` of the engine. A variant that cannot run keeps its row, with NaN and the
    ``cause``. About 1.2 s of CPU per variant (three steady points and three transients).
    """
    eng = Engine.load(engine)
    var = default_variants(eng) if variants is None else variants
    jobs = [(eng.raw, eng.source, k, e, c) for k, (e, c) in var.items()]
    rows = local_map(_run, jobs, workers=workers, progress=progress, desc="sensitivity variants")
    return pd.DataFrame(rows, index=list(var))


def sensitivity_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown (drops and ratio)."""
    lines = [
        "| variant | drop 50→75 | drop 75→100 | drop 50→100 | ratio |",
        "|---|---|---|---|---|",
    ]
    for k, r in table.iterrows():
        lines.append(
            f"| {k} | {r.get('drop 50-75 [%]', float('nan')):.2f} % | "
            f"{r.get('drop 75-100 [%]', float('nan')):.2f} % | "
            f"{r.get('drop 50-100 [%]', float('nan')):.2f} % | {r.get('ratio', float('nan')):.2f} |"
        )
    return "\n".join(lines)


def write_sensitivity(engine, out_dir="results", *, workers=2, progress=False) -> dict:
    """``sensitivity.md`` and ``sensitivity.csv`` in ``out_dir``: the transient ratio's table.

    Returns ``{"md": path, "csv": path, "table": DataFrame, "wall_s": seconds}``.
    """
    from pathlib import Path

    from .atomic import atomic_write
    from .studies import thesis_targets

    eng = Engine.load(engine)
    out = Path(out_dir)
    t0 = time.perf_counter()
    table = sensitivity_table(eng, workers=workers, progress=progress)
    wall = time.perf_counter() - t0
    gov = eng.raw.get("governor", {})
    lam = gov.get("limiter_min_air_fuel_equivalence", {})
    lam = lam.get("value") if isinstance(lam, dict) else lam
    target = thesis_targets()["speed_drop_ratio"]
    ratio = table["ratio"] if "ratio" in table else pd.Series(dtype=float)
    md = "\n".join(
        [
            f"# The transient ratio and what sets it: {eng.name}",
            "",
            "The ratio is the dynamic speed drop of the 50→100 % load step over the mean drop of "
            f"the two 25 % steps; the thesis' figures 15-17 show about {target:g}. It depends on "
            "inputs the thesis does not give: the smoke limiter's λ_min "
            f"(`governor.limiter_min_air_fuel_equivalence`, engine file {lam}), the PI governor "
            "gains (`governor.kp`, `governor.ki`, scaled from the engine file's values) and how "
            "the speed set-point moves at the step (`setpoint_ramp_s` of "
            "`data/studies/transient_*.toml`, 2 s in the study files). λ_min 1.0 (stoichiometric) "
            "takes the smoke limiter out of play; the fuel rack "
            "(`governor.fuel_limit_factor` of the rated fuel) still limits. Each row reruns the "
            "three steady points and the three load steps with one change.",
            "",
            sensitivity_markdown(table),
            "",
            f"Across these variants the ratio runs from {ratio.min():.2f} to {ratio.max():.2f}: "
            f'matching "about {target:g}" is a statement about these choices, not a test of '
            "the model.",
            "",
            f"{len(table)} variants, {wall:.0f} s wall on {max(1, workers or 1)} process(es) "
            "(about 1.2 s of CPU per variant).",
            "",
        ]
    )
    paths = {"md": out / "sensitivity.md", "csv": out / "sensitivity.csv"}
    atomic_write(paths["md"], lambda t: Path(t).write_text(md, encoding="utf-8"))
    atomic_write(paths["csv"], lambda t: table.to_csv(t, index_label="variant"))
    return {**paths, "table": table, "wall_s": wall}
