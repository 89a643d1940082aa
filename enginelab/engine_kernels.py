"""Kernels of the whole-engine model: named layouts, the system right-hand side, one cycle.

The layer below :mod:`enginelab.engine_model` (drivers) and :mod:`enginelab.engine_results`
(result tables and plots). Every equation here is a call to the kernel that owns it:

* each cylinder: :func:`enginelab.cylinder.cylinder_rhs_kernel` at its own crank angle;
* the receivers' plenum state: :func:`enginelab.cylinder.plenum_from_props_kernel`; their
  (m, T, Phi) balances: :func:`enginelab.gas.phi_rate_kernel`,
  :func:`enginelab.gas.temperature_rate_kernel` (the cylinder's balances with dV = 0);
* compressor, cooler (pressure drop :func:`enginelab.turbo.cooler_pressure_drop_kernel`),
  turbine and TC shaft: :mod:`enginelab.turbo`;
* gas torque, load, crankshaft: :mod:`enginelab.crankshaft`; friction:
  :func:`enginelab.friction.components_kernel`;
* governor: :func:`enginelab.governor.governor_step_kernel`;
* SOI, ignition and IVC events: :func:`enginelab.cylinder.step_events_kernel`;
* the Runge-Kutta step: :func:`enginelab.rk.stepper`.

State vector Y = [HEAD, cylinder block 1, ..., cylinder block n]; a block is the cylinder's
:data:`enginelab.cylinder.STATE` followed by its gas work and six friction works (:data:`BLOCK`).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from . import cylinder as _cyl
from . import friction as _fr
from . import gas as _gas
from . import turbo as _tc
from ._jit import kernel
from ._layout import layout
from .crankshaft import (
    gas_torque_kernel,
    load_torque_kernel,
    schedule_value_kernel,
    shaft_acceleration_kernel,
)
from .governor import GOV_STATE, governor_step_kernel
from .rk import stepper

STATE = _cyl.STATE
N_FR = len(_fr.COMPONENTS)  # six Rezeka-Henein components

# ----------------------------------------------------------------------- named layouts
#: Engine-level part of the state vector (receivers, shafts, time, cycle accumulators).
HEAD = layout(
    "EngineHead",
    [
        ("ir_m", "inlet receiver mass [kg]"),
        ("ir_t", "inlet receiver temperature [K]"),
        ("ir_phi", "inlet receiver equivalence ratio [-]"),
        ("er_m", "exhaust receiver mass [kg]"),
        ("er_t", "exhaust receiver temperature [K]"),
        ("er_phi", "exhaust receiver equivalence ratio [-]"),
        ("wtc", "turbocharger angular speed [rad/s]"),
        ("w", "crankshaft angular speed [rad/s]"),
        ("t", "time [s]"),
        ("a_wload", "accumulated load work [J]"),
        ("a_mc", "accumulated compressor mass [kg]"),
        ("a_mt", "accumulated turbine mass [kg]"),
        ("a_hc", "accumulated enthalpy into the inlet receiver from the cooler [J]"),
        ("a_ht", "accumulated enthalpy out of the exhaust receiver to the turbine [J]"),
        ("a_pc", "accumulated compressor work [J]"),
        ("a_pt", "accumulated turbine work [J]"),
        ("a_fbt", "accumulated burned-fuel mass out through the turbine [kg]"),
        ("a_sm", "accumulated surge margin x dtheta [rad]"),
        ("a_t4", "accumulated turbine-outlet temperature x mass [K kg]"),
        ("a_tc2", "accumulated cooler-outlet temperature x mass [K kg]"),
    ],
)
N_HEAD = len(HEAD)

#: One cylinder's block of the state vector: its cylinder state, then gas and friction work.
BLOCK = layout(
    "EngineCylinderBlock",
    [
        *((f, getattr(type(STATE), f).__doc__) for f in STATE._fields),
        ("wgas", "accumulated gas work (p - p_cc) dV [J]"),
        *((f"fr{i}", f"accumulated work of friction component {i} [J]") for i in range(N_FR)),
    ],
)
NB = len(BLOCK)

#: System parameters of the engine.
SYS = layout(
    "EngineSystemParams",
    [
        ("p_amb", "ambient pressure [Pa]"),
        ("t_amb", "ambient temperature [K]"),
        ("v_ir", "inlet receiver volume [m^3]"),
        ("v_er", "exhaust receiver volume [m^3]"),
        ("i_tc", "turbocharger inertia [kg m^2]"),
        ("eta_m", "turbocharger mechanical efficiency [-]"),
        ("t_ref", "map reference temperature [K]"),
        ("p_ref", "map reference pressure [Pa]"),
        ("p_cc", "crankcase pressure [Pa]"),
        ("i_shaft", "crankshaft inertia [kg m^2]"),
        ("free", "1: crankshaft free (transient), 0: speed held"),
        ("p_t_out", "turbine outlet pressure [Pa]"),
        ("scheme", "Runge-Kutta scheme code (enginelab.rk.SCHEMES)"),
    ],
)
N_SP = len(SYS)

#: Engine-level diagnostics written by every right-hand-side evaluation.
DIAG = layout(
    "EngineDiagnostics",
    [
        ("mc", "compressor mass flow [kg/s]"),
        ("sm", "surge margin [-]"),
        ("t2", "compressor outlet temperature [K]"),
        ("tc", "cooler outlet temperature [K]"),
        ("pc", "compressor outlet pressure [Pa]"),
        ("mt", "turbine mass flow [kg/s]"),
        ("t4", "turbine outlet temperature [K]"),
        ("eta_c", "compressor efficiency [-]"),
        ("eta_t", "turbine efficiency [-]"),
        ("tq_gas", "engine gas torque [N m]"),
        ("tq_fr", "engine friction torque [N m]"),
        ("tq_load", "load torque [N m]"),
        ("pwr_c", "compressor power [W]"),
        ("pwr_t", "turbine power [W]"),
        ("pir", "inlet receiver pressure [Pa]"),
        ("per", "exhaust receiver pressure [Pa]"),
    ],
)
N_D = len(DIAG)

#: Per-cylinder outputs of a right-hand-side evaluation besides the cylinder's AUX.
CREC = layout(
    "EngineCylinderTorques",
    [
        ("tq_gas", "gas torque [N m]"),
        *((f"fr{i}", f"torque of friction component {i} [N m]") for i in range(N_FR)),
    ],
)
N_CREC = len(CREC)

#: Recorded engine-level columns of the crank-angle table.
REC = layout(
    "EngineRecord",
    [
        ("theta", "crank angle of cylinder 1 [rad]"),
        ("time", "time [s]"),
        ("speed", "crankshaft speed [rad/s]"),
        ("tc", "turbocharger speed [rad/s]"),
        ("pir", "inlet receiver pressure [Pa]"),
        ("tir", "inlet receiver temperature [K]"),
        ("per", "exhaust receiver pressure [Pa]"),
        ("ter", "exhaust receiver temperature [K]"),
        ("mc", "compressor mass flow [kg/s]"),
        ("mt", "turbine mass flow [kg/s]"),
        ("sm", "surge margin [-]"),
        ("tqg", "engine gas torque [N m]"),
        ("tqf", "engine friction torque [N m]"),
        ("tql", "load torque [N m]"),
    ],
)
N_REC_HEAD = len(REC)

#: Recorded per-cylinder columns of the crank-angle table.
REC_CYL = layout(
    "EngineCylinderRecord",
    [
        ("p", "pressure [Pa]"),
        ("T", "temperature [K]"),
        ("V", "volume [m^3]"),
        ("m", "mass [kg]"),
        ("phi", "equivalence ratio [-]"),
        ("min", "inlet valve mass flow, + in [kg/s]"),
        ("mex", "exhaust valve mass flow, + in [kg/s]"),
        ("hrr", "heat-release rate [W]"),
        ("qw", "wall heat flow [W]"),
        ("tqg", "gas torque [N m]"),
        *((f"fr{i}", f"torque of friction component {i} [N m]") for i in range(N_FR)),
    ],
)
N_REC_CYL = len(REC_CYL)

#: Per-cycle scalars written by :func:`run_cycle_kernel` (then p_max and its angle per cylinder).
CYCLE = layout(
    "EngineCycleScalars",
    [
        ("cycle_time", "duration of the cycle [s]"),
        ("p_ir_mean", "mean inlet receiver pressure [Pa]"),
        ("p_er_mean", "mean exhaust receiver pressure [Pa]"),
        ("surge_margin_min", "smallest surge margin [-]"),
        ("fuel_mean", "mean fuel per cylinder per cycle set at the IVCs [kg]"),
        ("limiter", "1.0 if the governor's limiter acted in the cycle"),
        ("p2_mean", "mean compressor outlet pressure [Pa]"),
        ("eta_c_mean", "mean compressor efficiency [-]"),
        ("eta_t_mean", "mean turbine efficiency [-]"),
        ("T_ir_mean", "mean inlet receiver temperature [K]"),
        ("energy_fix", "energy the cylinders' conservative step correction moved, summed [J]"),
    ],
)
CYCLE_FIELDS = CYCLE._fields
N_CYC_SCALARS = len(CYCLE)

ST_OK = 0
ST_CYL = 1
ST_RECEIVER = 2
ST_TC = 3
ST_SPEED = 4

#: The bundle the system right-hand side takes: packed parameters (shared by a model) and the
#: run's mutable arrays and scratch (no allocation inside the time loop).
EngineSystem = namedtuple(
    "EngineSystem",
    [
        "offsets",  # firing offsets of the cylinders [rad]
        "offsets_cos",  # their cosines [-]
        "offsets_sin",  # their sines [-]
        "cyls",  # (n_cyl, cylinder.N_CY) packed cylinder parameters (fuel per cycle varies)
        "cdt",  # valve C_d tables
        "comb",  # combustion parameters
        "evs",  # (n_cyl, cylinder.N_EV) event states
        "gas",  # gas coefficients
        "fparams",  # friction parameters
        "ftable",  # friction speed table
        "cmap",  # packed compressor map
        "tmap",  # packed turbine map
        "cpar",  # cooler parameters (turbo.COOLER)
        "sp",  # system parameters (SYS)
        "load_kind",  # crankshaft load model code
        "load_p",  # its parameters
        "lag",  # [lagged compressor flow [kg/s]] for the cooler pressure drop
        "aux",  # (n_cyl, cylinder.N_AUX) scratch/outputs
        "crec",  # (n_cyl, N_CREC) scratch/outputs
        "diag",  # (N_D,) diagnostics
        "inlet",  # plenum state of the inlet receiver (cylinder.PLENUM)
        "exhaust",  # plenum state of the exhaust receiver
        "fco",  # the six friction coefficients C_i at the cached speed
        "fout",  # the six friction torques of one cylinder
        "fco_speed",  # [speed of the cached fco [rad/s]]
    ],
)


@kernel
def system_rhs_kernel(theta1, Y, S, dY):
    """Time derivatives dY/dt of the whole-engine state Y at crank angle theta1 of cylinder 1 [rad].

    ``S`` is the :data:`EngineSystem` bundle; its ``aux``, ``crec`` and ``diag`` receive the
    per-cylinder and engine-level outputs. Returns the crankshaft speed of Y [rad/s] (the
    contract of :func:`enginelab.rk.stepper`).
    """
    sp = S.sp
    cyls = S.cyls
    nc = cyls.shape[0]
    omega = Y[HEAD.w]
    w_tc = Y[HEAD.wtc]
    p_cc = sp[SYS.p_cc]
    m_ir = Y[HEAD.ir_m]
    T_ir = Y[HEAD.ir_t]
    phi_ir = Y[HEAD.ir_phi]
    m_er = Y[HEAD.er_m]
    T_er = Y[HEAD.er_t]
    phi_er = Y[HEAD.er_phi]
    inlet = S.inlet
    exhaust = S.exhaust
    fco = S.fco
    fout = S.fout
    aux = S.aux
    crec = S.crec
    gas = S.gas
    # receiver properties, evaluated once per call: plenum states (p = m R T / V) and balances
    f_s = gas[_gas.I_FS]
    R_ir, cp_ir, cv_ir, h_ir, u_ir, dudT_ir, dudphi_ir, dRdphi_ir = _gas.props_kernel(
        T_ir, phi_ir, gas
    )
    R_er, cp_er, cv_er, h_er, u_er, dudT_er, dudphi_er, dRdphi_er = _gas.props_kernel(
        T_er, phi_er, gas
    )
    p_ir = m_ir * R_ir * T_ir / sp[SYS.v_ir]
    p_er = m_er * R_er * T_er / sp[SYS.v_er]
    _cyl.plenum_from_props_kernel(p_ir, T_ir, phi_ir, R_ir, cp_ir, cv_ir, h_ir, f_s, inlet)
    _cyl.plenum_from_props_kernel(p_er, T_er, phi_er, R_er, cp_er, cv_er, h_er, f_s, exhaust)
    # friction coefficients C_i (omega/omega_ref)^e_i: six powers, re-evaluated only when the speed
    # has moved by more than 1e-7 (relative) since the last evaluation
    if abs(omega - S.fco_speed[0]) > 1e-7 * omega:
        _fr.speed_coefficients_kernel(omega, S.fparams, S.ftable, fco)
        S.fco_speed[0] = omega
    sum_m_ir = 0.0
    sum_h_ir = 0.0
    sum_fb_ir = 0.0
    sum_m_er = 0.0
    sum_h_er = 0.0
    sum_fb_er = 0.0
    tq_gas = 0.0
    tq_fr = 0.0
    # sin and cos of each cylinder's angle theta1 - phi_k, rotated from cylinder 1's (one sin and
    # one cos per right-hand side instead of several in every cylinder and friction term)
    s1 = math.sin(theta1)
    c1 = math.cos(theta1)
    for k in range(nc):
        b = N_HEAD + k * NB
        th = theta1 - S.offsets[k]
        co = S.offsets_cos[k]
        so = S.offsets_sin[k]
        s_k = s1 * co - c1 * so
        c_k = c1 * co + s1 * so
        yk = Y[b : b + _cyl.N_Y]
        dyk = dY[b : b + _cyl.N_Y]
        ax = aux[k]
        _cyl.cylinder_rhs_sc_kernel(
            th, s_k, c_k, yk, omega, cyls[k], S.cdt, S.comb, S.evs[k], inlet, exhaust, gas, dyk, ax
        )
        sum_m_ir -= ax[_cyl.AUX.mdot_in]
        sum_h_ir -= ax[_cyl.AUX.h_in]
        sum_fb_ir -= ax[_cyl.AUX.fb_in]
        sum_m_er -= ax[_cyl.AUX.mdot_ex]
        sum_h_er -= ax[_cyl.AUX.h_ex]
        sum_fb_er -= ax[_cyl.AUX.fb_ex]
        pg = ax[_cyl.AUX.p] - p_cc
        tg = gas_torque_kernel(ax[_cyl.AUX.p], p_cc, ax[_cyl.AUX.dvdt], omega)
        tf = _fr.components_sc_kernel(s_k, c_k, pg, omega, S.fparams, fco, fout)
        tq_gas += tg
        tq_fr += tf
        crec[k, CREC.tq_gas] = tg
        dY[b + BLOCK.wgas] = tg * omega
        for i in range(N_FR):
            crec[k, CREC.fr0 + i] = fout[i]
            dY[b + BLOCK.fr0 + i] = fout[i] * omega
    # compressor -> cooler -> inlet receiver
    p_amb = sp[SYS.p_amb]
    T_amb = sp[SYS.t_amb]
    cp_a, g_a = _tc.air_cp_gamma_kernel(T_amb)
    # compressor delivery pressure = receiver + cooler loss at the lagged flow (at receiver T)
    p2 = p_ir + _tc.cooler_pressure_drop_kernel(S.lag[0], p_ir, T_ir, S.cpar)
    n_tc = w_tc * 30.0 / math.pi
    md_c, T2, pw_c, tq_c, eta_c, sm = _tc.compressor_state_kernel(
        n_tc, p_amb, T_amb, p2, S.cmap, sp[SYS.t_ref], sp[SYS.p_ref], cp_a, g_a
    )
    T_cool, p_cool, eps = _tc.charge_air_cooler_kernel(md_c, T2, p2, S.cpar)
    h_cool = _gas.enthalpy_kernel(T_cool, 0.0, gas)
    sum_m_ir += md_c
    sum_h_ir += md_c * h_cool
    # turbine
    g_e = exhaust[_cyl.PLENUM.gamma]
    md_t, T4, pw_t, tq_t, eta_t = _tc.turbine_state_kernel(
        n_tc, p_er, T_er, sp[SYS.p_t_out], S.tmap, cp_er, g_e
    )
    x_er = exhaust[_cyl.PLENUM.xfb]
    sum_m_er -= md_t
    sum_h_er -= md_t * h_er
    sum_fb_er -= md_t * x_er
    # receivers: the cylinder's balances with dV = 0, adiabatic walls, no combustion
    dphi = _gas.phi_rate_kernel(phi_ir, m_ir, sum_fb_ir, sum_m_ir, f_s)
    dY[HEAD.ir_m] = sum_m_ir
    dY[HEAD.ir_t] = _gas.temperature_rate_kernel(
        m_ir, cv_ir, u_ir, dudphi_ir, sum_h_ir, sum_m_ir, dphi
    )
    dY[HEAD.ir_phi] = dphi
    dphi = _gas.phi_rate_kernel(phi_er, m_er, sum_fb_er, sum_m_er, f_s)
    dY[HEAD.er_m] = sum_m_er
    dY[HEAD.er_t] = _gas.temperature_rate_kernel(
        m_er, cv_er, u_er, dudphi_er, sum_h_er, sum_m_er, dphi
    )
    dY[HEAD.er_phi] = dphi
    dY[HEAD.wtc] = _tc.tc_shaft_acceleration_kernel(tq_t, tq_c, sp[SYS.i_tc], sp[SYS.eta_m])
    t = Y[HEAD.t]
    tq_l = load_torque_kernel(t, omega, S.load_kind, S.load_p)
    if sp[SYS.free] > 0.5:
        dY[HEAD.w] = shaft_acceleration_kernel(tq_gas - tq_fr, tq_l, sp[SYS.i_shaft])
    else:
        dY[HEAD.w] = 0.0
    dY[HEAD.t] = 1.0
    dY[HEAD.a_wload] = tq_l * omega
    dY[HEAD.a_mc] = md_c
    dY[HEAD.a_mt] = md_t
    dY[HEAD.a_hc] = md_c * h_cool
    dY[HEAD.a_ht] = md_t * h_er
    dY[HEAD.a_pc] = pw_c
    dY[HEAD.a_pt] = pw_t
    dY[HEAD.a_fbt] = md_t * x_er
    dY[HEAD.a_sm] = sm * omega
    dY[HEAD.a_t4] = T4 * md_t
    dY[HEAD.a_tc2] = T_cool * md_c
    diag = S.diag
    diag[DIAG.mc] = md_c
    diag[DIAG.sm] = sm
    diag[DIAG.t2] = T2
    diag[DIAG.tc] = T_cool
    diag[DIAG.pc] = p2
    diag[DIAG.mt] = md_t
    diag[DIAG.t4] = T4
    diag[DIAG.eta_c] = eta_c
    diag[DIAG.eta_t] = eta_t
    diag[DIAG.tq_gas] = tq_gas
    diag[DIAG.tq_fr] = tq_fr
    diag[DIAG.tq_load] = tq_l
    diag[DIAG.pwr_c] = pw_c
    diag[DIAG.pwr_t] = pw_t
    diag[DIAG.pir] = p_ir
    diag[DIAG.per] = p_er
    return omega


#: The Runge-Kutta step of the whole engine (:func:`enginelab.rk.stepper`).
_step = stepper(system_rhs_kernel)


@kernel
def _record(s, theta1, Y, S, rec_head, rec_cyl):
    """Write node s of the crank-angle record (layouts :data:`REC`, :data:`REC_CYL`)."""
    diag = S.diag
    aux = S.aux
    crec = S.crec
    rec_head[s, REC.theta] = theta1
    rec_head[s, REC.time] = Y[HEAD.t]
    rec_head[s, REC.speed] = Y[HEAD.w]
    rec_head[s, REC.tc] = Y[HEAD.wtc]
    rec_head[s, REC.pir] = diag[DIAG.pir]
    rec_head[s, REC.tir] = Y[HEAD.ir_t]
    rec_head[s, REC.per] = diag[DIAG.per]
    rec_head[s, REC.ter] = Y[HEAD.er_t]
    rec_head[s, REC.mc] = diag[DIAG.mc]
    rec_head[s, REC.mt] = diag[DIAG.mt]
    rec_head[s, REC.sm] = diag[DIAG.sm]
    rec_head[s, REC.tqg] = diag[DIAG.tq_gas]
    rec_head[s, REC.tqf] = diag[DIAG.tq_fr]
    rec_head[s, REC.tql] = diag[DIAG.tq_load]
    nc = aux.shape[0]
    for k in range(nc):
        b = N_HEAD + k * NB
        rec_cyl[s, k, REC_CYL.p] = aux[k, _cyl.AUX.p]
        rec_cyl[s, k, REC_CYL.T] = Y[b + STATE.T]
        rec_cyl[s, k, REC_CYL.V] = aux[k, _cyl.AUX.V]
        rec_cyl[s, k, REC_CYL.m] = Y[b + STATE.m]
        rec_cyl[s, k, REC_CYL.phi] = Y[b + STATE.phi]
        rec_cyl[s, k, REC_CYL.min] = aux[k, _cyl.AUX.mdot_in]
        rec_cyl[s, k, REC_CYL.mex] = aux[k, _cyl.AUX.mdot_ex]
        rec_cyl[s, k, REC_CYL.hrr] = aux[k, _cyl.AUX.hrr]
        rec_cyl[s, k, REC_CYL.qw] = aux[k, _cyl.AUX.qwall]
        rec_cyl[s, k, REC_CYL.tqg] = crec[k, CREC.tq_gas]
        for i in range(N_FR):
            rec_cyl[s, k, REC_CYL.fr0 + i] = crec[k, CREC.fr0 + i]


#: Work arrays of :func:`run_cycle_kernel`: the Runge-Kutta stages k1..k4 and stage state yt
#: (length of Y), the delay integrals before the step, p_max and its angle, the step's energy
#: and burned-fuel invariants (:func:`enginelab.cylinder.step_invariants_kernel`) (length n_cyl).
CycleWork = namedtuple("CycleWork", "k1 k2 k3 k4 yt id_old mf_old pmax th_pmax ce cb")


def cycle_work(n_y: int, n_cyl: int) -> CycleWork:
    """Allocate the work arrays of :func:`run_cycle_kernel` (once per run)."""
    return CycleWork(*(np.empty(n_y) for _ in range(5)), *(np.empty(n_cyl) for _ in range(6)))


@kernel
def run_cycle_kernel(
    theta_start,
    n_steps,
    h,
    Y,
    S,
    W,
    gov_p,
    gov_state,
    setpoint,
    fixed_fuel,
    record,
    rec_head,
    rec_cyl,
    cyc_out,
):
    """Integrate one 720-degCA cycle of cylinder 1 from theta_start [rad].

    ``S`` the :data:`EngineSystem` bundle, ``W`` the :data:`CycleWork` arrays (the kernel
    allocates nothing: compiled without reference counting, see :mod:`enginelab._jit`; with it,
    every read of a bundle's array in this loop cost an atomic increment and decrement, 6 % of
    the run time). ``gov_state`` (:data:`enginelab.governor.GOV_STATE`);
    with ``fixed_fuel`` >= 0 that fuel is used for every cylinder (steady driver, run-down),
    with ``fixed_fuel`` < 0 the governor acts on the speed error against the set-point
    schedule ``setpoint`` = [n, t_0.., omega_0..] (n = 0: hold the speed at the step's start).
    Writes per-cycle scalars into ``cyc_out`` (:data:`CYCLE`, then p_max and its angle per
    cylinder) and, with ``record``, the nodes into ``rec_head``, ``rec_cyl``.
    Returns (status, step, cylinder).
    """
    cyls = S.cyls
    evs = S.evs
    offsets = S.offsets
    aux = S.aux
    diag = S.diag
    sp = S.sp
    nc = cyls.shape[0]
    scheme = int(sp[SYS.scheme])
    k1 = W.k1
    k2 = W.k2
    k3 = W.k3
    k4 = W.k4
    yt = W.yt
    id_old = W.id_old
    mf_old = W.mf_old
    ce = W.ce
    cb = W.cb
    e_fix = 0.0
    pmax = W.pmax
    th_pmax = W.th_pmax
    S.fco_speed[0] = -1.0  # no friction coefficients cached yet
    # reset accumulators
    for i in range(HEAD.a_wload, N_HEAD):
        Y[i] = 0.0
    for k in range(nc):
        b = N_HEAD + k * NB
        Y[b + STATE.mf] = 0.0
        # the wall-heat sums (STATE.w_h .. w_t) run from IVC to IVC: ivc_event_kernel restarts them
        for i in range(STATE.w, STATE.w_h):
            Y[b + i] = 0.0
        for i in range(_cyl.N_Y, NB):
            Y[b + i] = 0.0
    for k in range(nc):
        pmax[k] = 0.0
        th_pmax[k] = 0.0
    fuel_sum = 0.0
    fuel_n = 0
    sm_min = 1e30
    p_ir_sum = 0.0
    p_er_sum = 0.0
    p2_sum = 0.0
    eta_c_sum = 0.0
    eta_t_sum = 0.0
    t_ir_sum = 0.0
    t0 = Y[HEAD.t]
    lim_any = 0.0
    theta = theta_start
    for s in range(n_steps + 1):
        omega0 = system_rhs_kernel(theta, Y, S, k1)
        p_ir = diag[DIAG.pir]  # receiver pressures of the state at the step's start
        p_er = diag[DIAG.per]
        if record:
            _record(s, theta, Y, S, rec_head, rec_cyl)
        if s == n_steps:
            break
        if diag[DIAG.sm] < sm_min:
            sm_min = diag[DIAG.sm]
        p_ir_sum += p_ir
        p_er_sum += p_er
        p2_sum += diag[DIAG.pc]
        eta_c_sum += diag[DIAG.eta_c]
        eta_t_sum += diag[DIAG.eta_t]
        t_ir_sum += Y[HEAD.ir_t]
        for k in range(nc):
            if aux[k, _cyl.AUX.p] > pmax[k]:
                pmax[k] = aux[k, _cyl.AUX.p]
                th_pmax[k] = theta - offsets[k]
        S.lag[0] = diag[DIAG.mc]
        for k in range(nc):
            b = N_HEAD + k * NB
            id_old[k] = Y[b + STATE.id]
            mf_old[k] = Y[b + STATE.mf]
            # u of the step's start: the stage-1 right-hand side just evaluated it at this state
            ce[k], cb[k] = _cyl.step_invariants_at_kernel(
                Y[b : b + _cyl.N_Y], aux[k, _cyl.AUX.u], S.gas
            )
        _step(scheme, theta, h, Y, S, k1, 1.0 / omega0, k2, k3, k4, yt)
        # the cylinders' energy and burned fuel exactly as the step's flows say
        # (cylinder.conserve_step_kernel); the correction's size is the step's energy error
        for k in range(nc):
            b = N_HEAD + k * NB
            e_fix += abs(_cyl.conserve_step_kernel(Y[b : b + _cyl.N_Y], S.gas, ce[k], cb[k]))
        theta_new = theta_start + (s + 1) * h
        # governor (free crankshaft): PI on the filtered speed error, sampled every step
        if fixed_fuel < 0.0:
            w_set = schedule_value_kernel(Y[HEAD.t], setpoint) if int(setpoint[0]) > 0 else omega0
            governor_step_kernel(gov_state, Y[HEAD.w], w_set, p_ir, h / omega0, gov_p)
            if gov_state[GOV_STATE.limited] > 0.5:
                lim_any = 1.0
        fuel_next = fixed_fuel if fixed_fuel >= 0.0 else gov_state[GOV_STATE.fuel]
        # events per cylinder: SOI and ignition within the step, IVC crossing
        for k in range(nc):
            b = N_HEAD + k * NB
            yk = Y[b : b + _cyl.N_Y]
            if _cyl.step_events_kernel(
                theta - offsets[k],
                h,
                theta_new - offsets[k],
                id_old[k],
                mf_old[k],
                yk,
                Y[HEAD.w],
                cyls[k],
                S.comb,
                evs[k],
                S.gas,
                fuel_next,
            ):
                fuel_sum += cyls[k, _cyl.CYL.fuel_mass]
                fuel_n += 1
            st = _cyl._check_state(yk, aux[k])
            if st != 0:
                return ST_CYL, s + 1, k
        if not (
            Y[HEAD.ir_m] > 0.0
            and Y[HEAD.er_m] > 0.0
            and 150.0 < Y[HEAD.ir_t] < 3000.0
            and 150.0 < Y[HEAD.er_t] < 3000.0
        ):
            return ST_RECEIVER, s + 1, -1
        if not (Y[HEAD.wtc] >= 0.0 and math.isfinite(Y[HEAD.wtc])):
            Y[HEAD.wtc] = 0.0
        if not (Y[HEAD.w] > 1.0 and math.isfinite(Y[HEAD.w])):
            return ST_SPEED, s + 1, -1
        theta = theta_new
    # per-cycle outputs
    cyc_out[CYCLE.cycle_time] = Y[HEAD.t] - t0
    cyc_out[CYCLE.p_ir_mean] = p_ir_sum / n_steps
    cyc_out[CYCLE.p_er_mean] = p_er_sum / n_steps
    cyc_out[CYCLE.surge_margin_min] = sm_min
    cyc_out[CYCLE.fuel_mean] = fuel_sum / fuel_n if fuel_n > 0 else 0.0
    cyc_out[CYCLE.limiter] = lim_any
    cyc_out[CYCLE.p2_mean] = p2_sum / n_steps
    cyc_out[CYCLE.eta_c_mean] = eta_c_sum / n_steps
    cyc_out[CYCLE.eta_t_mean] = eta_t_sum / n_steps
    cyc_out[CYCLE.T_ir_mean] = t_ir_sum / n_steps
    cyc_out[CYCLE.energy_fix] = e_fix
    for k in range(nc):
        cyc_out[N_CYC_SCALARS + k] = pmax[k]
        cyc_out[N_CYC_SCALARS + nc + k] = th_pmax[k]
    return ST_OK, n_steps, -1
