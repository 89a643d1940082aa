"""Whole-engine model: balances, convergence, crankshaft dynamics, symmetry, robustness.

The 100 % steady state is computed once per test session (module fixture, ~2 s).
"""

import math

import numpy as np
import pytest
from scipy.signal import find_peaks

import enginelab as el
from enginelab import engine_model as em
from enginelab.crankshaft import Load
from enginelab.errors import EngineDataError, InputError


# ------------------------------------------------------------------ conservation
def test_steady_state_converges_and_meets_the_load(rated):
    assert rated.converged
    # the fuel controller holds the brake power at load x 500 kW to the convergence tolerance (0.1 %)
    assert rated["brake_power_kW"] == pytest.approx(500.0, rel=1e-3)


def test_imep_and_fmep_equal_the_recorded_cycle_integrals(rated, engine):
    # the time loop integrates the gas and friction work as states (Kutta RK3); the same work from the
    # recorded crank table by the trapezoidal rule (sum over cylinders of the closed p-V loops, and the
    # friction torque over 4 pi) must agree to the quadrature error at 1 degCA (< 0.1 %)
    c = rated.crank
    vd = engine.geometry.total_swept_volume
    w_gas = 0.0
    for k in range(1, 6):
        p = c[f"cyl{k}_p_bar"].to_numpy() * 1e5
        v = c[f"cyl{k}_V_dm3"].to_numpy() * 1e-3
        w_gas += np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v))
    assert w_gas / vd / 1e5 == pytest.approx(rated["imep_bar"], rel=1e-3)
    theta = np.radians(c["theta_deg"].to_numpy())
    w_fr = np.trapezoid(c["torque_friction_Nm"].to_numpy(), theta)
    assert w_fr / vd / 1e5 == pytest.approx(rated["fmep_bar"], rel=1e-3)


def test_mass_balance_of_a_converged_cycle(rated):
    b = rated.balances
    # with the change of stored mass: integration error only
    assert abs(b["mass_residual"]) < 1e-9
    # steady: compressor air + fuel = turbine flow within 0.1 % (issue target)
    assert abs(b["mass_residual_steady"]) < 1e-3
    # the burned fuel leaves through the turbine (Phi transport through the receivers)
    assert abs(b["burned_fuel_residual"]) < 1e-3


def test_energy_balance_of_a_converged_cycle(rated):
    b = rated.balances
    # fuel energy = brake work + friction work + wall heat + net enthalpy to the exhaust
    total = (
        b["brake_work_kJ"] + b["friction_work_kJ"] + b["wall_heat_kJ"] + b["exhaust_enthalpy_kJ"]
    )
    assert total == pytest.approx(b["fuel_energy_kJ"], rel=5e-3)
    # with the change of stored energy the first law closes to the integration error of the states
    # (m, T, Phi): ~5e-6 with Kutta RK3 at 1 degCA (3e-5 with Heun RK2; the target is 5e-3)
    assert abs(b["energy_residual"]) < 1e-4
    # sanity of the split: the brake work is 40-50 % of the fuel energy for this class of engine
    assert 0.40 < b["brake_work_kJ"] / b["fuel_energy_kJ"] < 0.50


def test_turbocharger_powers_balance_at_steady_state(rated, engine):
    # eta_m P_turbine = P_compressor over the cycle (I_tc d(omega)/dt averages to zero)
    assert abs(rated.balances["tc_power_residual"]) < 2e-3
    eta_m = engine.turbocharger.mechanical_efficiency
    assert eta_m * rated["turbine_power_kW"] == pytest.approx(
        rated["compressor_power_kW"], rel=2e-3
    )


def test_two_start_states_converge_to_the_same_point(engine, rated):
    # start 2: from the converged 75 % point instead of the default start scaled from the matching point
    part = el.simulate_steady(engine, load=0.75)
    again = el.simulate_steady(engine, load=1.0, start=part)
    for key in (
        "brake_power_kW",
        "imep_bar",
        "fmep_bar",
        "p_max_bar",
        "charge_air_pressure_bar",
        "tc_speed_rpm",
        "bsfc_g_kWh",
        "turbine_inlet_temperature_C",
    ):
        assert again[key] == pytest.approx(rated[key], rel=2e-3), key


