"""The whole engine: five cylinders, receivers, turbocharger, cooler, crankshaft, governor.

This is the filling-and-emptying model of the thesis' chapter 4 (MOTHER-type, Kyrtatos
2000) assembled from the package's kernels (the kernel layer is :mod:`enginelab.engine_kernels`,
the results and plots :mod:`enginelab.engine_results`; this module holds the drivers):

* each cylinder is :func:`enginelab.cylinder.cylinder_rhs_kernel` (open system, Watson
  combustion, Woschni heat transfer, valve orifice flow) at its own crank angle
  theta_k = theta_1 - phi_k (firing order, :meth:`Engine.firing_offsets_deg`);
* the inlet and exhaust receivers are open systems of constant volume, adiabatic walls,
  with the same (m, T, Phi) balances as the cylinder (dV = 0, no combustion);
* ambient -> compressor (map, :func:`enginelab.turbo.compressor_state_kernel`) ->
  charge-air cooler (effectiveness and pressure drop) -> inlet receiver -> inlet valves;
  exhaust valves -> exhaust receiver -> turbine (map) -> ambient;
* turbocharger shaft I_tc d(omega_tc)/dt = eta_m tau_t - tau_c;
* crankshaft I_tot d(omega)/dt = sum_k (tau_gas,k - tau_friction,k) - tau_load, with each
  cylinder's Rezeka–Henein friction evaluated at its crank angle and pressure at every
  step (:func:`enginelab.friction.components_kernel`), as in the thesis;
* PI governor with a charge-air (smoke) limiter sets the fuel of each cylinder at its
  inlet-valve closure.

Integration: Kutta's third-order Runge-Kutta (or Heun RK2, classical RK4: :data:`SCHEME`;
the one stepper :func:`enginelab.rk.stepper`) in the crank angle of cylinder 1
(dY/dtheta = (dY/dt)/omega), fixed step (1 degCA by default), one state vector for the whole
engine. Work, heat, friction and flow integrals are carried as extra states of the same
integrator, so the balances close to the integration error of the states themselves.

The steady-state driver (:func:`simulate_steady`) holds the engine speed fixed (as a
test-bed dynamometer would) and sets the fuel per cycle each cycle so that the brake
torque meets the load; the transient driver (:func:`simulate`) frees the crankshaft and
lets the governor act.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import _validate
from . import cylinder as _cyl
from . import engine_results as _res
from . import friction as _fr
from . import gas as _gas
from . import turbo as _tc
from .crankshaft import Load
from .engine import Engine
from .engine_kernels import (
    CYCLE_FIELDS,
    HEAD,
    N_CREC,
    N_CYC_SCALARS,
    N_D,
    N_HEAD,
    N_REC_CYL,
    N_REC_HEAD,
    N_SP,
    NB,
    ST_CYL,
    ST_OK,
    ST_RECEIVER,
    ST_SPEED,
    SYS,
    EngineSystem,
    cycle_work,
    run_cycle_kernel,
    system_rhs_kernel,
)
from .engine_results import (
    SteadyResult,
    TransientResult,
    _balances,
    _public,
    _summary_frame,
    plot_compressor_map,
)
from .errors import BeyondFuelLimitError, InputError, SimulationError
from .governor import GOV, GOV_STATE, fuel_limit_kernel
from .kinematics import piston_position_kernel
from .rk import SCHEMES
from .units import BAR, KW, KWH, MG, G

__all__ = [
    "simulate_steady",
    "simulate",
    "Scenario",
    "EngineRun",
    "SteadyResult",
    "TransientResult",
    "operating_line_speed",
    "max_load_fraction",
    "plot_compressor_map",
    "DEFAULT_STEP_DEG",
    "SCHEME",
    "CYCLE_FIELDS",
    "system_rhs_kernel",
    "run_cycle_kernel",
]


# ============================================================================ drivers and results
#: Crank-angle step of the published results [deg]. Against a 0.1 degCA RK4 run of the converged
#: steady state (measured, calibrated engine file): at 100 % load every summary quantity within
#: 0.01 %; at 50 % load fuel +0.03 %, BSFC +0.04 %, charge air +0.11 %, TC speed +0.10 %, p_max
#: -0.28 % (the part-load premixed spike is not resolved at 1 degCA; 0.5 degCA gives -0.26 %).
#: IMEP is held by the steady driver (brake power), so it shows no step error.
DEFAULT_STEP_DEG = 1.0
#: The steps the model accepts [degCA] (each must also divide 720 into whole steps).
STEP_RANGE_DEG = (0.05, 2.0)
#: Times :func:`simulate_steady` may halve its default step at one point (1 -> 0.5 -> 0.25 degCA).
DEFAULT_STEP_HALVINGS = 2
#: The largest energy, relative to the cycle's fuel energy, that the cylinders' conservative
#: step correction (:func:`enginelab.cylinder.conserve_step_kernel`) may move in a cycle before
#: :func:`simulate_steady` halves its default step [-]. The correction is the step's own energy
#: error; measured against a step 4-8 times finer, points at or below 1e-3 had BSFC within
#: 0.15 % and gas temperatures within 1.5 K (20 % load at 500 rpm: 2.0e-2 at 0.5 degCA with BSFC
#: +1.2 % and the charge air +10 K, 7.8e-4 at 0.25 degCA, +0.15 %; 15 % at 800 rpm: 2.4e-2 at
#: 1 degCA, turbine inlet 14 K low; the rating 7e-6 at 1 degCA; docs/design.md).
STEP_ENERGY_TOL = 1.0e-3
#: Integration scheme: "rk2" (Heun, 2 evaluations per step), "rk3" (Kutta, 3) or "rk4" (4).
#: At 1 degCA RK3 and RK4 give the same results (the figures above); Heun's RK2 does not (50 %
#: load: fuel +0.70 %, p_max -0.57 %, charge air +0.24 %). RK3 is the default: the cheapest
#: scheme converged at 1 degCA (benchmarks/bench_engine.py: about 36x real time; rk2 50x,
#: rk4 27x). Start of injection and ignition inside a step are events (cylinder.soi_event_kernel,
#: cylinder.ignition_event_kernel), so the step does not quantize the combustion timing.
SCHEME = "rk3"


def operating_line_speed(load: float, engine="man-5l16-24") -> float:
    """Engine speed [rpm] of the engine's operating line at a load fraction.

    The line is the engine file's ``[operating_line]`` (for the bundled MAN 5L16/24 the
    thesis' steady cases, section 7.1: 50 % at 952.46 rpm, 75 % at 1070.54 rpm, 100 % at
    1200 rpm), linear between its points and extended linearly beyond them.

    Parameters
    ----------
    load : float
        Fraction of the rated power. [-]
    engine : Engine or str
        The engine (name or TOML path); default the bundled MAN 5L16/24.

    Examples
    --------
    >>> operating_line_speed(0.75)
    1070.54
    """
    engine = Engine.load(engine)
    ol = getattr(engine, "operating_line", None)
    if ol is None:
        raise InputError(
            f"{engine.source}: no [operating_line] table, so there is no default speed; give "
            "speed_rpm, or add [operating_line] load_fraction = [...], speed_rpm = [...]"
        )
    x, y = np.asarray(ol.load_fraction, dtype=float), np.asarray(ol.speed_rpm, dtype=float)
    if load <= x[0]:
        return float(y[0] + (load - x[0]) * (y[1] - y[0]) / (x[1] - x[0]))
    if load >= x[-1]:
        return float(y[-1] + (load - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2]))
    return float(np.interp(load, x, y))


class _Model:
    """Packed arrays of an engine for the kernels (built once per engine)."""

    def __init__(self, engine: Engine, step_deg: float = 0.5):
        engine.require_model()
        _cyl._check_timing(engine)
        self.engine = engine
        nc = engine.engine.cylinders
        self.nc = nc
        cyl, cdt, comb, gas = _cyl.pack_cylinder(engine, 0.0)
        self.cyls = np.ascontiguousarray(np.tile(cyl, (nc, 1)))
        self.cdt, self.comb, self.gas = cdt, comb, gas
        self.offsets = np.radians(np.asarray(engine.firing_offsets_deg(), dtype=float))
        self.offsets_cos = np.cos(self.offsets)
        self.offsets_sin = np.sin(self.offsets)
        rated_speed = engine.engine.rated_speed_rpm
        fp = _fr.engine_parameters(engine, rated_speed)
        self.fparams, self.ftable = fp.params, fp.table
        cmap, tmap = _tc.turbocharger_maps(engine)
        self.cmap_obj, self.tmap_obj = cmap, tmap
        self.cmap, self.tmap = cmap.packed, tmap.packed
        self.cpar = _tc.cooler_parameters(engine)
        tc = engine.turbocharger
        sp = np.zeros(N_SP)
        sp[SYS.p_amb] = engine.ambient.pressure
        sp[SYS.t_amb] = engine.ambient.temperature
        sp[SYS.v_ir] = engine.receivers.inlet_volume
        sp[SYS.v_er] = engine.receivers.exhaust_volume
        sp[SYS.i_tc] = tc.inertia
        sp[SYS.eta_m] = tc.mechanical_efficiency
        sp[SYS.t_ref] = tc.reference_temperature
        sp[SYS.p_ref] = tc.reference_pressure
        sp[SYS.p_cc] = engine.crankshaft.crankcase_pressure
        sp[SYS.i_shaft] = engine.crankshaft.inertia
        sp[SYS.p_t_out] = engine.ambient.pressure
        sp[SYS.scheme] = SCHEMES[SCHEME]
        if sp[SYS.i_shaft] <= 0 or sp[SYS.i_tc] <= 0:
            raise InputError(
                f"{engine.source}: crankshaft and turbocharger inertias must be > 0 kg m^2"
            )
        self.sp = sp
        self.step_deg = float(step_deg)
        lo, hi = STEP_RANGE_DEG
        if not (lo <= step_deg <= hi) or abs(720.0 / step_deg - round(720.0 / step_deg)) > 1e-9:
            raise InputError(
                f"step_deg = {step_deg} must divide 720 degCA into whole steps and lie in "
                f"{lo:g}-{hi:g} degCA"
            )
        self.n_steps = int(round(720.0 / step_deg))
        self.h = math.radians(step_deg)
        self.fuel = engine.combustion.fuel
        self.lhv = _gas.fuel_properties(self.fuel).lhv
        self.f_s = gas[_gas.I_FS]
        # rated fuel per cylinder per cycle from the rated BSFC (if given) else 188 g/kWh
        bsfc = getattr(engine.engine, "bsfc_g_kWh", 188.0) * G / KWH
        p_rated = engine.engine.rated_power
        self.mf_rated = bsfc * p_rated * (120.0 / rated_speed) / nc
        gv = engine.governor
        gp = np.zeros(len(GOV))
        gp[GOV.kp] = gv.kp
        gp[GOV.ki] = gv.ki
        gp[GOV.mf_rated] = self.mf_rated
        gp[GOV.mf_max] = gv.fuel_limit_factor * self.mf_rated
        # smoke limiter: m_f <= m_air f_s / lambda_min with m_air ~ p_ir V_bdc / (R T_ir,nominal)
        g = engine.geometry
        v_bdc = g.clearance_volume + g.swept_volume
        T_nom = engine.cooler.coolant_temperature + 20.0
        gp[GOV.lim_slope] = self.f_s / gv.limiter_min_air_fuel_equivalence * v_bdc / (287.0 * T_nom)
        gp[GOV.lim_p0] = 0.0
        gp[GOV.lim_min] = gv.idle_fuel_fraction * self.mf_rated
        gp[GOV.filter] = gv.speed_filter_time_constant
        self.gov_p = gp

    # ------------------------------------------------------------------ state
    def initial_state(self, load, speed_rpm):
        """A rough start state scaled from the matching point by the load fraction."""
        eng = self.engine
        mp = _tc.matching_point(eng)
        x = max(min(load, 1.2), 0.0)
        p_amb, T_amb = self.sp[SYS.p_amb], self.sp[SYS.t_amb]
        p_ir = p_amb + (mp["charge_air_pressure"] - p_amb) * x
        p_er = p_amb + (mp["turbine_pressure_ratio"] * p_amb - p_amb) * x
        T_ir = eng.cooler.coolant_temperature + 15.0
        T_er = T_amb + (mp["turbine_inlet_temperature"] - T_amb) * (0.6 + 0.4 * x)
        n_tc = mp["tc_speed_rpm"] * (0.35 + 0.65 * x)
        gas = self.gas
        Y = np.zeros(N_HEAD + self.nc * NB)
        R_ir = _gas.props_kernel(T_ir, 0.0, gas)[0]
        phi_er = 0.4 * x
        R_er = _gas.props_kernel(T_er, phi_er, gas)[0]
        Y[HEAD.ir_m] = p_ir * self.sp[SYS.v_ir] / (R_ir * T_ir)
        Y[HEAD.ir_t] = T_ir
        Y[HEAD.er_m] = p_er * self.sp[SYS.v_er] / (R_er * T_er)
        Y[HEAD.er_t] = T_er
        Y[HEAD.er_phi] = phi_er
        Y[HEAD.wtc] = n_tc * math.pi / 30.0
        Y[HEAD.w] = speed_rpm * math.pi / 30.0
        evs = np.zeros((self.nc, _cyl.N_EV))
        g = eng.geometry
        for k in range(self.nc):
            b = N_HEAD + k * NB
            th = -self.offsets[k]  # cylinder k's angle when cylinder 1 is at 0
            V = g.clearance_volume + g.piston_area * piston_position_kernel(
                th, g.crank_radius, g.conrod_length
            )
            # closed part of the cycle (IVC..EVO): isentropic from the charge-air state at IVC;
            # gas exchange: charge-air state
            ivc = math.radians(self.cyls[k, _cyl.CYL.ivc])
            th_ivc = ivc - 4.0 * math.pi * math.ceil((ivc - th) / (4.0 * math.pi))
            V_ivc = g.clearance_volume + g.piston_area * piston_position_kernel(
                th_ivc, g.crank_radius, g.conrod_length
            )
            closed = (math.degrees(th - th_ivc)) < (
                (self.cyls[k, _cyl.CYL.evo] - self.cyls[k, _cyl.CYL.ivc]) % 720.0
            )
            T0 = T_ir * (V_ivc / V) ** 0.37 if closed else T_ir
            m0 = p_ir * V_ivc / (R_ir * T_ir) if closed else p_ir * V / (R_ir * T_ir)
            Y[b + _cyl.STATE.m] = m0
            Y[b + _cyl.STATE.T] = T0
            Y[b + _cyl.STATE.phi] = 0.0
            # event state as if IVC had just happened (Woschni reference); no injection in this
            # first, partial cycle: SOI moved to the next one
            yk = Y[b : b + _cyl.N_Y]
            T_save = yk[_cyl.STATE.T]
            m_save = yk[_cyl.STATE.m]
            yk[_cyl.STATE.T] = T_ir
            yk[_cyl.STATE.m] = p_ir * V_ivc / (R_ir * T_ir)
            _cyl.ivc_event_kernel(th_ivc, yk, self.cyls[k], self.comb, evs[k], gas)
            yk[_cyl.STATE.T] = T_save
            yk[_cyl.STATE.m] = m_save
            if evs[k, _cyl.EVENT.theta_soi] < th:
                evs[k, _cyl.EVENT.theta_soi] += 4.0 * math.pi
        return Y, evs


class EngineRun:
    """Mutable integration state of one engine: advance cycle by cycle."""

    def __init__(
        self,
        model: _Model,
        Y,
        evs,
        load: Load,
        *,
        free=False,
        setpoint=None,
        gov_state=None,
        base_fuel=0.0,
    ):
        self.m = model
        self.Y = Y
        self.evs = evs
        self.load = load
        self.sp = model.sp.copy()
        self.sp[SYS.free] = 1.0 if free else 0.0
        self.theta = 0.0
        self.lag = np.array([0.0])
        self.gov_state = (
            np.zeros(len(GOV_STATE)) if gov_state is None else np.asarray(gov_state, dtype=float)
        )
        self.setpoint = np.zeros(1) if setpoint is None else np.asarray(setpoint, dtype=float)
        # this run's governor parameters: the model's, with its base (feed-forward) fuel m_f,0
        self.gov_p = model.gov_p.copy()
        self.gov_p[GOV.mf0] = float(base_fuel)
        self.cyls = model.cyls.copy()
        self.cycle_index = 0
        n1 = model.n_steps + 1
        nc = model.nc
        self.rec_head = np.zeros((n1, N_REC_HEAD))
        self.rec_cyl = np.zeros((n1, nc, N_REC_CYL))
        self.cyc_out = np.zeros(N_CYC_SCALARS + 2 * nc)
        self._work = cycle_work(Y.shape[0], nc)
        self._scratch = dict(
            aux=np.empty((nc, _cyl.N_AUX)),
            crec=np.empty((nc, N_CREC)),
            diag=np.empty(N_D),
            inlet=np.zeros(_cyl.N_PL),
            exhaust=np.zeros(_cyl.N_PL),
            fco=np.zeros(len(_fr.COMPONENTS)),
            fout=np.zeros(len(_fr.COMPONENTS)),
            fco_speed=np.zeros(1),
        )

    def system(self) -> EngineSystem:
        """The bundle of arrays the kernels take (this run's state arrays, the model's parameters)."""
        m = self.m
        return EngineSystem(
            offsets=m.offsets,
            offsets_cos=m.offsets_cos,
            offsets_sin=m.offsets_sin,
            cyls=self.cyls,
            cdt=m.cdt,
            comb=m.comb,
            evs=self.evs,
            gas=m.gas,
            fparams=m.fparams,
            ftable=m.ftable,
            cmap=m.cmap,
            tmap=m.tmap,
            cpar=m.cpar,
            sp=self.sp,
            load_kind=self.load.kind,
            load_p=self.load.params,
            lag=self.lag,
            **self._scratch,
        )

    def cycle(self, fixed_fuel=None, record=False):
        """Run one cycle; return a dict of cycle results (and keep the crank record if asked).

        ``fixed_fuel`` [kg per cylinder per cycle] overrides the governor; None lets it act.
        """
        fixed_fuel = -1.0 if fixed_fuel is None else float(fixed_fuel)
        m = self.m
        Y0 = self.Y.copy()
        status, step, which = run_cycle_kernel(
            self.theta,
            m.n_steps,
            m.h,
            self.Y,
            self.system(),
            self._work,
            self.gov_p,
            self.gov_state,
            self.setpoint,
            float(fixed_fuel),
            bool(record),
            self.rec_head,
            self.rec_cyl,
            self.cyc_out,
        )
        if status != ST_OK:
            ang = math.degrees(self.theta + step * m.h) % 720.0
            what = {
                ST_CYL: f"cylinder {which + 1} state left the physical range",
                ST_RECEIVER: "a receiver's mass or temperature left the physical range",
                ST_SPEED: "engine speed fell to zero (stall)",
            }.get(status, "integration failed")
            raise SimulationError(
                f"engine integration diverged in cycle {self.cycle_index + 1} at {ang:.1f} degCA "
                f"of cylinder 1: {what}; check the load, fuel and engine data, or give a smaller "
                "step_deg (the explicit step limits the gas-exchange flows at low speed)"
            )
        self.theta += 4.0 * math.pi
        self.cycle_index += 1
        return self._cycle_result(Y0)

    def _cycle_result(self, Y0):
        return _res.cycle_result(self, Y0)

    def crank_table(self) -> pd.DataFrame:
        """The recorded cycle as a per-degCA table (cylinder 1 angle 0..720)."""
        return _res.crank_table(self)


#: Margin below the fuel-rack limit kept for the friction and efficiency of part-load and
#: transient running: a load within it can be met with some rack to spare. [-]
RACK_MARGIN = 0.05


def max_load_fraction(engine, speed_rpm=None) -> float:
    """The largest load fraction of the rating the fuel rack can carry (the rack rule).

    ``governor.fuel_limit_factor`` x rated fuel less :data:`RACK_MARGIN`; at a speed below the
    rating the rack limits the torque, so the power to ``fuel_limit_factor`` x speed/rated
    speed of the rating as well. [-]
    """
    engine = Engine.load(engine)
    engine.require_model()
    top = engine.governor.fuel_limit_factor - RACK_MARGIN
    if speed_rpm is not None:
        top = min(
            top, engine.governor.fuel_limit_factor * speed_rpm / engine.engine.rated_speed_rpm
        )
    return round(top, 9)  # 1.15 - 0.05 is 1.0999999999999999: the 110 % overload is deliverable


#: A load of at least this many times the rating is taken for a percentage given as the fraction
#: (50 for 50 %) and refused with the way to write it (_validate_load, engine_map).
PERCENT_LIKE_LOAD = 2.0


def _validate_load(engine, load, speed_rpm):
    try:
        load = float(load)
    except (TypeError, ValueError):
        raise InputError(
            f"load must be a number (fraction of the rated power), got {load!r}"
        ) from None
    if not math.isfinite(load) or load < 0:
        raise InputError(
            f"load must be a fraction >= 0 of the rated power (1.0 = 100 %), got {load!r}"
        )
    # Upper bound only: the rack gives fuel_limit_factor x the rated fuel per cycle, so at speed n
    # the load cannot exceed that x n/n_rated unless the BSFC fell below the rated one. Between
    # this bound and the real limit the steady driver meets the rack and says so. (The old rule,
    # factor - 0.05, refused the rated 10 % overload: 1.15 - 0.05 = 1.0999999999999999 < 1.10.)
    n_ratio = 1.0 if speed_rpm is None else max(speed_rpm / engine.engine.rated_speed_rpm, 1.0)
    over = engine.governor.fuel_limit_factor * n_ratio
    if PERCENT_LIKE_LOAD <= load <= 200.0 and load > over:  # a percentage given as the fraction
        raise InputError(
            f"load {load:g} is {load:g} x the rated power; load is a fraction (1.0 = 100 %): "
            f"for {load:g} % give {load / 100:g}"
        )
    if load > over:
        raise BeyondFuelLimitError(
            f"load {load:.2f} ({load * engine.engine.rated_power / KW:.0f} kW) is above what the engine "
            f"can deliver: the fuel rack allows {engine.governor.fuel_limit_factor:.2f} x the rated "
            f"fuel per cycle; give load <= {over:.2f}"
        )
    if speed_rpm is not None:
        if not (
            math.isfinite(speed_rpm)
            and 0.3 * engine.engine.rated_speed_rpm
            <= speed_rpm
            <= 1.2 * engine.engine.rated_speed_rpm
        ):
            raise InputError(
                f"speed {speed_rpm!r} rpm is outside 30-120 % of the rated "
                f"{engine.engine.rated_speed_rpm:g} rpm"
            )
    return load


_MODELS: dict = {}


def _model(engine: Engine, step_deg: float) -> _Model:
    key = (id(engine), step_deg)
    mdl = _MODELS.get(key)
    if mdl is None or mdl.engine is not engine:
        mdl = _Model(engine, step_deg)
        _MODELS.clear()
        _MODELS[key] = mdl
    return mdl


class _AndersonCycleMap:
    """Anderson acceleration of the steady driver's cycle map (Walker & Ni 2011).

    The fixed-point map is one engine cycle at the speed held, z -> G(z), with z the whole
    state at the cycle start that the next cycle depends on: receivers (m, T, Phi), TC speed,
    each cylinder's (m, T, Phi, ignition-delay integral, wall-heat sums since IVC), its fuel
    and wall temperatures (``cyls``), its event state (Woschni reference, combustion
    parameters, ``evs``; not the ignited flag, nor the ignition delay and trapped mass, which
    are records nothing reads back), the compressor-flow lag, and the fuel for the next inlet
    closures. The delay integral of a cylinder that has ignited enters as 0 and is not set
    back: it stops at its value in the step where it crossed 1 (between 1 and 1 plus one
    step's increment, a sawtooth of where ignition falls in its step) and nothing reads it
    until IVC resets it, so as a component of z it only made the map jump (and the history
    restart) when ignition moved across a step node; G's fuel is the driver's Newton step on the brake power with a
    slope frozen while the acceleration runs (times ``gain``), so G is stationary. With the
    residuals f_j = G(z_j) - z_j (each component relative to a scale of its kind; fractions,
    the receivers' equivalence ratios, the premixed fraction and the delay integral, by 1) of the last
    ``memory`` + 1 cycles, gamma minimises |f_k - dF gamma| (least squares, dF the differences
    of successive f) and the next cycle starts at z_(k+1) = G(z_k) - dG gamma (Anderson type
    II, no damping: H. F. Walker and P. Ni, "Anderson acceleration for fixed-point iterations",
    SIAM J. Numer. Anal. 49(4), 1715-1735, 2011, eq. 2.2 / algorithm AA). The history is
    dropped when a residual is ``restart`` times the smallest so far. Every state is carried,
    not only the slow ones: on the slow seven alone the map is not a function of them (the
    cylinders part-way through their cycles carry the last fuel and state), and the
    acceleration stalls. If a cycle from an accelerated state fails, the driver goes back to
    the cycle's plain result and continues without acceleration; so it does after
    ``patience`` accelerated cycles without convergence (low loads near surge).
    """

    def __init__(self, nc, settle=1, memory=8, restart=3.0, gain=0.5, patience=40):
        self.settle, self.memory, self.restart, self.gain = settle, memory, restart, gain
        self.patience = patience
        self.nc = nc
        self.count = 0
        self.active = False
        self.off = False
        self.z_in = None
        self.F, self.G = [], []
        self.best = None
        self.plain = None
        S = _cyl.STATE
        self.head = np.arange(HEAD.ir_m, HEAD.wtc + 1)
        blk = [S.m, S.T, S.phi, S.id, S.w_h, S.w_ht, S.w_ha, S.w_hat, S.w_a, S.w_t]
        self.nblk = len(blk)
        self.blk = np.array([N_HEAD + k * NB + i for k in range(nc) for i in blk])
        # where each cylinder's delay integral sits in run.Y[self.blk] (and in z after the head)
        self.i_id = np.array([k * len(blk) + blk.index(S.id) for k in range(nc)])
        C = _cyl.CYL
        self.cylf = np.array([C.fuel_mass, C.t_piston, C.t_head, C.t_liner])
        E = _cyl.EVENT
        records = (
            E.ignited,
            E.tau_id,
            E.m_ivc,
        )  # the flag is the run's; the others are read by no one
        self.evf = np.array([i for i in range(_cyl.N_EV) if i not in records])
        self.i_beta = int(np.flatnonzero(self.evf == E.beta)[0])
        # the events' absolute angles [rad] enter z relative to the run's angle (+4 pi per
        # cycle), so that the map is stationary; the ignition angle of a cylinder not yet
        # ignited (not used; ivc_event_kernel leaves it at absolute 0) as 0
        self.angles = np.isin(self.evf, [E.theta_ivc, E.theta_soi, E.theta_ign])
        self.i_ign = int(np.flatnonzero(self.evf == E.theta_ign)[0])

    def _ignited(self, run):
        return run.evs[:, _cyl.EVENT.ignited] > 0.5

    def _get(self, run, fuel):
        ignited = self._ignited(run)
        evs = run.evs[:, self.evf]
        evs[:, self.angles] -= run.theta
        evs[~ignited, self.i_ign] = 0.0
        blk = run.Y[self.blk]
        blk[self.i_id[ignited]] = 0.0  # frozen since ignition and read by nothing (class doc)
        return np.concatenate(
            (
                run.Y[self.head],
                blk,
                run.cyls[:, self.cylf].ravel(),
                evs.ravel(),
                run.lag,
                [fuel],
            )
        )

    def _set(self, run, z):
        i, n = 0, len(self.head)
        run.Y[self.head] = z[i : i + n]
        i, n = i + n, len(self.blk)
        frozen = self.blk[self.i_id[self._ignited(run)]]
        kept = run.Y[frozen]
        run.Y[self.blk] = z[i : i + n]
        run.Y[frozen] = kept
        i, n = i + n, self.nc * len(self.cylf)
        run.cyls[:, self.cylf] = z[i : i + n].reshape(self.nc, -1)
        i, n = i + n, self.nc * len(self.evf)
        evs = z[i : i + n].reshape(self.nc, -1).copy()
        evs[:, self.angles] += run.theta
        run.evs[:, self.evf] = evs
        run.lag[0] = z[i + n]

    def _scale(self, z):
        """Scale of each component: its value (head), the largest over the cylinders (cylinder
        fields); fractions by 1: the receivers' equivalence ratios, each cylinder's delay
        integral and premixed fraction (beta is 0 at full load and a few hundredths at part
        load, where its own value as the scale made a change of 1e-3 weigh like a 2 % change
        of the TC speed)."""
        out = np.empty_like(z)
        n = len(self.head)
        out[:n] = np.abs(z[:n])
        out[HEAD.ir_phi - HEAD.ir_m] = out[HEAD.er_phi - HEAD.ir_m] = 1.0
        i = n
        starts = []
        for w in (self.nblk, len(self.cylf), len(self.evf)):
            starts.append(i)
            n = self.nc * w
            out[i : i + n] = np.tile(np.abs(z[i : i + n]).reshape(self.nc, w).max(axis=0), self.nc)
            i += n
        out[i:] = np.abs(z[i:])
        out[starts[0] + self.i_id] = 1.0
        out[starts[2] + self.i_beta + len(self.evf) * np.arange(self.nc)] = 1.0
        return np.where(out > 0, out, 1.0)

    def _start(self, z):
        self.active = True
        self.scale = self._scale(z)
        self.z_in = z

    def begin(self, run, fuel):
        """Before the first cycle: from a neighbouring start the map is accelerated at once."""
        if self.settle == 0:
            self._start(self._get(run, fuel))

    def after_cycle(self, run, fuel):
        """Book a finished cycle (``fuel``: the driver's next fuel); set the next start state and
        return its fuel (None: the driver's own)."""
        if self.off:
            return None
        if not self.active:
            self.count += 1
            if self.count >= self.settle:
                self._start(self._get(run, fuel))
            return None
        self.count += 1
        if self.count > self.settle + self.patience:
            self.off = True  # not converged within its patience: the plain driver goes on
            return None
        fuel = self.z_in[-1] + self.gain * (fuel - self.z_in[-1])
        g = self._get(run, fuel)
        f = (g - self.z_in) / self.scale
        gs = g / self.scale
        nf = float(np.linalg.norm(f))
        if self.best is not None and nf > self.restart * self.best:
            self.F, self.G = [], []
        self.best = nf if self.best is None else min(self.best, nf)
        self.F.append(f)
        self.G.append(gs)
        if len(self.F) > self.memory + 1:
            del self.F[0], self.G[0]
        z_new = g
        if len(self.F) >= 2:
            dF = np.diff(np.array(self.F), axis=0).T
            dG = np.diff(np.array(self.G), axis=0).T
            gam = np.linalg.lstsq(dF, f, rcond=1e-12)[0]
            z_new = (gs - dG @ gam) * self.scale
            z_new[-1] = max(z_new[-1], 0.0)
        self.plain = (g, run.Y.copy(), run.cyls.copy(), run.evs.copy(), run.lag.copy())
        self._set(run, z_new)
        self.z_in = z_new
        return float(z_new[-1])

    def restore_plain(self, run):
        """Put the run back at the end of the last computed cycle (undo the extrapolation)."""
        g, Y, cyls, evs, lag = self.plain
        run.Y[:], run.cyls[:], run.evs[:], run.lag[:] = Y, cyls, evs, lag
        return float(g[-1])

    def end(self, run):
        """Before the recorded cycle: put the run back at the last computed cycle where it stands
        at an extrapolated state (after the last cycle ``after_cycle`` extrapolated unless it had
        not started, had no plain cycle yet, or was switched off, and ``fall_back`` restored)."""
        if self.active and not self.off and self.plain is not None:
            self.restore_plain(run)

    def fall_back(self, run):
        """The cycle from the accelerated state failed: back to the last plain cycle's result,
        no more acceleration. Returns that cycle's next fuel."""
        self.off = True
        return self.restore_plain(run)


def simulate_steady(
    engine,
    load=1.0,
    speed_rpm=None,
    *,
    step_deg=None,
    max_cycles=150,
    tol=1.0e-4,
    window=None,
    start=None,
    progress=False,
    accelerate=True,
):
    """Run the engine at a fixed speed and load to cyclic convergence.

    The speed is held (test-bed dynamometer); each cycle the fuel per cylinder is corrected
    so that the brake power meets ``load`` x rated power. Converged when brake power,
    TC speed, receiver pressures and temperatures and the fuel change by less than ``tol``
    (relative, max - min) over the last ``window`` cycles.

    Parameters
    ----------
    engine : Engine or str
        Engine with all thermodynamic tables (name or TOML path).
    load : float
        Fraction of the rated power absorbed by the load. [-]
    speed_rpm : float, optional
        Engine speed [rpm]; default: the engine file's operating line at this load
        (:func:`operating_line_speed`).
    step_deg : float, optional
        Integration step in crank angle [deg]; default :data:`DEFAULT_STEP_DEG`, halved up to
        :data:`DEFAULT_STEP_HALVINGS` times (each finer run starting from the coarser one's
        state) while the integration diverges at it (the explicit Runge-Kutta step is limited
        by the gas-exchange flows in the small clearance volume during the valve overlap, and
        at low speed one degree is a longer time), finds no periodic state within
        ``max_cycles``, or its energy error, the energy the cylinders' conservative step
        correction moves in a cycle, exceeds :data:`STEP_ENERGY_TOL` of the fuel energy (low
        speed and low load; ``balances['energy_step_correction']``). A step given here is kept,
        with a warning if its energy error exceeds that. The result's ``step_deg`` says which
        step ran.
    max_cycles : int
        Give up (result flagged not converged) after this many cycles. A point where the fuel
        rack or the charge-air limiter holds the brake power short of the load ends earlier,
        once its cycle repeats at the limit (flagged not converged; ``SteadyResult.cause``
        and the warning name the limit; the half step is not tried).
    tol : float
        Relative change (max - min over the window) below which a cycle counts as repeated.
    window : int, optional
        Cycles of that test: default 3 while the accelerator runs, 5 for the plain iteration
        (``accelerate=False``, or after the accelerator hands over to it). The plain fixed-point
        iteration has a slow mode (the turbocharger, contracting by about 0.92 per cycle), so
        a short window could stop on a small change per cycle far from the periodic state;
        the accelerated iteration has no such mode, and with 3 cycles it stays within
        0.002 % of a 1e-7 reference at 50/75/100 %, cold and warm (with 5: 0.0001 %; the
        plain driver with 5: 0.04 %), docs/design.md "Periodic steady state".
    start : SteadyResult, optional
        Start from this result's state instead of the default start.
    progress : bool
        Show a tqdm progress bar over cycles.
    accelerate : bool
        Anderson acceleration of the cycle map (default; :class:`_AndersonCycleMap`,
        docs/design.md "Periodic steady state"): from a neighbouring ``start`` 14-16 cycles
        instead of 45-54, from the default start 16-19 instead of 29-61, within 0.002 % of
        a 1e-7 reference (the plain driver: 0.04-0.23 %). A ``start`` also scales its fuel by the
        load and speed (fuel per cycle ~ power / speed). A cycle that fails from an
        accelerated state is dropped (not in ``cycle``) and the plain cycles go on from the
        last one. False: the plain fixed-point iteration (secant step on the fuel only).

    Returns
    -------
    SteadyResult
    """
    # the user's step as given; the default one, halved (at most twice) where it diverges, finds
    # no periodic state, or moves more than STEP_ENERGY_TOL of the fuel energy in the cylinders'
    # conservative step correction (docs/design.md "Periodic steady state")
    import warnings

    from .sweeps import FUEL_LIMIT_CAUSES

    _check_run_options(
        "simulate_steady", step_deg, start, max_cycles=max_cycles, tol=tol, window=window
    )
    engine = Engine.load(engine)  # once for every step tried
    engine.require_model()
    if step_deg is not None:
        steps = [step_deg]
    else:
        steps = [DEFAULT_STEP_DEG / 2.0**i for i in range(DEFAULT_STEP_HALVINGS + 1)]
    first_failure = None  # (step, error) of a step that diverged
    spent = 0  # cycles of the coarser runs this point went through
    for step in steps:
        last = step == steps[-1]
        try:
            with warnings.catch_warnings(record=not last) as caught:
                if not last:  # held back until this step's result is the one returned
                    warnings.simplefilter("always")
                res = _simulate_steady_at_step(
                    engine,
                    load,
                    speed_rpm,
                    step,
                    max_cycles,
                    tol,
                    window,
                    start,
                    progress,
                    accelerate,
                )
        except SimulationError as err:
            if last or "diverged" not in str(err):
                if first_failure is not None:
                    raise SimulationError(
                        f"{err} (at {first_failure[0]:g} degCA: {first_failure[1]})"
                    ) from None
                raise
            if first_failure is None:
                first_failure = (step, err)
            continue
        fix = res.balances["energy_step_correction"]
        accurate = not fix > STEP_ENERGY_TOL  # NaN without fuel: nothing burns, nothing to judge
        # a point held by a fuel limit is the engine's own: a smaller step would not reach it
        ended = res.converged or res.cause.startswith(FUEL_LIMIT_CAUSES)
        if (ended and accurate) or last:
            for w in caught or ():
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            res.cycles_all_steps = spent + res.cycles_to_converge
            if not accurate:
                warnings.warn(
                    f"simulate_steady: at {step:g} degCA the cylinders' step correction moved "
                    f"{fix:.1e} of the fuel energy (> {STEP_ENERGY_TOL:g}): the step is too coarse "
                    "for this point (measured: BSFC off by up to 2 %, gas temperatures by tens of K; "
                    "docs/design.md); give a smaller step_deg",
                    stacklevel=2,
                )
            return res
        spent += res.cycles_to_converge
        if ended:
            start = res  # the finer step starts from this state (a few cycles instead of ~20)


def _check_run_options(where, step_deg, start, max_cycles=None, tol=None, window=None):
    """One-line errors for the drivers' options: the step a number > 0 (its range and that it
    divides 720 degCA: :class:`_Model`), the start a SteadyResult, ``max_cycles`` and
    ``window`` whole numbers >= 1, ``tol`` > 0 (None: not given, not checked)."""
    if step_deg is not None:
        _validate.numbers(where, step_deg=step_deg)
    if start is not None and not isinstance(start, SteadyResult):
        raise InputError(
            f"{where}: start must be a SteadyResult (from simulate_steady), got {type(start).__name__}"
        )
    for name, count in (("max_cycles", max_cycles), ("window", window)):
        if count is not None:
            _validate.whole_numbers(where, **{name: count})
            if count < 1:
                raise InputError(f"{where}: {name} must be >= 1, got {count!r}")
    if tol is not None:
        _validate.numbers(where, tol=tol)


def _simulate_steady_at_step(
    engine, load, speed_rpm, step_deg, max_cycles, tol, window, start, progress, accelerate
):
    """:func:`simulate_steady` at one integration step [deg]."""
    step_deg = float(step_deg)
    load = _validate_load(engine, load, speed_rpm)
    if speed_rpm is None:
        speed_rpm = operating_line_speed(load, engine)
    speed_rpm = float(speed_rpm)
    mdl = _model(engine, step_deg)
    if start is not None:
        st = start._state
        Y, evs = st["Y"].copy(), st["evs"].copy()
        Y[HEAD.w] = speed_rpm * math.pi / 30.0
        fuel = st["fuel"]
        if accelerate and start.load > 0:
            # the start's brake efficiency at this load and speed: fuel per cycle ~ P / n
            fuel *= load / start.load * start.speed_rpm / speed_rpm
    else:
        Y, evs = mdl.initial_state(load, speed_rpm)
        fuel = None
    p_target = load * engine.engine.rated_power
    # the brake power's scale in the convergence test: the load, but at least 1 % of the rated
    # power (at no load the test asked |P| < 1e-4 W, which the idling engine never met)
    p_scale = max(p_target, 0.01 * engine.engine.rated_power)
    run = EngineRun(mdl, Y, evs, Load.power(p_target, speed_rpm))
    if start is not None:
        run.cyls[:, _cyl.CYL.fuel_mass] = start._state["cyls"][:, _cyl.CYL.fuel_mass]
        run.theta = start._state["theta"]
        run.lag = start._state["lag"].copy()
    t_cycle = 120.0 / speed_rpm
    eta_guess = 0.42
    if fuel is None:
        fuel = max(p_target * t_cycle / (eta_guess * mdl.lhv * mdl.nc), 0.05 * mdl.mf_rated)
    hist = []
    converged = False
    bar = _progress(max_cycles, "steady cycles", progress)
    keys = (
        "brake_power_kW",
        "tc_speed_rpm",
        "charge_air_pressure_bar",
        "charge_air_temperature_C",
        "exhaust_receiver_pressure_bar",
        "exhaust_receiver_temperature_C",
        "fuel_per_cycle_mg",
    )
    slope = eta_guess * mdl.lhv * mdl.nc / t_cycle  # dP/dm_f estimate [W/kg]
    slope0 = slope
    prev = None
    held = 0  # consecutive cycles with the fuel held by the rack or the charge-air limiter
    # from the default start one plain cycle first (the start state is far off)
    acc = _AndersonCycleMap(mdl.nc, settle=0 if start is not None else 1) if accelerate else None
    Y_before_last = run.Y.copy()
    if acc is not None:
        acc.begin(run, fuel)
    for _ in range(max_cycles):
        Y_before_last = run.Y.copy()
        try:
            res = run.cycle(fixed_fuel=fuel, record=False)
        except SimulationError:
            if acc is None or acc.off or acc.plain is None:
                raise
            fuel = acc.fall_back(run)
            continue
        hist.append(res)
        if bar is not None:
            bar.update(1)
        # secant update of the power-vs-fuel slope, then Newton step on the fuel
        # (frozen while the acceleration runs: its cycle map must be stationary)
        if (
            (acc is None or acc.off or not acc.active)
            and prev is not None
            and abs(res["fuel_per_cycle_mg"] - prev["fuel_per_cycle_mg"]) > 1e-3
        ):
            s_new = (
                (res["brake_power_kW"] - prev["brake_power_kW"])
                * KW
                / ((res["fuel_per_cycle_mg"] - prev["fuel_per_cycle_mg"]) * MG)
            )
            # bounded by the first estimate, not the last one: against the last, noise in the
            # power ratcheted the slope up by 3x per update until the fuel no longer moved
            if 0.3 * slope0 < s_new < 3.0 * slope0:
                slope = s_new
        prev = res
        # the charge-air (smoke) limiter of the governor applies here too: never richer than lambda_min
        fuel_lim = fuel_limit_kernel(res["charge_air_pressure_bar"] * BAR, mdl.gov_p)
        fuel_want = fuel + (p_target - res["brake_power_kW"] * KW) / slope
        fuel = min(max(fuel_want, 0.0), fuel_lim)
        held = held + 1 if fuel_want > fuel_lim and res["brake_power_kW"] * KW < p_target else 0
        if acc is not None:
            f_acc = acc.after_cycle(run, fuel)
            if f_acc is not None:
                fuel = min(f_acc, fuel_lim)
                acc.z_in[-1] = fuel  # the fuel that runs, also where the limiter cuts it
        # the short window only while the accelerator runs; the plain iteration (or the
        # accelerator's fall-back to it) keeps 5 cycles against its slow mode
        w = window if window is not None else (3 if acc is not None and not acc.off else 5)
        if len(hist) >= w + 1:
            last = hist[-w:]
            ok = True
            for k in keys:
                v = np.array([h[k] for h in last])
                # temperatures relative to their absolute value: a 40 degC charge air held to 1e-4
                # of 40 (4 mK) never passed where the cycle repeats to a few mK with period 2
                if k.endswith("_C"):
                    scale = v.mean() + 273.15
                elif k == "brake_power_kW":
                    scale = p_scale / KW
                else:
                    scale = max(abs(v.mean()), 1e-9)
                if (v.max() - v.min()) / scale > tol:
                    ok = False
                    break
            if ok and abs(res["brake_power_kW"] * KW - p_target) / p_scale < tol:
                converged = True
                break
            if ok and held > w:
                # periodic with the fuel held by a limit, short of the load: the engine cannot
                # deliver it here; more cycles would not change the state (flagged not
                # converged, the cause in the warning and SteadyResult.cause)
                break
    # one more cycle at the converged fuel, recorded. It continues the last computed cycle, not
    # the accelerator's extrapolation from it: at a limit or near surge the extrapolated state can
    # lie off the periodic orbit (at 50 % and 500 rpm, held by the charge-air limiter, it put the
    # TC 58 rpm above the repeating cycles, and the point was then classified as surging)
    if acc is not None:
        acc.end(run)
    Y_before_last = run.Y.copy()
    res = run.cycle(fixed_fuel=hist[-1]["fuel_per_cycle_mg"] * MG, record=True)
    hist.append(res)
    if bar is not None:
        bar.update(1)
        bar.close()
    cycle = pd.DataFrame([_public(h) for h in hist]).set_index("cycle")
    crank = run.crank_table()
    summary = _summary_frame(res, mdl, len(hist), converged, crank)
    bal = _balances(res, Y_before_last, run.Y, mdl)
    state = dict(
        Y=run.Y.copy(),
        evs=run.evs.copy(),
        cyls=run.cyls.copy(),
        theta=run.theta,
        lag=run.lag.copy(),
        fuel=res["fuel_per_cycle_mg"] * MG,
    )
    result = SteadyResult(
        engine, load, speed_rpm, crank, cycle, summary, bal, converged, state, mdl
    )
    if not converged:
        import warnings

        warnings.warn(
            f"simulate_steady: load {load:.2f} at {speed_rpm:.1f} rpm not converged to {tol:g} "
            f"within {len(hist)} cycles, flagged converged=False: {result.cause}",
            stacklevel=3,
        )
    return result


def _progress(total, desc, show):
    if not show:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="cycle", leave=False)


class Scenario:
    """A load and governor schedule for :func:`simulate`.

    Parameters
    ----------
    load : Load
        The load on the crankshaft (:class:`enginelab.crankshaft.Load`), times relative to the
        scenario start. [N m]
    setpoint : float or list of (time [s], speed [rpm])
        Governor speed set-point: a constant or a piecewise-linear schedule.
    duration_s : float
        Simulated time. [s]
    name : str
    """

    def __init__(self, load: Load, setpoint, duration_s: float, name: str = "scenario"):
        if not isinstance(load, Load):
            raise InputError(
                "Scenario load must be an enginelab.crankshaft.Load (constant, power, propeller, schedule)"
            )
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise InputError(f"Scenario duration_s must be > 0 s, got {duration_s!r}")
        if np.isscalar(setpoint):
            pts = [(0.0, float(setpoint))]
        else:
            pts = [(float(t), float(n)) for t, n in setpoint]
        if any(n <= 0 for _, n in pts) or any(b[0] < a[0] for a, b in zip(pts, pts[1:])):
            raise InputError("Scenario setpoint needs speeds > 0 rpm at increasing times")
        self.load = load
        self.setpoint = pts
        self.duration_s = float(duration_s)
        self.name = name

    @classmethod
    def load_step(
        cls,
        engine,
        start,
        load_after,
        *,
        t_step_s,
        duration_s,
        speed_after_rpm=None,
        setpoint_ramp_s=0.0,
        name=None,
    ) -> Scenario:
        """A load step from a steady state: the scenario of the thesis' transients.

        The load torque is that of ``start`` (its load fraction of the rated power at its speed)
        until ``t_step_s``, then within 0.1 ms the torque of ``load_after`` x rated power at
        ``speed_after_rpm``. The governor's set-point stays at the start speed until the step,
        then ramps linearly to ``speed_after_rpm`` over ``setpoint_ramp_s``.

        Parameters
        ----------
        engine : Engine or str
        start : SteadyResult
            The state before the step (its ``load`` and ``speed_rpm``).
        load_after : float
            Fraction of the rated power after the step. [-]
        t_step_s, duration_s : float
            Time of the step and of the end of the scenario. [s]
        speed_after_rpm : float, optional
            Speed (and set-point) after the step [rpm]; default the start speed.
        setpoint_ramp_s : float
            Duration of the set-point ramp. [s]
        name : str, optional
        """
        engine = Engine.load(engine)
        n0 = start.speed_rpm
        n1 = n0 if speed_after_rpm is None else float(speed_after_rpm)
        w0 = n0 * math.pi / 30
        w1 = n1 * math.pi / 30
        tq0 = start.load * engine.engine.rated_power / w0
        tq1 = load_after * engine.engine.rated_power / w1
        t0 = t_step_s
        load = Load.schedule([0.0, t0, t0 + 1e-4, duration_s + 1.0], [tq0, tq0, tq1, tq1])
        setpoint = [(0.0, n0), (t0, n0), (t0 + setpoint_ramp_s, n1)]
        if name is None:
            name = f"{100 * start.load:.0f} -> {100 * load_after:.0f} %"
        return cls(load, setpoint, duration_s, name=name)

    def packed_setpoint(self):
        t = [p[0] for p in self.setpoint]
        w = [p[1] * math.pi / 30.0 for p in self.setpoint]
        return np.array([len(t), *t, *w], dtype=float)


def simulate(
    engine,
    scenario: Scenario,
    *,
    start=None,
    step_deg=None,
    record="first-last",
    progress=True,
    stop=None,
    fixed_fuel=None,
):
    """Run a load/governor schedule with the crankshaft free and the governor acting.

    Parameters
    ----------
    engine : Engine or str
    scenario : Scenario
        Load and set-point schedule, duration.
    start : SteadyResult, optional
        Initial state (default: the steady state at the scenario's initial load torque and
        set-point speed).
    step_deg : float, optional
        Integration step [deg]; default the step of ``start`` (whose state is periodic at that
        step: :func:`simulate_steady` may have halved it, and at another step the run would
        first drift to that step's periodic state), else :data:`DEFAULT_STEP_DEG`.
    record : "first-last", "all", "none" or a list of cycle numbers
        Which cycles get a per-degCA table in ``result.crank``.
    progress : bool
        tqdm progress bar over cycles.
    stop : callable, optional
        ``stop(cycle_row: dict) -> bool``; ends the run early when it returns True.
    fixed_fuel : float, optional
        Fuel per cylinder per cycle [kg] instead of the governor (0 = fuel cut, for run-downs).

    Returns
    -------
    TransientResult
    """
    engine = Engine.load(engine)
    engine.require_model()
    if not isinstance(scenario, Scenario):
        raise InputError("simulate needs a Scenario (enginelab.engine_model.Scenario)")
    _check_run_options("simulate", step_deg, start)
    if step_deg is None:
        step_deg = start.step_deg if start is not None else DEFAULT_STEP_DEG
    step_deg = float(step_deg)
    mdl = _model(engine, step_deg)
    n0 = scenario.setpoint[0][1]
    if start is None:
        p0 = scenario.load.torque(0.0, n0 * math.pi / 30.0) * n0 * math.pi / 30.0
        start = simulate_steady(
            engine, load=p0 / engine.engine.rated_power, speed_rpm=n0, step_deg=step_deg
        )
    st = start._state
    Y = st["Y"].copy()
    Y[HEAD.t] = 0.0
    fuel0 = st["fuel"]
    gov = np.zeros(len(GOV_STATE))
    # the start fuel is the governor's base fuel m_f,0: with no speed error it holds the start
    # point, integral 0 (governor.py); the filter starts at the held speed
    gov[GOV_STATE.fuel] = fuel0
    gov[GOV_STATE.speed] = start.speed_rpm * math.pi / 30.0
    # The steady state was computed at a held speed; with the crankshaft free the speed swings
    # within the cycle (five firings), and the cycle-mean speed of a free cycle started at the
    # held speed sits above it. Shift the start speed so that the free cycle's mean speed equals
    # the held one (one trial cycle at the steady fuel, then restart from the steady state).
    trial = EngineRun(
        mdl,
        Y.copy(),
        st["evs"].copy(),
        scenario.load,
        free=True,
        setpoint=scenario.packed_setpoint(),
        gov_state=gov.copy(),
        base_fuel=fuel0,
    )
    trial.cyls[:, _cyl.CYL.fuel_mass] = st["cyls"][:, _cyl.CYL.fuel_mass]
    trial.theta = st["theta"]
    trial.lag = st["lag"].copy()
    r0 = trial.cycle(fixed_fuel=fuel0)
    Y[HEAD.w] -= (r0["speed_rpm"] - start.speed_rpm) * math.pi / 30.0
    initial_speed_rpm = Y[HEAD.w] * 30.0 / math.pi
    run = EngineRun(
        mdl,
        Y,
        st["evs"].copy(),
        scenario.load,
        free=True,
        setpoint=scenario.packed_setpoint(),
        gov_state=gov,
        base_fuel=fuel0,
    )
    run.cyls[:, _cyl.CYL.fuel_mass] = st["cyls"][
        :, _cyl.CYL.fuel_mass
    ]  # this engine's parameters, the start's fuel
    run.theta = st["theta"]
    run.lag = st["lag"].copy()
    n_est = int(math.ceil(scenario.duration_s / (120.0 / n0))) + 1
    bar = _progress(n_est, scenario.name, progress)
    rows = []
    crank = {}
    c = 0
    while True:
        c += 1
        table = (
            record == "all"
            or (record == "first-last" and c == 1)
            or (isinstance(record, (list, tuple, set)) and c in record)
        )
        # "first-last": which cycle is the last is known only after it ran, so every cycle is
        # recorded into the run's buffers (cheap writes) and the last one is tabulated at the end
        res = run.cycle(fixed_fuel=fixed_fuel, record=table or record == "first-last")
        res["cycle"] = c
        row = _public(res)
        row["time_s"] = res["time_s"]
        n_set = np.interp(
            res["time_s"], [p[0] for p in scenario.setpoint], [p[1] for p in scenario.setpoint]
        )
        row["speed_setpoint_rpm"] = float(n_set)
        rows.append(row)
        if table:
            crank[c] = run.crank_table()
        if bar is not None:
            bar.update(1)
        if res["time_s"] >= scenario.duration_s or (stop is not None and stop(row)):
            break
        if c > 50 * n_est:
            break
    if record == "first-last" and c not in crank:
        crank[c] = run.crank_table()
    if bar is not None:
        bar.close()
    cyc = pd.DataFrame(rows).set_index("cycle")
    out = TransientResult(engine, scenario, cyc, crank, start)
    out.initial_speed_rpm = initial_speed_rpm
    out.step_deg = step_deg
    return out