@pytest.mark.parametrize("load", [1.0, 0.5])
def test_step_size_accuracy(engine, rated, load):
    # the published step (1 degCA, engine_model.SCHEME) against the same scheme at 0.25 degCA. The steady
    # driver holds the brake power, so the step error shows in the fuel, the pressures and the TC, not in
    # IMEP. At 100 % load all within 0.2 % (measured with RK3: <= 0.02 %). At 50 % load the step error is
    # larger (docs/design.md, against a 0.1 degCA RK4 run: fuel +0.03 %, charge air +0.11 %, p_max
    # -0.28 %): the same 0.2 % bound, p_max within 0.5 % (Watson's premixed spike at part load)
    start = rated
    if load < 1.0:
        start = el.simulate_steady(engine, load=0.75, start=rated)
        start = el.simulate_steady(engine, load=load, start=start)
    fine = el.simulate_steady(engine, load=load, step_deg=0.25, start=start)
    assert fine.converged and start.converged
    for key in (
        "imep_bar",
        "fuel_per_cycle_mg",
        "p_max_bar",
        "charge_air_pressure_bar",
        "tc_speed_rpm",
        "fmep_bar",
        "turbine_inlet_temperature_C",
    ):
        tol = 5e-3 if key == "p_max_bar" and load < 1.0 else 2e-3
        assert fine[key] == pytest.approx(start[key], rel=tol), key


def test_default_step_is_halved_where_it_diverges_at_low_speed(engine):
    # 500 rpm, 20 % load: the explicit 1 degCA step diverges within a few cycles (a degree is
    # 2.4 times the time of the rating's); 0.5 degCA runs but its energy error is 2e-2 of the
    # fuel energy (BSFC +1.2 %); the default run halves twice and gives the 0.25 degCA point
    # (energy error 8e-4), whose BSFC is within 0.2 % of a 0.125 degCA run. A step the user
    # chose is kept, with a warning where its energy error is above the tolerance. (Since the
    # compressor was matched to the rating, the 0.5 degCA cycle also crosses the surge line and
    # does not repeat, a second warning; the 0.25 degCA point repeats.)
    with pytest.raises(el.SimulationError, match="smaller step_deg"):
        el.simulate_steady(engine, load=0.2, speed_rpm=500.0, step_deg=1.0)
    with pytest.warns(UserWarning) as caught:
        coarse = el.simulate_steady(engine, load=0.2, speed_rpm=500.0, step_deg=0.5)
    assert any("the step is too coarse" in str(w.message) for w in caught)
    assert coarse.balances["energy_step_correction"] > em.STEP_ENERGY_TOL
    auto = el.simulate_steady(engine, load=0.2, speed_rpm=500.0)
    assert auto.converged and auto.step_deg == em.DEFAULT_STEP_DEG / 4
    assert auto.balances["energy_step_correction"] < em.STEP_ENERGY_TOL
    fine = el.simulate_steady(engine, load=0.2, speed_rpm=500.0, step_deg=0.125)
    assert auto["bsfc_g_kWh"] == pytest.approx(fine["bsfc_g_kWh"], rel=2e-3)
    assert abs(coarse["bsfc_g_kWh"] / fine["bsfc_g_kWh"] - 1.0) > 5e-3  # the error it avoids
    assert abs(auto["brake_power_kW"] - 100.0) < 0.05


def test_default_step_is_halved_where_its_energy_error_is_too_large(engine):
    # 30 % load at 800 rpm: 1 degCA converges, but the cylinders' step correction moves 2e-2 of
    # the fuel energy (BSFC +0.65 %); the default run halves the step and gives, silently, the
    # point a 0.5 degCA run gives (energy error 3e-5). (The point was 40 % at 1000 rpm until
    # the compressor was matched to the rating: there 1 degCA now moves 1.8e-4, below the
    # tolerance.)
    import warnings

    with pytest.warns(UserWarning, match="the step is too coarse"):
        fixed = el.simulate_steady(engine, load=0.3, speed_rpm=800.0, step_deg=1.0)
    assert fixed.step_deg == 1.0 and fixed.balances["energy_step_correction"] > em.STEP_ENERGY_TOL
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        auto = el.simulate_steady(engine, load=0.3, speed_rpm=800.0)
    assert auto.converged and auto.step_deg == em.DEFAULT_STEP_DEG / 2
    half = el.simulate_steady(engine, load=0.3, speed_rpm=800.0, step_deg=0.5)
    # the same point to the convergence tolerance (the default run starts from the 1 degCA one)
    assert auto["bsfc_g_kWh"] == pytest.approx(half["bsfc_g_kWh"], rel=1e-4)
    assert abs(fixed["bsfc_g_kWh"] / half["bsfc_g_kWh"] - 1.0) > 3e-3  # the error it avoids


def test_a_transient_runs_at_the_step_of_its_start(engine):
    """A steady start whose step simulate_steady halved (30 % at 800 rpm: 0.5 degCA) is periodic
    at that step; the transient runs at it by default, so with the load held the fuel stays
    within 0.2 % of the start's over 3 s (at 1 degCA it drifts further, towards the 1 degCA
    state). A step given is used."""
    start = el.simulate_steady(engine, load=0.3, speed_rpm=800.0)
    assert start.step_deg == 0.5
    torque = 0.3 * engine.engine.rated_power / (800.0 * math.pi / 30.0)
    held = em.Scenario(Load.constant(torque), 800.0, duration_s=3.0)
    tr = el.simulate(engine, held, start=start, progress=False, record="none")
    assert tr.step_deg == 0.5
    fuel = tr.cycle["fuel_per_cycle_mg"]
    assert abs(fuel.iloc[-1] / start["fuel_per_cycle_mg"] - 1.0) < 2e-3
    coarse = el.simulate(engine, held, start=start, step_deg=1.0, progress=False, record="none")
    assert coarse.step_deg == 1.0
    drift = abs(coarse.cycle["fuel_per_cycle_mg"].iloc[-1] / start["fuel_per_cycle_mg"] - 1.0)
    assert drift > abs(fuel.iloc[-1] / start["fuel_per_cycle_mg"] - 1.0)


def test_the_cylinders_conserve_energy_at_every_step_and_load(engine):
    """First law over a cycle, cylinders and receivers, with absolute enthalpies: fuel energy =
    work + wall heat + net exhaust enthalpy + change of stored energy. The cylinders' step keeps
    m u exactly as the step's flows say (cylinder.conserve_step_kernel); before it, the valve
    overlap near gas-exchange TDC left -1.9e-3 at 50 % load at 1200 rpm and 1 degCA (22 J per
    cylinder and cycle) and -3.5e-2 at no load, 1e-5 at the rating."""
    import warnings

    for load, speed, step in ((0.5, 1200.0, 1.0), (0.0, 1200.0, 1.0), (1.0, 1200.0, 1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # 1 degCA is coarse at 50 % here
            r = el.simulate_steady(engine, load=load, speed_rpm=speed, step_deg=step)
        assert abs(r.balances["energy_residual"]) < 1e-4, (load, r.balances["energy_residual"])
        assert abs(r.balances["mass_residual"]) < 1e-12


# ------------------------------------------------------------------ crankshaft dynamics
def test_run_down_follows_the_crankshaft_equation(engine, rated):
    """No fuel, no load: I_tot (w1^2 - w0^2)/2 = W_gas - W_friction over every cycle."""
    sc = em.Scenario(Load.constant(0.0), rated.speed_rpm, duration_s=0.6, name="run-down")
    tr = el.simulate(engine, sc, start=rated, fixed_fuel=0.0, progress=False, record="none")
    c = tr.cycle
    I = engine.crankshaft.inertia
    w_end = c["speed_end_rpm"].to_numpy() * math.pi / 30
    w_start = np.concatenate([[tr.initial_speed_rpm * math.pi / 30], w_end[:-1]])
    dke = 0.5 * I * (w_end**2 - w_start**2)
    vd = engine.geometry.total_swept_volume
    work = (c["imep_bar"] - c["fmep_bar"]).to_numpy() * 1e5 * vd
    # the fuel cut acts at each cylinder's next inlet-valve closure: cylinders already past IVC
    # still burn their charge in cycle 1; from cycle 2 on only pumping and friction act
    assert np.all(work[1:] < 0)
    assert np.all(np.diff(c["speed_end_rpm"].to_numpy()[1:]) < 0)
    np.testing.assert_allclose(dke, work, rtol=5e-3)
    # and the deceleration is the friction + pumping torque over the inertia
    w_mean = 0.5 * (w_start + w_end)
    t_cyc = 4 * math.pi / w_mean
    np.testing.assert_allclose(
        ((w_end - w_start) / t_cyc)[1:], (work / (4 * math.pi) / I)[1:], rtol=2e-2
    )


def test_default_record_keeps_the_first_and_the_last_cycle(engine, rated):
    # simulate(record="first-last") (the default) must give the crank-angle tables of cycle 1 and of
    # the last cycle; the last table must end where the last cycle row ends (same time, same speed).
    # Until issue 10 only cycle 1 was recorded.
    sc = em.Scenario(Load.power(0.8 * 500e3, rated.speed_rpm), rated.speed_rpm, 0.45, "short")
    tr = el.simulate(engine, sc, start=rated, progress=False)
    last = tr.cycle.index[-1]
    assert last >= 3
    assert sorted(tr.crank) == [1, last]
    for c in (1, last):
        table = tr.crank[c]
        assert table["time_s"].iloc[-1] == pytest.approx(tr.cycle.loc[c, "time_s"], rel=1e-12)
        assert table["speed_rpm"].iloc[-1] == pytest.approx(
            tr.cycle.loc[c, "speed_end_rpm"], rel=1e-12
        )


# ------------------------------------------------------------------ shape and symmetry
def test_engine_torque_has_five_peaks_per_cycle(rated):
    tq = rated.crank["torque_gas_Nm"].to_numpy()[:-1]
    peaks, _ = find_peaks(np.concatenate([tq, tq[:10]]), prominence=0.3 * (tq.max() - tq.min()))
    peaks = peaks[peaks < len(tq)]
    assert len(peaks) == 5


def test_cylinders_are_shifted_copies_at_steady_state(rated, engine):
    c = rated.crank.iloc[:-1]
    step = c["theta_deg"].iloc[1] - c["theta_deg"].iloc[0]
    p1 = c["cyl1_p_bar"].to_numpy()
    for k, off in enumerate(engine.firing_offsets_deg()[1:], start=2):
        pk = c[f"cyl{k}_p_bar"].to_numpy()
        shifted = np.roll(
            pk, -int(round(off / step))
        )  # cylinder k at theta + offset_k = cylinder 1 at theta
        assert np.max(np.abs(shifted - p1)) < 0.01 * p1.max(), k
        f1 = c["cyl1_friction_total_Nm"].to_numpy()
        fk = np.roll(c[f"cyl{k}_friction_total_Nm"].to_numpy(), -int(round(off / step)))
        assert np.max(np.abs(fk - f1)) < 0.01 * f1.max(), k


# ------------------------------------------------------------------ bad input
def test_load_above_the_rating_is_refused(engine):
    with pytest.raises(InputError, match="above what the engine can deliver"):
        el.simulate_steady(engine, load=1.5)


def test_missing_map_file_is_named(engine, tmp_path):
    bad = engine.replace({"turbocharger.compressor_map": "no_such_map.csv"})
    with pytest.raises(EngineDataError, match="compressor_map"):
        el.simulate_steady(bad, load=1.0)


def test_zero_inertia_is_refused(engine):
    with pytest.raises(EngineDataError, match="inertia"):
        engine.replace({"crankshaft.inertia_kg_m2": 0.0})


def test_friction_only_engine_file_gets_a_clear_message(tmp_path):
    import tomllib

    from enginelab._paths import ENGINES_DIR

    raw = tomllib.loads((ENGINES_DIR / "man_5l16_24.toml").read_text())
    for sec in ("turbocharger", "cooler", "receivers", "ambient"):
        raw.pop(sec)
    eng = el.Engine(raw, source="friction-only.toml")
    with pytest.raises(EngineDataError, match=r"missing table\(s\) \[turbocharger\]"):
        el.simulate_steady(eng, load=1.0)


def test_every_model_entry_names_the_tables_a_friction_only_file_lacks():
    """The template of `enginelab engines --template` has none of the engine model's tables:
    each entry point says which are missing before it runs. simulate_steady, the map and the
    sweep used to stop on 'Engine' object has no attribute 'governor' (the load check)."""
    import pandas as pd

    from enginelab.engine_model import Scenario, max_load_fraction

    mine = el.Engine.load(el._paths.ENGINE_TEMPLATE)
    want = r"missing table\(s\) \[timing\], .*\[governor\]"
    runs = [
        lambda: el.simulate_steady(mine, load=0.5, speed_rpm=1000.0),
        lambda: el.simulate(
            mine, Scenario(Load.power(250e3, 1000.0), [(0.0, 1000.0)], 1.0, "a second")
        ),
        lambda: el.engine_map(mine, [0.5], [1000.0]),
        lambda: el.sweep(mine, pd.DataFrame({"load": [0.5], "speed_rpm": [1000.0]})),
        lambda: el.run_study("steady", engine=mine),
        lambda: max_load_fraction(mine),
    ]
    for run in runs:
        with pytest.raises(EngineDataError, match=want):
            run()


# ------------------------------------------------------------------ the two friction paths agree
def test_post_processing_the_models_trace_gives_the_models_friction(rated, engine, tmp_path):
    """analyze_trace on the model's own pressure traces = the friction integrated in the time loop."""
    c = rated.crank.iloc[:-1]
    path = tmp_path / "model_trace.csv"
    cols = {"crank_angle_deg": c["theta_deg"]}
    cols.update({f"p_cyl{k} [bar]": c[f"cyl{k}_p_bar"] for k in range(1, 6)})
    import pandas as pd

    pd.DataFrame(cols).to_csv(path, index=False)
    fr = el.analyze_trace(
        el.read_trace(
            path,
            absolute=True,
            crankcase_pressure=engine.crankshaft.crankcase_pressure,
            engine=engine,
        ),
        engine=engine,
        speed_rpm=rated.speed_rpm,
    )
    # same pressures, same equations; the loop integrates with RK4, the post-processor averages samples
    assert fr.fmep / 1e5 == pytest.approx(rated["fmep_bar"], rel=2e-3)
    assert fr.imep / 1e5 == pytest.approx(rated["imep_bar"], rel=2e-3)


def test_a_load_step_into_surge_completes_with_negative_surge_margin(engine):
    """A compressor 40 % too large for the engine (flow factor 1.4 kg/s) runs right of surge at 50 %;
    an 80 % torque step then drives it left of the surge line. The run must go on (the map is
    extrapolated left of surge, as in the thesis' code) and report the negative margin."""
    big = engine.replace({"turbocharger.compressor_flow_factor_kg_s": 1.4})
    s50 = el.simulate_steady(big, load=0.5, speed_rpm=952.46)
    assert s50.converged and s50["surge_margin"] > 0
    w = 952.46 * math.pi / 30
    tq0 = 250e3 / w
    sc = em.Scenario(
        Load.schedule([0, 0.3, 0.3001, 10], [tq0, tq0, 1.8 * tq0, 1.8 * tq0]),
        952.46,
        3.0,
        "into surge",
    )
    tr = el.simulate(big, sc, start=s50, progress=False, record="none")
    c = tr.cycle
    assert c["time_s"].iloc[-1] >= 3.0  # completed
    assert c["surge_margin_min"].min() < 0  # went left of the surge line, reported as such
    assert np.isfinite(
        c[["speed_rpm", "charge_air_pressure_bar", "imep_bar", "fmep_bar"]].to_numpy()
    ).all()


# ------------------------------------------------------------------ absolute crank angle
def _advance(engine, rated, shift, cycles=3):
    """``cycles`` cycles at the converged fuel from the rated state with its absolute crank angle
    (and its events' absolute angles) shifted by ``shift`` [rad]."""
    from enginelab import cylinder as cy

    st = rated._state
    evs = st["evs"].copy()
    for f in (cy.EVENT.theta_ivc, cy.EVENT.theta_soi, cy.EVENT.theta_ign):
        evs[:, f] += shift
    run = em.EngineRun(
        em._model(engine, em.DEFAULT_STEP_DEG),
        st["Y"].copy(),
        evs,
        Load.power(rated["brake_power_kW"] * 1e3, rated.speed_rpm),
    )
    run.cyls[:] = st["cyls"]
    run.theta = st["theta"] + shift
    run.lag = st["lag"].copy()
    return [run.cycle(fixed_fuel=st["fuel"]) for _ in range(cycles)]


@pytest.mark.parametrize("k", [1, 10, 352, 1000, "rebased"])
def test_engine_cycles_do_not_depend_on_the_absolute_angle(engine, rated, k):
    # the kernels run in the absolute crank angle (+4 pi per cycle; the rated state is at cycle
    # ~50). IVC (570 degCA) and EVO fall on step nodes at 1 degCA, and they must not move with the
    # angle's round-off: the same state advanced from its angle and from that angle + 4 pi k (or
    # rebased to angle 0) is the same physical problem, so the cycles agree to the round-off of
    # the angle (last bit 2e-12 rad at k = 1000; measured, the results move by up to 4e-11). An
    # event one step off moves the wall heat by 1e-4 and the IMEP by 1e-5 (measured before the
    # fix in cylinder.step_events_kernel and valve_open_kernel): 1e-9 tells them apart.
    shift = -rated._state["theta"] if k == "rebased" else 4.0 * math.pi * k
    ref = _advance(engine, rated, 0.0)
    got = _advance(engine, rated, shift)
    for a, b in zip(got, ref):
        for key in ("wall_heat_kJ", "imep_bar", "brake_power_kW", "tc_speed_rpm"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=0.0), key
        assert a["charge_air_pressure_bar"] == pytest.approx(b["charge_air_pressure_bar"], rel=1e-9)


# ------------------------------------------------------------------ accelerated steady driver
@pytest.fixture(scope="module")
def periodic_reference(engine):
    """The plain driver run to a 1e-7 window (three orders tighter than the default), per load."""
    cache = {}

    def get(load):
        if load not in cache:
            cache[load] = el.simulate_steady(
                engine, load=load, tol=1e-7, max_cycles=500, accelerate=False
            )
            assert cache[load].converged
        return cache[load]

    return get


@pytest.mark.parametrize(
    "load, neighbour",
    [(1.0, None), (0.75, None), (0.5, None), (1.0, 0.95), (0.75, 0.7), (0.5, 0.55)],
)
def test_accelerated_steady_point_matches_the_periodic_state(
    engine, periodic_reference, load, neighbour
):
    """accelerate=True from the default start and from a neighbouring point: every summary
    quantity within 0.05 % of the periodic state (the 1e-7 reference), in fewer cycles than
    the plain driver from the same start."""
    ref = periodic_reference(load)
    start = None if neighbour is None else el.simulate_steady(engine, load=neighbour)
    plain = el.simulate_steady(engine, load=load, start=start, accelerate=False)
    fast = el.simulate_steady(engine, load=load, start=start, accelerate=True)
    assert fast.converged
    assert fast.cycles_to_converge < plain.cycles_to_converge
    a = fast.summary["value"].astype(float)
    b = ref.summary["value"].astype(float)
    for k in b.index:
        if k in ("cycles", "converged", "cycles_to_converge") or not np.isfinite(b[k]):
            continue
        scale = abs(b[k]) + (273.15 if k.endswith("_C") else 0.0)
        if scale == 0.0:
            continue
        assert abs(a[k] - b[k]) / scale < 5e-4, (k, a[k], b[k])


def _run_from(result):
    """An EngineRun at the end state of a steady result (its speed and load)."""
    st = result._state
    mdl = em._model(result.engine, result.step_deg)
    run = em.EngineRun(
        mdl,
        st["Y"].copy(),
        st["evs"].copy(),
        Load.power(result.load * result.engine.engine.rated_power, result.speed_rpm),
    )
    run.cyls[:] = st["cyls"]
    run.theta, run.lag = st["theta"], st["lag"].copy()
    return run


def test_the_accelerated_map_leaves_out_the_frozen_delay_integral(rated):
    """After ignition a cylinder's delay integral stops at its value in the crossing step
    (1 plus part of one step's increment) and nothing reads it until IVC: changing it does not
    change the next cycle to the last bit. So the accelerator's state vector carries it as 0
    (it had made the cycle map jump when ignition moved across a step node) and never writes
    it back; the not-yet-ignited cylinders' integrals are carried."""
    from enginelab import cylinder as cy

    S, E = cy.STATE, cy.EVENT
    run = _run_from(rated)
    ignited = run.evs[:, E.ignited] > 0.5
    assert ignited.any()
    k = int(np.flatnonzero(ignited)[0])
    i_id = em.N_HEAD + k * em.NB + S.id
    fuel = rated._state["fuel"]
    base = run.cycle(fixed_fuel=fuel)
    run2 = _run_from(rated)
    run2.Y[i_id] += 0.3
    moved = run2.cycle(fixed_fuel=fuel)
    for key in ("brake_power_kW", "tc_speed_rpm", "wall_heat_kJ", "imep_bar"):
        assert moved[key] == base[key], key

    acc = em._AndersonCycleMap(run.m.nc, settle=0)
    run = _run_from(rated)
    run.Y[i_id] = 1.23
    z = acc._get(run, fuel)
    pos = len(acc.head) + acc.i_id[k]
    assert z[pos] == 0.0
    z[pos] = 0.5
    acc._set(run, z)
    assert run.Y[i_id] == 1.23
    # fractions are scaled by 1, so beta = 0 at full load cannot make a residual relative to 0
    scale = acc._scale(z)
    assert scale[pos] == 1.0
    assert cy.EVENT.tau_id not in acc.evf and cy.EVENT.m_ivc not in acc.evf


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"step_deg": 0}, "step_deg must be finite and > 0"),
        ({"step_deg": "1"}, "step_deg must be a number"),
        ({"step_deg": 0.7}, "must divide 720 degCA"),
        ({"max_cycles": 0}, "max_cycles must be >= 1"),
        ({"max_cycles": 2.5}, "max_cycles must be a whole number"),
        ({"tol": -1.0}, "tol must be finite and > 0"),
        ({"window": 0}, "window must be >= 1"),
        ({"start": 5}, "start must be a SteadyResult"),
    ],
)
def test_bad_driver_options_get_one_line_errors(engine, kwargs, message):
    """Options of the steady and transient drivers are checked at the entry: before, a step of 0
    raised ZeroDivisionError, max_cycles=0 an IndexError and a wrong start an AttributeError from
    inside the driver; a negative tolerance ran to max_cycles."""
    with pytest.raises(InputError, match=message) as err:
        el.simulate_steady(engine, 0.5, **kwargs)
    assert "\n" not in str(err.value)
    if set(kwargs) <= {"step_deg", "start"}:
        held = em.Scenario(Load.constant(1000.0), 1200.0, duration_s=1.0)
        with pytest.raises(InputError, match=message):
            el.simulate(engine, held, progress=False, **kwargs)
