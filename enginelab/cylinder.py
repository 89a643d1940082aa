"""The cylinder as an open thermodynamic system between two plenums (thesis section 4.3).

State and balances
------------------
The cylinder gas is a uniform ideal-gas mixture of air and stoichiometric products
(``enginelab.gas``), state y = (m, T, Phi, ...). With frozen composition (no
dissociation, so the thesis' C = D = 1 and the dp-terms vanish) the thesis' energy
equation becomes::

    m cv dT/dt = Qdot_in + sum_j h_j mdot_j + mdot_f h_f - p dV/dt - u dm/dt - m (du/dPhi) dPhi/dt

with absolute enthalpies (formation included): burning fuel releases its heat through
the composition change, the fuel entering at its liquid enthalpy h_f(T_f) as it burns
(thesis 4.3: "the fuel is added and burns as it is added"). Mass and Phi::

    dm/dt   = mdot_in + mdot_ex + mdot_f                     (signed, + into the cylinder)
    dm_fb/dt = x_in mdot_in + x_ex mdot_ex + mdot_f,          x = Phi f_s / (1 + Phi f_s) of the upstream gas
    dPhi/dt = (F1/m) ((F1/f_s) dm_fb/dt - Phi dm/dt),        F1 = 1 + Phi f_s

(the Phi and T balances are :func:`enginelab.gas.phi_rate_kernel` and
:func:`enginelab.gas.temperature_rate_kernel`, shared with the engine's receivers).

Sub-models: valves (polynomial cam with ramps) and orifice flow :mod:`enginelab.valves`;
Woschni heat transfer with the published constants :mod:`enginelab.heat_transfer` (Heywood
1988 eq. 12.19-12.20, SI, p in kPa), the head, piston and liner temperatures recomputed at
every IVC from the cycle's gas-side heat and each wall's resistance to its coolant
(:func:`wall_update_kernel`); Watson's premixed + diffusion burn rate with Watson's ignition
delay integrated from SOI and the Woschni-Anisits combustion duration
(:mod:`enginelab.combustion`); volume from :mod:`enginelab.kinematics`.

Kernels for reuse (the whole-engine model)
------------------------------------------
``cylinder_rhs_kernel(theta, y, omega, cyl, cdt, comb, ev, inlet, exhaust, gas, dy, aux)``
    time derivatives dy/dt of the state y (layout :data:`STATE`) at absolute crank angle
    ``theta`` [rad] (0 = firing TDC of this cylinder, increasing through cycles) and speed
    ``omega`` [rad/s]. ``cyl`` packed cylinder parameters (:data:`CYL`, :func:`pack_cylinder`),
    ``cdt`` C_d tables (3 x n: L/d, C_d inlet, C_d exhaust), ``comb`` combustion parameters
    (``combustion.CP_*``), ``ev`` the per-cycle event state (:data:`EVENT`, updated by
    :func:`ivc_event_kernel` and :func:`ignition_event_kernel`), ``inlet``/``exhaust`` the
    plenum states (:data:`PLENUM`, fill with :func:`plenum_state_kernel`: p, T, Phi and the
    derived R, gamma, h, burned-fuel mass fraction), ``gas`` = ``gas.gas_coefficients(fuel)``.
    ``aux`` (:data:`AUX`) returns the pressure, the signed mass flow, enthalpy flow and
    burned-fuel (Phi-carrying) flow through the inlet and the exhaust valves (positive
    INTO the cylinder: a receiver adds minus these), the burn rate, the heat-release rate
    (mdot_f LHV), the wall heat flow and the Woschni coefficient.
``harness_rhs_kernel(theta, y, args, dy)``: the same at the constant speed of the bundle
    ``args`` (:data:`HarnessArgs`), the right-hand side of the harness' step kernel
    (:func:`enginelab.rk.stepper`, the one Runge-Kutta stepper of the package).
``step_events_kernel(theta_old, h, theta_new, id_old, mf_old, y, ...)``: SOI, ignition, the
    step's exact burn (:func:`burn_step_kernel`) and IVC events after a step, for a loop that
    runs several cylinders at different phases (the engine model).
``integrate_cycle_kernel(...)``: the harness loop (numba), one cycle IVC -> IVC.

Integration: fixed-step classical RK4 (or Kutta RK3, Heun RK2) in crank angle, 0.5 degCA by
default; the start of injection and the ignition inside a step are handled as events
(:func:`soi_event_kernel`, :func:`ignition_event_kernel`), and after each step the fuel burned
in it is made exactly Watson's increment (:func:`burn_step_kernel`: the stages cannot resolve
the premixed spike, and a rule that deferred the ignition step's burn made the cycle jump when
the ignition angle crossed a node). The accumulators
(work, wall heat, valve mass and enthalpy flows, fuel enthalpy) are integrated as extra
states of the same Runge-Kutta step, so the cycle's mass and energy balances close to the integration
error of (m, T, Phi) itself.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
import pandas as pd

from . import gas as _gas
from ._jit import inline_kernel, kernel, njit
from ._layout import layout
from .combustion import (
    CP_DELAY_A,
    CP_DELAY_N,
    CP_DELAY_TA,
    CP_SOI,
    burn_rate_kernel,
    burned_fraction_kernel,
    combustion_duration_kernel,
    ignition_delay_kernel,
    parameters_from_engine,
    watson_shape_kernel,
)
from .errors import InputError, SimulationError
from .heat_transfer import (
    WOSCHNI_C1_COMPRESSION,
    WOSCHNI_C1_GAS_EXCHANGE,
    WOSCHNI_C2_COMBUSTION,
    wall_heat_flow_kernel,
    wall_resistance_kernel,
    wall_temperature_kernel,
    woschni_bore_factor,
    woschni_coefficient_bore_kernel,
    woschni_velocity_kernel,
)
from .kinematics import piston_position_kernel, position_velocity_sc_kernel
from .rk import SCHEME_RK4, SCHEMES, stepper
from .units import BAR, G_PER_KG, KW, KWH, L_PER_M3, MM2_PER_M2, MS_PER_S
from .valves import effective_area_kernel, signed_orifice_flow_kernel

# ---------------------------------------------------------------- named layouts (enginelab._layout)
#: State vector y of one cylinder: the integrated states and the cycle's accumulators.
STATE = layout(
    "CylinderState",
    [
        ("m", "cylinder mass [kg]"),
        ("T", "temperature [K]"),
        ("phi", "equivalence ratio of the burned fuel in the gas [-]"),
        ("id", "Livengood-Wu ignition-delay integral since SOI [-]"),
        ("mf", "fuel burned since IVC (engine model: since the cycle start) [kg]"),
        ("w", "accumulated work p dV [J]"),
        ("q", "accumulated wall heat, gas -> walls [J]"),
        ("min", "accumulated mass through the inlet valves, + into the cylinder [kg]"),
        ("hin", "accumulated enthalpy through the inlet valves, + in [J]"),
        ("mex", "accumulated mass through the exhaust valves, + in (backflow) [kg]"),
        ("hex", "accumulated enthalpy through the exhaust valves, + in [J]"),
        ("hf", "accumulated fuel enthalpy added, mdot_f h_f [J]"),
        ("fbin", "accumulated burned-fuel mass through the inlet valves, + in [kg]"),
        ("fbex", "accumulated burned-fuel mass through the exhaust valves, + in [kg]"),
        # wall-heat sums from IVC to IVC (heat_transfer.wall_temperature_kernel at each IVC)
        ("w_h", "int h dt since IVC (head and piston crown, per unit area) [J/(m^2 K)]"),
        ("w_ht", "int h T dt since IVC [J/m^2]"),
        ("w_ha", "int h A_liner dt since IVC [J/K]"),
        ("w_hat", "int h A_liner T dt since IVC [J]"),
        ("w_a", "int A_liner dt since IVC [m^2 s]"),
        ("w_t", "time since IVC [s]"),
    ],
)
N_Y = len(STATE)

#: Outputs of one right-hand-side evaluation besides dy/dt.
AUX = layout(
    "CylinderAux",
    [
        ("p", "pressure [Pa]"),
        ("V", "volume [m^3]"),
        ("dvdt", "dV/dt [m^3/s]"),
        ("mdot_in", "mass flow through the inlet valves, + into the cylinder [kg/s]"),
        ("h_in", "enthalpy flow through the inlet valves, + in [W]"),
        ("fb_in", "burned-fuel flow through the inlet valves, + in [kg/s]"),
        ("mdot_ex", "mass flow through the exhaust valves, + into the cylinder [kg/s]"),
        ("h_ex", "enthalpy flow through the exhaust valves, + in [W]"),
        ("fb_ex", "burned-fuel flow through the exhaust valves, + in [kg/s]"),
        ("mdot_f", "fuel burning rate [kg/s]"),
        ("hrr", "heat-release rate mdot_f LHV [W]"),
        ("qwall", "wall heat flow gas -> walls [W]"),
        ("hcoef", "Woschni coefficient [W/(m^2 K)]"),
        ("area", "gas-side wall area [m^2]"),
        ("a_in", "inlet effective area C_d A [m^2]"),
        ("a_ex", "exhaust effective area C_d A [m^2]"),
        ("u", "specific internal energy of the gas (absolute) [J/kg]"),
    ],
)
N_AUX = len(AUX)

#: Packed parameters of one cylinder (:func:`pack_cylinder`).
CYL = layout(
    "CylinderParams",
    [
        ("bore", "bore [m]"),
        ("crank", "crank radius [m]"),
        ("conrod", "connecting-rod length [m]"),
        ("vc", "clearance volume [m^3]"),
        ("ap", "piston area [m^2]"),
        ("vd", "swept volume [m^3]"),
        ("stroke", "stroke [m]"),
        ("ivo", "inlet valve opening [degCA, 0..720]"),
        ("ivc", "inlet valve closure [degCA, 0..720]"),
        ("in_lift", "inlet valve maximum lift [m]"),
        ("in_d", "inlet valve diameter [m]"),
        ("n_in", "number of inlet valves (0: valves shut) [-]"),
        ("evo", "exhaust valve opening [degCA, 0..720]"),
        ("evc", "exhaust valve closure [degCA, 0..720]"),
        ("ex_lift", "exhaust valve maximum lift [m]"),
        ("ex_d", "exhaust valve diameter [m]"),
        ("n_ex", "number of exhaust valves (0: valves shut) [-]"),
        ("stem", "valve stem diameter [m]"),
        ("ht_mult", "Woschni multiplier (0: adiabatic walls) [-]"),
        ("t_piston", "piston wall temperature (updated at each IVC) [K]"),
        ("t_head", "head wall temperature (updated at each IVC) [K]"),
        ("t_liner", "liner wall temperature (updated at each IVC) [K]"),
        ("n_mot", "polytropic exponent of the motored pressure [-]"),
        ("fuel_mass", "fuel per cycle [kg]"),
        ("t_fuel", "fuel injection temperature [K]"),
        ("lhv", "lower heating value [J/kg]"),
        ("woschni_b", "3.26 B^-0.2: the bore factor of Woschni's coefficient [SI]"),
        ("ramp_lift", "valve lift at the end of the cam ramps [m]"),
        ("ramp_deg", "crank angle of each cam ramp [deg]"),
        ("r_head", "head wall-to-coolant resistance t/k + 1/h_c [m^2 K/W]"),
        ("r_piston", "piston crown wall-to-oil resistance [m^2 K/W]"),
        ("r_liner", "liner wall-to-coolant resistance [m^2 K/W]"),
        ("tc_head", "head coolant temperature [K]"),
        ("tc_piston", "piston cooling-oil temperature [K]"),
        ("tc_liner", "liner coolant temperature [K]"),
    ],
)
N_CY = len(CYL)

#: Per-cycle event state of one cylinder (IVC, SOI, ignition).
EVENT = layout(
    "CylinderEvents",
    [
        ("p_ref", "Woschni reference (IVC) pressure [Pa]"),
        ("t_ref", "Woschni reference (IVC) temperature [K]"),
        ("v_ref", "Woschni reference (IVC) volume [m^3]"),
        ("theta_ivc", "absolute angle of the last IVC [rad]"),
        ("theta_soi", "absolute angle of this cycle's start of injection [rad]"),
        ("ignited", "0/1"),
        ("theta_ign", "absolute ignition angle [rad]"),
        ("beta", "Watson premixed fraction [-]"),
        ("k1", "Watson K1 [-]"),
        ("k2", "Watson K2 [-]"),
        ("k3", "Watson K3 [-]"),
        ("k4", "Watson K4 [-]"),
        ("phi_overall", "overall equivalence ratio after burning the cycle's fuel [-]"),
        ("tau_id", "ignition delay [s]"),
        ("m_ivc", "trapped mass [kg]"),
        ("duration", "this cycle's combustion duration (Woschni-Anisits law) [rad]"),
        ("tau_end", "normalised time after which the burn rate is below exp(-40) of its scale [-]"),
    ],
)
N_EV = len(EVENT)

#: State of a plenum (receiver) the valves connect the cylinder to.
PLENUM = layout(
    "PlenumState",
    [
        ("p", "pressure [Pa]"),
        ("T", "temperature [K]"),
        ("phi", "equivalence ratio [-]"),
        ("R", "gas constant [J/(kg K)]"),
        ("gamma", "cp/cv [-]"),
        ("h", "specific enthalpy (absolute) [J/kg]"),
        ("xfb", "burned-fuel mass fraction m_fb/m [-]"),
    ],
)
N_PL = len(PLENUM)

_FOUR_PI = 4.0 * math.pi
_RAD2DEG = 180.0 / math.pi
#: Events that fall on a step node are put this much [rad] before their angle, so that the node
#: counts as past them whatever the round-off of the absolute crank angle (+4 pi per cycle: at
#: cycle 1000 its last bit is 2e-12 rad; one step is 0.017 rad).
_EVENT_NUDGE = 1.0e-9

# integration schemes of integrate_cycle_kernel: the one stepper, enginelab.rk
_SCHEMES = SCHEMES

# status codes of integrate_cycle_kernel
ST_OK = 0
ST_T_NONFINITE = 1
ST_T_RANGE = 2
ST_M = 3
ST_P = 4
ST_PHI = 5
_STATUS_TEXT = {
    ST_T_NONFINITE: "temperature is not finite",
    ST_T_RANGE: "temperature left 150-5000 K",
    ST_M: "cylinder mass is not positive/finite",
    ST_P: "pressure is not positive/finite",
    ST_PHI: "equivalence ratio Phi left 0-1.5",
}


@kernel
def valve_open_kernel(deg, open_deg, close_deg):
    """Whether a valve open from ``open_deg`` to ``close_deg`` (mod 720) is open at the cycle
    angle ``deg`` [deg], by more than :data:`_EVENT_NUDGE` inside its events.

    For the switch of Woschni's constant C1 in :func:`cylinder_rhs_kernel` (the flow itself
    is continuous at the events). The events usually fall on step nodes, where the lift is
    zero; the node's floating-point angle lies just inside or just outside the open interval
    depending on the round-off of the absolute angle (it grows by 4 pi per cycle), and a lift
    of 1e-15 m used to switch C1 from 2.28 to 6.18 for that stage (wall heat 2e-4 at some
    cycle counts). A node within 1e-9 rad of an event therefore counts as closed, which is
    the exact lift there.
    """
    e = _EVENT_NUDGE * _RAD2DEG
    dur = close_deg - open_deg
    dur -= 720.0 * math.floor(dur / 720.0)
    x = deg - open_deg
    x -= 720.0 * math.floor(x / 720.0)
    return e < x < dur - e


@kernel
def plenum_from_props_kernel(p, T, phi, R, cp, cv, h, f_s, out):
    """Fill a plenum-state array (:data:`PLENUM`) from p [Pa], T [K], Phi [-] and the gas
    properties R, cp, cv [J/(kg K)], h [J/kg] already evaluated at (T, Phi); f_s [-]."""
    out[PLENUM.p] = p
    out[PLENUM.T] = T
    out[PLENUM.phi] = phi
    out[PLENUM.R] = R
    out[PLENUM.gamma] = cp / cv
    out[PLENUM.h] = h
    out[PLENUM.xfb] = _gas.burned_fuel_fraction_kernel(phi, f_s)


@kernel
def plenum_state_kernel(p, T, phi, gas, out):
    """Fill a plenum-state array (:data:`PLENUM`) from p [Pa], T [K], Phi [-]."""
    R, cp, cv, h, u, dudT, dudphi, dRdphi = _gas.props_kernel(T, phi, gas)
    plenum_from_props_kernel(p, T, phi, R, cp, cv, h, gas[_gas.I_FS], out)


@inline_kernel  # a theta form calling the sin/cos form: no extra call
def cylinder_rhs_kernel(theta, y, omega, cyl, cdt, comb, ev, inlet, exhaust, gas, dy, aux):
    """Time derivatives dy/dt of the cylinder state (layouts in the module docstring)."""
    s, c = math.sin(theta), math.cos(theta)
    cylinder_rhs_sc_kernel(theta, s, c, y, omega, cyl, cdt, comb, ev, inlet, exhaust, gas, dy, aux)


@kernel
def cylinder_rhs_sc_kernel(
    theta, sin_theta, cos_theta, y, omega, cyl, cdt, comb, ev, inlet, exhaust, gas, dy, aux
):
    """:func:`cylinder_rhs_kernel` with sin and cos of ``theta`` given (the engine loop rotates
    them from cylinder 1's, :func:`enginelab.engine_kernels.system_rhs_kernel`)."""
    m = y[STATE.m]
    T = y[STATE.T]
    phi = y[STATE.phi]
    f_s = gas[_gas.I_FS]
    # geometry
    x_p, r1 = position_velocity_sc_kernel(sin_theta, cos_theta, cyl[CYL.crank], cyl[CYL.conrod])
    V = cyl[CYL.vc] + cyl[CYL.ap] * x_p
    dVdt = cyl[CYL.ap] * cyl[CYL.crank] * r1 * omega
    # gas properties
    R, cp, cv, h, u, dudT, dudphi, dRdphi = _gas.props_kernel(T, phi, gas)
    gam = cp / cv
    p = m * R * T / V
    xfb = _gas.burned_fuel_fraction_kernel(phi, f_s)
    # valves (cycle angle in degrees, 0..720)
    deg = theta * _RAD2DEG
    deg -= 720.0 * math.floor(deg / 720.0)
    a_in = effective_area_kernel(
        deg,
        cyl[CYL.ivo],
        cyl[CYL.ivc],
        cyl[CYL.in_lift],
        cyl[CYL.ramp_lift],
        cyl[CYL.ramp_deg],
        cyl[CYL.in_d],
        cyl[CYL.stem],
        cyl[CYL.n_in],
        cdt,
        1,
    )
    a_ex = effective_area_kernel(
        deg,
        cyl[CYL.evo],
        cyl[CYL.evc],
        cyl[CYL.ex_lift],
        cyl[CYL.ramp_lift],
        cyl[CYL.ramp_deg],
        cyl[CYL.ex_d],
        cyl[CYL.stem],
        cyl[CYL.n_ex],
        cdt,
        2,
    )
    md_in = 0.0
    hd_in = 0.0
    fb_in = 0.0
    if a_in > 0.0:
        md_in = signed_orifice_flow_kernel(
            a_in,
            inlet[PLENUM.p],
            inlet[PLENUM.T],
            inlet[PLENUM.R],
            inlet[PLENUM.gamma],
            p,
            T,
            R,
            gam,
        )
        if md_in >= 0.0:
            hd_in = md_in * inlet[PLENUM.h]
            fb_in = md_in * inlet[PLENUM.xfb]
        else:
            hd_in = md_in * h
            fb_in = md_in * xfb
    md_ex = 0.0
    hd_ex = 0.0
    fb_ex = 0.0
    if a_ex > 0.0:
        md_ex = signed_orifice_flow_kernel(
            a_ex,
            exhaust[PLENUM.p],
            exhaust[PLENUM.T],
            exhaust[PLENUM.R],
            exhaust[PLENUM.gamma],
            p,
            T,
            R,
            gam,
        )
        if md_ex >= 0.0:
            hd_ex = md_ex * exhaust[PLENUM.h]
            fb_ex = md_ex * exhaust[PLENUM.xfb]
        else:
            hd_ex = md_ex * h
            fb_ex = md_ex * xfb
    # combustion: ignition-delay integral from SOI, then Watson's burn rate after ignition
    d_id = 0.0
    md_f = 0.0
    if ev[EVENT.ignited] > 0.5:
        dur = ev[EVENT.duration]
        tau = (theta - ev[EVENT.theta_ign]) / dur
        if tau < ev[EVENT.tau_end]:
            md_f = (
                cyl[CYL.fuel_mass]
                * burn_rate_kernel(
                    tau, ev[EVENT.beta], ev[EVENT.k1], ev[EVENT.k2], ev[EVENT.k3], ev[EVENT.k4]
                )
                / dur
                * omega
            )
    elif theta >= ev[EVENT.theta_soi] and cyl[CYL.fuel_mass] > 0.0:
        d_id = 1.0 / ignition_delay_kernel(
            p, T, comb[CP_DELAY_A], comb[CP_DELAY_N], comb[CP_DELAY_TA]
        )
    h_f = _gas.fuel_enthalpy_kernel(cyl[CYL.t_fuel], gas)
    # Woschni heat transfer
    c_m = cyl[CYL.stroke] * omega / math.pi
    # gas exchange while a valve is open; a node at a valve event (within round-off) is closed
    if (a_in > 0.0 and valve_open_kernel(deg, cyl[CYL.ivo], cyl[CYL.ivc])) or (
        a_ex > 0.0 and valve_open_kernel(deg, cyl[CYL.evo], cyl[CYL.evc])
    ):
        c1 = WOSCHNI_C1_GAS_EXCHANGE
        c2 = 0.0
    elif theta >= ev[EVENT.theta_soi]:
        c1 = WOSCHNI_C1_COMPRESSION
        c2 = WOSCHNI_C2_COMBUSTION
    else:
        c1 = WOSCHNI_C1_COMPRESSION
        c2 = 0.0
    q_wall = 0.0
    hc = 0.0
    bore = cyl[CYL.bore]
    area = 2.0 * cyl[CYL.ap] + math.pi * bore * V / cyl[CYL.ap]
    if cyl[CYL.ht_mult] > 0.0:
        # the motored pressure only enters Woschni's combustion term (C2 > 0)
        p_mot = ev[EVENT.p_ref] * (ev[EVENT.v_ref] / V) ** cyl[CYL.n_mot] if c2 > 0.0 else p
        w = woschni_velocity_kernel(
            c_m, c1, c2, cyl[CYL.vd], ev[EVENT.t_ref], ev[EVENT.p_ref], ev[EVENT.v_ref], p, p_mot
        )
        hc = cyl[CYL.ht_mult] * woschni_coefficient_bore_kernel(cyl[CYL.woschni_b], p, T, w)
        q_wall = wall_heat_flow_kernel(
            hc, T, V, bore, cyl[CYL.t_head], cyl[CYL.t_piston], cyl[CYL.t_liner]
        )
    # balances
    dm = md_in + md_ex + md_f
    dmfb = fb_in + fb_ex + md_f
    dphi = _gas.phi_rate_kernel(phi, m, dmfb, dm, f_s)
    pdv = p * dVdt
    dT = _gas.temperature_rate_kernel(
        m, cv, u, dudphi, hd_in + hd_ex + md_f * h_f - q_wall - pdv, dm, dphi
    )
    dy[STATE.m] = dm
    dy[STATE.T] = dT
    dy[STATE.phi] = dphi
    dy[STATE.id] = d_id
    dy[STATE.mf] = md_f
    dy[STATE.w] = pdv
    dy[STATE.q] = q_wall
    dy[STATE.min] = md_in
    dy[STATE.hin] = hd_in
    dy[STATE.mex] = md_ex
    dy[STATE.hex] = hd_ex
    dy[STATE.hf] = md_f * h_f
    dy[STATE.fbin] = fb_in
    dy[STATE.fbex] = fb_ex
    a_liner = area - 2.0 * cyl[CYL.ap]
    dy[STATE.w_h] = hc
    dy[STATE.w_ht] = hc * T
    dy[STATE.w_ha] = hc * a_liner
    dy[STATE.w_hat] = hc * a_liner * T
    dy[STATE.w_a] = a_liner
    dy[STATE.w_t] = 1.0
    aux[AUX.p] = p
    aux[AUX.V] = V
    aux[AUX.dvdt] = dVdt
    aux[AUX.mdot_in] = md_in
    aux[AUX.h_in] = hd_in
    aux[AUX.fb_in] = fb_in
    aux[AUX.mdot_ex] = md_ex
    aux[AUX.h_ex] = hd_ex
    aux[AUX.fb_ex] = fb_ex
    aux[AUX.mdot_f] = md_f
    aux[AUX.hrr] = md_f * cyl[CYL.lhv]
    aux[AUX.qwall] = q_wall
    aux[AUX.hcoef] = hc
    aux[AUX.area] = area
    aux[AUX.a_in] = a_in
    aux[AUX.a_ex] = a_ex
    aux[AUX.u] = u


@kernel
def _volume_pressure_kernel(theta, y, cyl, gas):
    """(V [m^3], p [Pa]) of the state y at absolute crank angle theta [rad] (for the event kernels)."""
    V = cyl[CYL.vc] + cyl[CYL.ap] * piston_position_kernel(theta, cyl[CYL.crank], cyl[CYL.conrod])
    R = _gas.props_kernel(y[STATE.T], y[STATE.phi], gas)[0]
    return V, y[STATE.m] * R * y[STATE.T] / V


@kernel
def wall_update_kernel(y, cyl):
    """Wall temperatures from the gas-side heat of the cycle that ends at this IVC; restart the sums.

    :func:`enginelab.heat_transfer.wall_temperature_kernel` per surface (head and piston crown:
    area A_p; liner: its exposed area), each against its resistance to the coolant. Skipped at
    the first IVC of a run (no sums yet): the start values of the engine file hold until then.
    """
    t = y[STATE.w_t]
    if t > 0.0 and y[STATE.w_h] > 0.0:
        a_p = cyl[CYL.ap]
        ha, hat, at = a_p * y[STATE.w_h], a_p * y[STATE.w_ht], a_p * t
        cyl[CYL.t_head] = wall_temperature_kernel(ha, hat, at, cyl[CYL.r_head], cyl[CYL.tc_head])
        cyl[CYL.t_piston] = wall_temperature_kernel(
            ha, hat, at, cyl[CYL.r_piston], cyl[CYL.tc_piston]
        )
        cyl[CYL.t_liner] = wall_temperature_kernel(
            y[STATE.w_ha], y[STATE.w_hat], y[STATE.w_a], cyl[CYL.r_liner], cyl[CYL.tc_liner]
        )
    for i in range(STATE.w_h, STATE.w_t + 1):
        y[i] = 0.0


@kernel
def step_invariants_kernel(y, gas):
    """The two quantities the first law and the burned-fuel balance keep over a step [J], [kg]:
    ``m u - (H_f + H_in + H_ex - W - Q)`` and ``m x_b - (m_f + m_fb,in + m_fb,ex)``, with the
    cycle's accumulators of :data:`STATE` (``u`` absolute internal energy, ``x_b`` the burned
    fuel fraction of the gas). Taken before a step for :func:`conserve_step_kernel`.
    """
    return step_invariants_at_kernel(y, _gas.props_kernel(y[STATE.T], y[STATE.phi], gas)[4], gas)


@kernel
def step_invariants_at_kernel(y, u, gas):
    """:func:`step_invariants_kernel` with the gas's specific internal energy ``u`` [J/kg] at
    (T, Phi) of ``y`` already known (the right-hand side's ``AUX.u`` at the step's start)."""
    m = y[STATE.m]
    ce = m * u - (y[STATE.hf] + y[STATE.hin] + y[STATE.hex] - y[STATE.w] - y[STATE.q])
    cb = m * _gas.burned_fuel_fraction_kernel(y[STATE.phi], gas[_gas.I_FS]) - (
        y[STATE.mf] + y[STATE.fbin] + y[STATE.fbex]
    )
    return ce, cb


@kernel
def conserve_step_kernel(y, gas, ce, cb):
    """After a Runge-Kutta step: set Phi and T so that the invariants of
    :func:`step_invariants_kernel` (``ce``, ``cb``, from the step's start) hold exactly.

    The step integrates T and Phi (the right-hand side is written in them), but the cylinder's
    energy m u(T, Phi) is not linear in them, so the stages' weighted sum conserves it only to
    the step's truncation error; the accumulators (enthalpy through the valves, fuel enthalpy,
    work, wall heat) and the mass are sums of the same stages with the same weights, so they
    balance exactly. In the valve overlap near gas-exchange TDC, where the flows exchange the
    small clearance mass several times per step, that error reached 22 J per cylinder and
    cycle at 50 % load and 1 degCA (-1.9e-3 of the fuel energy; -3.5e-2 at no load; 2e-6 at
    0.5 degCA). Setting the state from the invariants is the conservative form of the same
    step (as if m u and m x_b were integrated), so the first law and the burned-fuel balance
    hold to round-off at every node. Returns the energy the correction moved [J] (its size is
    the step's energy error, reported per cycle).
    """
    m = y[STATE.m]
    x = (cb + y[STATE.mf] + y[STATE.fbin] + y[STATE.fbex]) / m
    if x < 0.0:
        x = 0.0
    phi = x / (gas[_gas.I_FS] * (1.0 - x))
    u = (ce + y[STATE.hf] + y[STATE.hin] + y[STATE.hex] - y[STATE.w] - y[STATE.q]) / m
    e_step = m * _gas.props_kernel(y[STATE.T], y[STATE.phi], gas)[4]
    y[STATE.phi] = phi
    y[STATE.T] = _gas.temperature_from_u_kernel(u, phi, gas, y[STATE.T])
    return m * u - e_step


@kernel
def ivc_event_kernel(theta, y, cyl, comb, ev, gas):
    """Inlet-valve closure at absolute angle theta [rad]: Woschni reference state, combustion reset."""
    V, p = _volume_pressure_kernel(theta, y, cyl, gas)
    f_s = gas[_gas.I_FS]
    ev[EVENT.p_ref] = p
    ev[EVENT.t_ref] = y[STATE.T]
    ev[EVENT.v_ref] = V
    ev[EVENT.theta_ivc] = theta
    deg = (theta * _RAD2DEG) % 720.0
    # SOI 1e-9 rad before its angle (_EVENT_NUDGE): SOI often falls on a step node, and the tests
    # theta >= SOI (right-hand side) and theta_old < SOI <= theta_new (soi_event_kernel) must not
    # depend on the round-off of the absolute angle, which grows by 4 pi every cycle
    ev[EVENT.theta_soi] = theta + (((comb[CP_SOI] - deg) % 720.0) / _RAD2DEG) - _EVENT_NUDGE
    ev[EVENT.ignited] = 0.0
    ev[EVENT.theta_ign] = 0.0
    ev[EVENT.tau_id] = 0.0
    ev[EVENT.m_ivc] = y[STATE.m]
    wall_update_kernel(y, cyl)
    m_air = y[STATE.m] / (1.0 + y[STATE.phi] * f_s)
    ev[EVENT.phi_overall] = y[STATE.phi] + cyl[CYL.fuel_mass] / (f_s * m_air)
    y[STATE.id] = 0.0
    y[STATE.mf] = 0.0


@kernel
def ignition_event_kernel(theta_old, h, id_old, id_new, omega, comb, ev, cyl):
    """Ignition when the delay integral crosses 1 in the step theta_old -> theta_old + h (linear in the step)."""
    if ev[EVENT.ignited] > 0.5 or id_new < 1.0:
        return
    # the integral starts at SOI: if SOI lies inside this step, interpolate from there (soi_event_kernel)
    t0 = theta_old
    i0 = id_old
    if ev[EVENT.theta_soi] > theta_old:
        t0 = ev[EVENT.theta_soi]
        i0 = 0.0
    frac = (1.0 - i0) / (id_new - i0) if id_new > i0 else 1.0
    th = t0 + frac * (theta_old + h - t0)
    ev[EVENT.ignited] = 1.0
    ev[EVENT.theta_ign] = th
    tau_id = (th - ev[EVENT.theta_soi]) / omega
    ev[EVENT.tau_id] = tau_id
    # (beta, K1, K2, K3, K4) straight into their ev slots (contiguous EVENT.beta..EVENT.k4): no allocation
    watson_shape_kernel(
        tau_id, omega * 30.0 / math.pi, ev[EVENT.phi_overall], comb, ev[EVENT.beta : EVENT.k4 + 1]
    )
    ev[EVENT.duration] = combustion_duration_kernel(
        ev[EVENT.phi_overall], omega * 30.0 / math.pi, comb
    )
    # beyond tau_end both Watson functions have finished: exp(-K3 tau^K4) < exp(-40), f1 = 1 for tau >= 1
    t_end = (40.0 / ev[EVENT.k3]) ** (1.0 / ev[EVENT.k4])
    ev[EVENT.tau_end] = t_end if t_end > 1.0 else 1.0


@kernel
def burn_step_kernel(theta_old, h, mf_old, y, cyl, ev, gas):
    """Make the fuel burned in the step theta_old -> theta_old + h [rad] exactly Watson's.

    The right-hand side burns at Watson's rate dx_b/dtheta from ignition on; the Runge-Kutta
    stages sample it, which is accurate for the diffusion burn but not for the premixed spike
    (K2 = 5000: most of it within 1-3 degCA), and the burn between the ignition angle and the
    end of the step in which ignition is detected is not sampled at all. After each step the
    difference between the exact increment m_f [x_b(tau_1) - x_b(tau_0)] (tau_0 >= 0 from the
    ignition angle) and what the stages integrated (y[STATE.mf] - ``mf_old``) is burned at
    constant volume at the step's end: mass, burned-fuel mass and internal energy (fuel at its
    liquid enthalpy) are conserved exactly, T and Phi follow. So the cycle burns exactly its fuel,
    and the result is continuous in the ignition angle (no jump when ignition crosses a node).
    """
    if ev[EVENT.ignited] < 0.5 or cyl[CYL.fuel_mass] <= 0.0:
        return
    dur = ev[EVENT.duration]
    t0 = (theta_old - ev[EVENT.theta_ign]) / dur
    t1 = (theta_old + h - ev[EVENT.theta_ign]) / dur
    if t0 >= ev[EVENT.tau_end]:
        return
    if t0 < 0.0:
        t0 = 0.0
    b, k1, k2, k3, k4 = ev[EVENT.beta], ev[EVENT.k1], ev[EVENT.k2], ev[EVENT.k3], ev[EVENT.k4]
    exact = cyl[CYL.fuel_mass] * (
        burned_fraction_kernel(t1, b, k1, k2, k3, k4)
        - burned_fraction_kernel(t0, b, k1, k2, k3, k4)
    )
    d = exact - (y[STATE.mf] - mf_old)
    if d == 0.0:
        return
    m = y[STATE.m]
    T = y[STATE.T]
    phi = y[STATE.phi]
    f_s = gas[_gas.I_FS]
    u = _gas.props_kernel(T, phi, gas)[4]
    h_f = _gas.fuel_enthalpy_kernel(cyl[CYL.t_fuel], gas)
    m_new = m + d
    x_new = (_gas.burned_fuel_fraction_kernel(phi, f_s) * m + d) / m_new
    phi_new = x_new / (f_s * (1.0 - x_new))
    y[STATE.T] = _gas.temperature_from_u_kernel((m * u + d * h_f) / m_new, phi_new, gas, T)
    y[STATE.m] = m_new
    y[STATE.phi] = phi_new
    y[STATE.mf] += d
    y[STATE.hf] += d * h_f


@kernel
def soi_event_kernel(theta_old, h, y, omega, cyl, comb, ev, gas):
    """Start of injection inside the step theta_old -> theta_old + h [rad]: restart the delay integral at SOI.

    The RHS switches the Livengood-Wu integrand 1/tau_id on at ``theta >= SOI``, so within the
    step that contains SOI the stages sample it as a step function and the integral is
    quantized to the stage points (at 1 degCA the ignition angle moved in 0.3-0.7 degCA stairs
    as SOI moved smoothly). After that step the integral is replaced by its value over the
    part of the step after SOI, the integrand taken at the step's end state:
    y_ID = (theta_end - SOI) / (omega tau_id(p_end, T_end)). Call before
    :func:`ignition_event_kernel`, which then interpolates the ignition from SOI.
    """
    th1 = theta_old + h
    soi = ev[EVENT.theta_soi]
    if ev[EVENT.ignited] > 0.5 or cyl[CYL.fuel_mass] <= 0.0 or not (theta_old < soi <= th1):
        return
    p = _volume_pressure_kernel(th1, y, cyl, gas)[1]
    tau = ignition_delay_kernel(
        p, y[STATE.T], comb[CP_DELAY_A], comb[CP_DELAY_N], comb[CP_DELAY_TA]
    )
    y[STATE.id] = (th1 - soi) / (omega * tau)


@inline_kernel
def step_events_kernel(
    theta_old, h, theta_new, id_old, mf_old, y, omega, cyl, comb, ev, gas, fuel_next
):
    """Events after a step theta_old -> theta_new = theta_old + h [rad] of a loop that runs
    through inlet closures (the engine model's cylinders, each at its own phase).

    Restarts the delay integral at SOI (:func:`soi_event_kernel`), detects ignition (delay
    integral crossing 1; ``id_old`` = y[STATE.id] before the step,
    :func:`ignition_event_kernel`) and the crossing of inlet-valve closure IVC + 4 pi j. At
    that crossing the cycle's fuel ``fuel_next`` [kg] is set, :func:`ivc_event_kernel` gives
    the new Woschni reference and resets the combustion (SOI put 1e-9 rad before its angle),
    and the burned-fuel accumulator y[STATE.mf] is kept (the engine model sums it over its own
    cycle). IVC usually falls on a step node (570 degCA at 1 degCA steps): the crossing is
    tested against IVC - 1e-9 rad (:data:`_EVENT_NUDGE`), so a node at IVC within round-off
    is always the crossing node; with the bare IVC, whether the node's floating-point angle
    was just before or just after it depended on the round-off of the absolute angle (it
    grows by 4 pi per cycle), and IVC moved by one step over stretches of cycles (wall heat
    0.06 %; docs/design.md, "Periodic steady state"). ``theta_new`` is passed (not
    recomputed from theta_old + h) so the caller's node angles are used exactly.
    Returns 1 if IVC was crossed, else 0.
    """
    soi_event_kernel(theta_old, h, y, omega, cyl, comb, ev, gas)
    ignition_event_kernel(theta_old, h, id_old, y[STATE.id], omega, comb, ev, cyl)
    burn_step_kernel(theta_old, h, mf_old, y, cyl, ev, gas)
    ivc = cyl[CYL.ivc] * math.pi / 180.0 - _EVENT_NUDGE
    j_old = math.floor((theta_old - ivc) / _FOUR_PI)
    j_new = math.floor((theta_new - ivc) / _FOUR_PI)
    if j_new > j_old:
        cyl[CYL.fuel_mass] = fuel_next
        mf_acc = y[STATE.mf]
        ivc_event_kernel(theta_new, y, cyl, comb, ev, gas)
        y[STATE.mf] = mf_acc
        return 1
    return 0


@kernel
def _check_state(y, aux):
    T = y[STATE.T]
    if not math.isfinite(T):
        return ST_T_NONFINITE
    if T < 150.0 or T > 5000.0:
        return ST_T_RANGE
    if not (y[STATE.m] > 0.0) or not math.isfinite(y[STATE.m]):
        return ST_M
    if not (y[STATE.phi] >= -1.0e-6 and y[STATE.phi] <= 1.5):
        return ST_PHI
    return ST_OK


#: The harness' bundle for its step kernel (:func:`enginelab.rk.stepper`): speed [rad/s] and the arrays of
#: :func:`cylinder_rhs_kernel`.
HarnessArgs = namedtuple("HarnessArgs", "omega cyl cdt comb ev inlet exhaust gas aux")


@kernel
def harness_rhs_kernel(theta, y, a, dy):
    """:func:`cylinder_rhs_kernel` at the constant speed of the bundle ``a``; returns omega."""
    cylinder_rhs_kernel(
        theta, y, a.omega, a.cyl, a.cdt, a.comb, a.ev, a.inlet, a.exhaust, a.gas, dy, a.aux
    )
    return a.omega


#: The Runge-Kutta step of the harness (:func:`enginelab.rk.stepper`).
_harness_step = stepper(harness_rhs_kernel)


@njit(cache=True)
def integrate_cycle_kernel(
    theta_start,
    n_steps,
    h,
    y,
    omega,
    cyl,
    cdt,
    comb,
    ev,
    inlet,
    exhaust,
    gas,
    out_theta,
    out_y,
    out_aux,
    scheme=SCHEME_RK4,
):
    """Integrate one cycle of n_steps steps (``enginelab.rk`` scheme code) from IVC.

    Calls the IVC event at the start, resets the accumulators, records theta, y and aux
    at the n_steps + 1 nodes. Returns (status, step): status 0 = ok, else a ``ST_*`` code
    and the step at which the state left the physical range.
    """
    n = y.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    ytmp = np.empty(n)
    aux = np.empty(out_aux.shape[1])
    ivc_event_kernel(theta_start, y, cyl, comb, ev, gas)
    for i in range(STATE.w, N_Y):
        y[i] = 0.0
    args = HarnessArgs(omega, cyl, cdt, comb, ev, inlet, exhaust, gas, aux)
    inv = 1.0 / omega
    theta = theta_start
    for s in range(n_steps + 1):
        out_theta[s] = theta
        for i in range(n):
            out_y[s, i] = y[i]
        harness_rhs_kernel(theta, y, args, k1)
        for i in range(aux.shape[0]):
            out_aux[s, i] = aux[i]
        if s == n_steps:
            break
        if not (aux[AUX.p] > 0.0) or not math.isfinite(aux[AUX.p]):
            return ST_P, s
        id_old = y[STATE.id]
        mf_old = y[STATE.mf]
        ce, cb = step_invariants_kernel(y, gas)
        _harness_step(scheme, theta, h, y, args, k1, inv, k2, k3, k4, ytmp)
        conserve_step_kernel(y, gas, ce, cb)
        soi_event_kernel(theta, h, y, omega, cyl, comb, ev, gas)
        ignition_event_kernel(theta, h, id_old, y[STATE.id], omega, comb, ev, cyl)
        burn_step_kernel(theta, h, mf_old, y, cyl, ev, gas)
        theta = theta_start + (s + 1) * h
        st = _check_state(y, aux)
        if st != ST_OK:
            out_theta[s + 1] = theta
            for i in range(n):
                out_y[s + 1, i] = y[i]
            return st, s + 1
    return ST_OK, n_steps


# ============================================================================ Python side
def pack_cylinder(engine, fuel_mass=0.0, fuel=None, *, valves=True, heat_transfer=True):
    """Packed parameter arrays (cyl, cdt, comb, gas) of one cylinder of ``engine``.

    Parameters
    ----------
    engine : Engine
        With [geometry], [timing], [valves], [combustion], [heat_transfer].
    fuel_mass : float
        Fuel per cycle. [kg]
    fuel : str, optional
        Fuel name in data/fuels.toml; default ``engine.combustion.fuel``.
    valves, heat_transfer : bool
        False shuts the valves / makes the walls adiabatic (for closed-cycle checks).
    """
    engine.require("timing", "valves", "combustion", "heat_transfer")
    g, t, v, ht = engine.geometry, engine.timing, engine.valves, engine.heat_transfer
    fuel = engine.combustion.fuel if fuel is None else fuel
    fp = _gas.fuel_properties(fuel)
    cyl = np.zeros(N_CY)
    cyl[CYL.bore] = g.bore
    cyl[CYL.crank] = g.crank_radius
    cyl[CYL.conrod] = g.conrod_length
    cyl[CYL.vc] = g.clearance_volume
    cyl[CYL.ap] = g.piston_area
    cyl[CYL.vd] = g.swept_volume
    cyl[CYL.stroke] = g.stroke
    cyl[CYL.ivo], cyl[CYL.ivc] = t.ivo_deg % 720.0, t.ivc_deg % 720.0
    cyl[CYL.evo], cyl[CYL.evc] = t.evo_deg % 720.0, t.evc_deg % 720.0
    cyl[CYL.in_lift], cyl[CYL.in_d] = v.inlet_max_lift, v.inlet_diameter
    cyl[CYL.ex_lift], cyl[CYL.ex_d] = v.exhaust_max_lift, v.exhaust_diameter
    cyl[CYL.n_in] = v.n_inlet if valves else 0.0
    cyl[CYL.n_ex] = v.n_exhaust if valves else 0.0
    cyl[CYL.stem] = v.stem_diameter
    cyl[CYL.ht_mult] = ht.multiplier if heat_transfer else 0.0
    cyl[CYL.t_piston], cyl[CYL.t_head], cyl[CYL.t_liner] = (
        ht.piston_temperature,
        ht.head_temperature,
        ht.liner_temperature,
    )
    cyl[CYL.n_mot] = ht.motored_polytropic_exponent
    cyl[CYL.fuel_mass] = fuel_mass
    cyl[CYL.t_fuel] = fp.injection_temperature
    cyl[CYL.lhv] = fp.lhv
    cyl[CYL.woschni_b] = woschni_bore_factor(g.bore)
    cyl[CYL.ramp_lift], cyl[CYL.ramp_deg] = v.ramp_lift, v.ramp_deg
    for w in ("head", "piston", "liner"):
        cyl[getattr(CYL, f"r_{w}")] = wall_resistance_kernel(
            getattr(ht, f"{w}_wall_thickness"),
            getattr(ht, f"{w}_wall_conductivity"),
            getattr(ht, f"{w}_coolant_htc"),
        )
        cyl[getattr(CYL, f"tc_{w}")] = getattr(ht, f"{w}_coolant_temperature")
    ld = np.asarray(v.cd_lift_over_d, dtype=float)
    ci = np.asarray(v.cd_inlet, dtype=float)
    ce = np.asarray(v.cd_exhaust, dtype=float)
    if not (ld.shape == ci.shape == ce.shape) or ld.size < 1:
        raise InputError(
            f"{engine.source}: valves.cd_lift_over_d, cd_inlet and cd_exhaust must have the same length"
        )
    if np.any(np.diff(ld) <= 0):
        raise InputError(f"{engine.source}: valves.cd_lift_over_d must increase strictly")
    if np.any(ci <= 0) or np.any(ci > 1) or np.any(ce <= 0) or np.any(ce > 1):
        raise InputError(f"{engine.source}: valve discharge coefficients must be in (0, 1]")
    cdt = np.ascontiguousarray(np.vstack([ld, ci, ce]))
    comb = parameters_from_engine(engine)
    return cyl, cdt, comb, _gas.gas_coefficients(fuel)


def _check_timing(engine):
    t = engine.timing
    for key in ("ivo_deg", "ivc_deg", "evo_deg", "evc_deg"):
        val = getattr(t, key)
        if not (-360.0 <= val <= 720.0):
            raise InputError(
                f"{engine.source}: timing.{key} = {val} is outside the cycle; give it in 0..720 degCA "
                f"(0 = firing TDC) or -360..360"
            )
    inlet_open = (t.ivc_deg - t.ivo_deg) % 720.0
    exhaust_open = (t.evc_deg - t.evo_deg) % 720.0
    if not (0 < inlet_open < 360) or not (0 < exhaust_open < 360):
        raise InputError(
            f"{engine.source}: valve timing gives an open period of {inlet_open:g} (inlet) / "
            f"{exhaust_open:g} (exhaust) degCA; each must be between 0 and 360 degCA"
        )
    soi = (t.injection_start_deg - t.ivc_deg) % 720.0
    evo = (t.evo_deg - t.ivc_deg) % 720.0
    if not soi < evo:
        raise InputError(
            f"{engine.source}: timing.injection_start_deg = {t.injection_start_deg} must lie between "
            f"inlet closure ({t.ivc_deg}) and exhaust opening ({t.evo_deg})"
        )


def _plenum(name, state):
    try:
        vals = [float(x) for x in state]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be (p [Pa], T [K]) or (p, T, Phi), got {state!r}") from None
    if len(vals) == 2:
        vals.append(float("nan"))
    if len(vals) != 3:
        raise InputError(f"{name} must be (p [Pa], T [K]) or (p, T, Phi), got {state!r}")
    p, T, phi = vals
    if not (math.isfinite(p) and p > 0):
        raise InputError(f"{name} pressure must be > 0 Pa, got {p!r} (give Pa: 3.7 bar = 3.7e5)")
    if p < 1000.0:
        raise InputError(
            f"{name} pressure {p!r} Pa is below 0.01 bar: give it in Pa (3.7 bar = 3.7e5), not bar"
        )
    if not (math.isfinite(T) and 150.0 < T < 3000.0):
        raise InputError(f"{name} temperature must be in 150-3000 K, got {T!r} (give K, not degC)")
    if not math.isnan(phi) and not (0.0 <= phi <= 1.0):
        raise InputError(f"{name} equivalence ratio Phi must be in 0..1, got {phi!r}")
    return p, T, phi


class CylinderResult:
    """Result of :func:`simulate_cylinder`.

    Attributes
    ----------
    trace : pandas.DataFrame
        Last (converged) cycle, one row per step, sorted by ``theta_deg`` in 0..720
        (0 = firing TDC); units in the column names and in ``trace.attrs['units']``.
    summary : pandas.DataFrame
        One row per quantity, columns ``value`` and ``unit``.
    cycles : pandas.DataFrame
        Per-cycle history (IMEP, p_max, trapped mass, balances) until convergence.
    """

    def __init__(self, trace, summary, cycles, raw):
        self.trace = trace
        self.summary = summary
        self.cycles = cycles
        self.raw = raw

    def __getitem__(self, key):
        return self.summary.loc[key, "value"]

    def __repr__(self):
        return "CylinderResult\n" + self.summary.to_string()


def simulate_cylinder(
    engine,
    *,
    speed_rpm,
    fuel_mass,
    inlet,
    exhaust,
    step_deg=0.5,
    cycles=None,
    max_cycles=30,
    tol=1.0e-4,
    fuel=None,
    valves=True,
    heat_transfer=True,
    initial_temperature=None,
    scheme="rk4",
):
    """Single cylinder between two fixed-state plenums, run to cyclic convergence.

    Parameters
    ----------
    engine : Engine or str
        Engine description (name or TOML path) with the thermodynamic tables.
    speed_rpm : float
        Engine speed (constant). [rpm]
    fuel_mass : float
        Fuel injected per cycle (0 = motored). [kg]
    inlet, exhaust : tuple
        Plenum states (p [Pa], T [K]) or (p [Pa], T [K], Phi [-]).
    step_deg : float
        Integration step. [deg]
    cycles : int, optional
        Run exactly this many cycles; default: until the IMEP, trapped mass and IVC
        temperature change by less than ``tol`` (relative) between cycles, at most ``max_cycles``.
    fuel : str, optional
        Fuel name (default ``engine.combustion.fuel``).
    valves, heat_transfer : bool
        False shuts the valves / switches off wall heat transfer (closed-cycle checks).
    initial_temperature : float, optional
        Gas temperature at the first IVC; default the inlet temperature. [K]
    scheme : {"rk4", "rk3", "rk2"}
        Classical RK4 (default), Kutta's RK3 (the engine model's scheme, 3/4 of the cost) or
        Heun's RK2 (half the cost); ``benchmarks/bench_cylinder.py`` prints their accuracy.

    Returns
    -------
    CylinderResult
        ``trace`` per-step DataFrame, ``summary`` (IMEP, p_max and its angle, trapped
        mass, residual fraction, indicated efficiency, exhaust enthalpy flow, balance
        residuals), ``cycles`` (convergence history).

    Notes
    -----
    Each cycle runs from inlet-valve closure to the next (720 degCA). The energy residual is
    ``(m_f h_f + H_in + H_ex - Q - W - dU) / (m_f LHV)`` with absolute enthalpies (for a
    motored cycle it is divided by the inlet-valve enthalpy throughput instead); the mass
    residual is ``(m_end - m_start - M_in - M_ex - m_f) / m_trapped``.
    """
    from .engine import Engine

    engine = Engine.load(engine)
    try:
        speed_rpm = float(speed_rpm)
        fuel_mass = float(fuel_mass)
        step_deg = float(step_deg)
    except (TypeError, ValueError):
        raise InputError(
            "simulate_cylinder: speed_rpm, fuel_mass and step_deg must be numbers"
        ) from None
    if not (math.isfinite(speed_rpm) and speed_rpm > 0):
        raise InputError(f"simulate_cylinder: speed_rpm must be > 0, got {speed_rpm!r}")
    if not (math.isfinite(fuel_mass) and fuel_mass >= 0):
        raise InputError(
            f"simulate_cylinder: fuel_mass must be >= 0 kg per cycle, got {fuel_mass!r}"
        )
    if fuel_mass > 0.05:
        raise InputError(
            f"simulate_cylinder: fuel_mass = {fuel_mass!r} kg per cycle is not physical; give kg "
            f"(0.52 g = 0.52e-3)"
        )
    if not (0.01 <= step_deg <= 5.0):
        raise InputError(f"simulate_cylinder: step_deg must be in 0.01-5 degCA, got {step_deg!r}")
    if abs(720.0 / step_deg - round(720.0 / step_deg)) > 1e-9:
        raise InputError(
            f"simulate_cylinder: step_deg = {step_deg} must divide 720 degCA into whole steps"
        )
    if scheme not in _SCHEMES:
        raise InputError(
            f"simulate_cylinder: scheme must be one of {sorted(_SCHEMES)}, got {scheme!r}"
        )
    if cycles is not None and (int(cycles) != cycles or cycles < 1):
        raise InputError(f"simulate_cylinder: cycles must be a whole number >= 1, got {cycles!r}")
    engine.require("timing", "valves", "combustion", "heat_transfer")
    _check_timing(engine)
    p_in, T_in, phi_in = _plenum("inlet", inlet)
    p_ex, T_ex, phi_ex = _plenum("exhaust", exhaust)
    phi_in = 0.0 if math.isnan(phi_in) else phi_in
    follow_exhaust = math.isnan(
        phi_ex
    )  # exhaust plenum takes the composition of the cylinder's outflow
    phi_ex = 0.0 if follow_exhaust else phi_ex
    T0 = T_in if initial_temperature is None else float(initial_temperature)
    if not (150.0 < T0 < 3000.0):
        raise InputError(
            f"simulate_cylinder: initial_temperature must be in 150-3000 K, got {T0!r}"
        )

    cyl, cdt, comb, gas = pack_cylinder(
        engine, fuel_mass, fuel, valves=valves, heat_transfer=heat_transfer
    )
    omega = math.pi * speed_rpm / 30.0
    n_steps = int(round(720.0 / step_deg))
    h = math.radians(step_deg)
    inlet_st = np.empty(N_PL)
    exhaust_st = np.empty(N_PL)
    plenum_state_kernel(p_in, T_in, phi_in, gas, inlet_st)
    plenum_state_kernel(p_ex, T_ex, phi_ex, gas, exhaust_st)
    theta0 = math.radians(cyl[CYL.ivc])
    V0 = cyl[CYL.vc] + cyl[CYL.ap] * piston_position_kernel(theta0, cyl[CYL.crank], cyl[CYL.conrod])
    R0 = _gas.props_kernel(T0, phi_in, gas)[0]
    y = np.zeros(N_Y)
    y[STATE.m] = p_in * V0 / (R0 * T0)
    y[STATE.T] = T0
    y[STATE.phi] = phi_in
    ev = np.zeros(N_EV)
    out_theta = np.empty(n_steps + 1)
    out_y = np.empty((n_steps + 1, N_Y))
    out_aux = np.empty((n_steps + 1, N_AUX))

    history = []
    n_run = int(cycles) if cycles is not None else int(max_cycles)
    converged = False
    for k in range(n_run):
        y_start = y.copy()
        theta_start = theta0 + k * _FOUR_PI
        status, step = integrate_cycle_kernel(
            theta_start,
            n_steps,
            h,
            y,
            omega,
            cyl,
            cdt,
            comb,
            ev,
            inlet_st,
            exhaust_st,
            gas,
            out_theta,
            out_y,
            out_aux,
            _SCHEMES[scheme],
        )
        if status != ST_OK:
            ang = math.degrees(out_theta[step]) % 720.0
            bad = {
                ST_T_NONFINITE: ("T", out_y[step, STATE.T]),
                ST_T_RANGE: ("T", out_y[step, STATE.T]),
                ST_M: ("m", out_y[step, STATE.m]),
                ST_P: ("p", out_aux[step, AUX.p]),
                ST_PHI: ("Phi", out_y[step, STATE.phi]),
            }[status]
            raise SimulationError(
                f"cylinder integration diverged in cycle {k + 1} at {ang:.1f} degCA (0 = firing TDC): "
                f"{_STATUS_TEXT[status]} ({bad[0]} = {bad[1]:.6g}); try a smaller step_deg or check the inputs"
            )
        rec = _cycle_record(out_theta, out_y, out_aux, y_start, ev, cyl, gas, n_steps, k + 1)
        history.append(rec)
        d_phi = 0.0
        if follow_exhaust and rec["exhaust_phi"] > 0:
            d_phi = abs(rec["exhaust_phi"] - exhaust_st[PLENUM.phi])
            plenum_state_kernel(p_ex, T_ex, rec["exhaust_phi"], gas, exhaust_st)
        if cycles is None and k > 0:
            prev = history[-2]
            d_imep = abs(rec["imep_bar"] - prev["imep_bar"]) / max(abs(rec["imep_bar"]), 1.0)
            d_m = abs(rec["trapped_mass_kg"] - prev["trapped_mass_kg"]) / rec["trapped_mass_kg"]
            d_t = abs(rec["T_ivc_K"] - prev["T_ivc_K"]) / rec["T_ivc_K"]
            if max(d_imep, d_m, d_t, d_phi) < tol:
                converged = True
                break
    hist = pd.DataFrame(history).set_index("cycle")
    trace = _trace_frame(out_theta, out_y, out_aux, cyl, omega)
    summary = _summary(
        history[-1], len(history), converged if cycles is None else None, speed_rpm, cyl, exhaust_st
    )
    raw = dict(
        theta=out_theta.copy(), y=out_y.copy(), aux=out_aux.copy(), ev=ev.copy(), cyl=cyl, gas=gas
    )
    return CylinderResult(trace, summary, hist, raw)


def _cycle_record(out_theta, out_y, out_aux, y_start, ev, cyl, gas, n_steps, k):
    y_end = out_y[n_steps]
    y0 = out_y[0]
    u0 = _gas.props_kernel(y0[STATE.T], y0[STATE.phi], gas)[4]
    u1 = _gas.props_kernel(y_end[STATE.T], y_end[STATE.phi], gas)[4]
    dU = y_end[STATE.m] * u1 - y0[STATE.m] * u0
    W = y_end[STATE.w]
    Q = y_end[STATE.q]
    m_f = y_end[STATE.mf]
    inflow = y_end[STATE.hin] + y_end[STATE.hex] + y_end[STATE.hf]
    e_res = inflow - Q - W - dU
    scale = m_f * cyl[CYL.lhv] if m_f > 0 else max(abs(y_end[STATE.hin]), abs(W), 1e-30)
    m_res = y_end[STATE.m] - y0[STATE.m] - y_end[STATE.min] - y_end[STATE.mex] - m_f
    i_max = int(np.argmax(out_aux[:, AUX.p]))
    f_s = gas[_gas.I_FS]
    # residual fraction: burned-fuel mass fraction at IVC over that of the cylinder gas at EVO
    deg = np.degrees(out_theta) % 720.0
    i_evo = int(np.argmin(np.abs(((deg - cyl[CYL.evo]) + 360.0) % 720.0 - 360.0)))
    x_ivc = _gas.burned_fuel_fraction_kernel(y0[STATE.phi], f_s)
    phi_evo = out_y[i_evo, STATE.phi]
    x_evo = _gas.burned_fuel_fraction_kernel(phi_evo, f_s)
    m_out = -y_end[STATE.mex]
    if m_out > 0:
        x_out = min(max(-y_end[STATE.fbex] / m_out, 0.0), 0.99)
        phi_out = x_out / (f_s * (1.0 - x_out))
        h_out = -y_end[STATE.hex] / m_out
        T_out = _gas.temperature_from_h_kernel(h_out, phi_out, gas, 700.0)
        h_sens = m_out * (h_out - _gas.enthalpy_kernel(298.15, phi_out, gas))
    else:
        phi_out, T_out, h_sens = 0.0, float("nan"), 0.0
    return dict(
        cycle=k,
        exhaust_phi=phi_out,
        exhaust_T_mean_K=T_out,
        exhaust_sensible_enthalpy_J=h_sens,
        imep_bar=W / cyl[CYL.vd] / BAR,
        p_max_bar=out_aux[i_max, AUX.p] / BAR,
        theta_pmax_deg=((deg[i_max] + 360.0) % 720.0) - 360.0,
        trapped_mass_kg=y0[STATE.m],
        T_ivc_K=y0[STATE.T],
        phi_ivc=y0[STATE.phi],
        residual_fraction=(x_ivc / x_evo) if x_evo > 0 else 0.0,
        work_J=W,
        wall_heat_J=Q,
        fuel_burned_kg=m_f,
        inlet_mass_kg=y_end[STATE.min],
        exhaust_mass_kg=y_end[STATE.mex],
        inlet_enthalpy_J=y_end[STATE.hin],
        exhaust_enthalpy_J=y_end[STATE.hex],
        fuel_enthalpy_J=y_end[STATE.hf],
        delta_U_J=dU,
        energy_residual=e_res / scale,
        mass_residual=m_res / y0[STATE.m],
        ignition_deg=(((math.degrees(ev[EVENT.theta_ign]) % 720.0) + 360.0) % 720.0 - 360.0)
        if ev[EVENT.ignited]
        else float("nan"),
        ignition_delay_ms=ev[EVENT.tau_id] * MS_PER_S if ev[EVENT.ignited] else float("nan"),
        premixed_fraction=ev[EVENT.beta] if ev[EVENT.ignited] else float("nan"),
        phi_overall=ev[EVENT.phi_overall],
    )


_TRACE_UNITS = {
    "theta_deg": "degCA, 0 = firing TDC, 0..720",
    "p_bar": "bar",
    "T_K": "K",
    "V_dm3": "dm^3",
    "m_g": "g",
    "phi": "-",
    "mdot_inlet_kg_s": "kg/s, + into cylinder",
    "mdot_exhaust_kg_s": "kg/s, + into cylinder",
    "hdot_inlet_W": "W, + into cylinder",
    "hdot_exhaust_W": "W, + into cylinder",
    "burn_rate_kg_s": "kg/s",
    "hrr_J_deg": "J/degCA (mdot_f LHV / omega)",
    "hrr_W": "W",
    "x_burned": "-",
    "q_wall_W": "W, gas -> walls",
    "heat_flux_W_m2": "W/m^2 (mean over gas-side area)",
    "h_woschni_W_m2K": "W/(m^2 K)",
    "work_J": "J, cumulative from 0 degCA",
    "area_inlet_mm2": "mm^2 (C_d A)",
    "area_exhaust_mm2": "mm^2 (C_d A)",
}


def _trace_frame(out_theta, out_y, out_aux, cyl, omega):
    deg = np.degrees(out_theta[:-1]) % 720.0
    order = np.argsort(deg, kind="stable")
    dW = np.diff(out_y[:, STATE.w])  # work of each step (from node i to i+1)
    # cumulative work from 0 degCA: reorder the step increments and cumulate
    dW_sorted = dW[order]
    work = np.concatenate([[0.0], np.cumsum(dW_sorted)[:-1]])
    a = out_aux[:-1][order]
    y = out_y[:-1][order]
    m_f = cyl[CYL.fuel_mass]
    df = pd.DataFrame(
        {
            "theta_deg": deg[order],
            "p_bar": a[:, AUX.p] / BAR,
            "T_K": y[:, STATE.T],
            "V_dm3": a[:, AUX.V] * L_PER_M3,
            "m_g": y[:, STATE.m] * G_PER_KG,
            "phi": y[:, STATE.phi],
            "mdot_inlet_kg_s": a[:, AUX.mdot_in],
            "mdot_exhaust_kg_s": a[:, AUX.mdot_ex],
            "hdot_inlet_W": a[:, AUX.h_in],
            "hdot_exhaust_W": a[:, AUX.h_ex],
            "burn_rate_kg_s": a[:, AUX.mdot_f],
            "hrr_W": a[:, AUX.hrr],
            "x_burned": y[:, STATE.mf] / m_f if m_f > 0 else np.zeros(len(order)),
            "q_wall_W": a[:, AUX.qwall],
            "heat_flux_W_m2": a[:, AUX.qwall] / a[:, AUX.area],
            "h_woschni_W_m2K": a[:, AUX.hcoef],
            "work_J": work,
            "area_inlet_mm2": a[:, AUX.a_in] * MM2_PER_M2,
            "area_exhaust_mm2": a[:, AUX.a_ex] * MM2_PER_M2,
        }
    )
    df.insert(df.columns.get_loc("hrr_W") + 1, "hrr_J_deg", a[:, AUX.hrr] / (omega * _RAD2DEG))
    df.attrs["units"] = dict(_TRACE_UNITS)
    return df


def _summary(rec, n_cycles, converged, speed_rpm, cyl, exhaust_st):
    t_cycle = 120.0 / speed_rpm
    rows = [
        ("imep_bar", rec["imep_bar"], "bar"),
        ("p_max_bar", rec["p_max_bar"], "bar"),
        ("theta_pmax_deg", rec["theta_pmax_deg"], "degCA after firing TDC"),
        ("trapped_mass_g", rec["trapped_mass_kg"] * G_PER_KG, "g"),
        ("T_ivc_K", rec["T_ivc_K"], "K"),
        ("residual_fraction", rec["residual_fraction"], "- (mass fraction of residual gas at IVC)"),
        ("fuel_burned_g", rec["fuel_burned_kg"] * G_PER_KG, "g per cycle"),
        ("indicated_power_kW", rec["work_J"] / t_cycle / KW, "kW"),
        (
            "indicated_efficiency",
            rec["work_J"] / (cyl[CYL.fuel_mass] * cyl[CYL.lhv])
            if cyl[CYL.fuel_mass] > 0
            else float("nan"),
            "- (W / m_f LHV)",
        ),
        (
            "isfc_g_kWh",
            cyl[CYL.fuel_mass] * G_PER_KG / (rec["work_J"] / KWH)
            if rec["work_J"] > 0 and cyl[CYL.fuel_mass] > 0
            else float("nan"),
            "g/kWh",
        ),
        ("air_mass_flow_kg_s", rec["inlet_mass_kg"] / t_cycle, "kg/s (net, inlet valves)"),
        (
            "exhaust_mass_flow_kg_s",
            -rec["exhaust_mass_kg"] / t_cycle,
            "kg/s (net, out through exhaust valves)",
        ),
        (
            "exhaust_absolute_enthalpy_flow_W",
            -rec["exhaust_enthalpy_J"] / t_cycle,
            "W (absolute enthalpy incl. formation, net out through exhaust valves; may be < 0)",
        ),
        (
            "exhaust_sensible_enthalpy_flow_W",
            rec["exhaust_sensible_enthalpy_J"] / t_cycle,
            "W (net out, above 25 degC at the outflow's mean composition)",
        ),
        ("exhaust_T_mean_K", rec["exhaust_T_mean_K"], "K (enthalpy-averaged outflow)"),
        ("exhaust_phi", rec["exhaust_phi"], "- (mean Phi of the outflow)"),
        ("wall_heat_J", rec["wall_heat_J"], "J per cycle"),
        ("ignition_deg", rec["ignition_deg"], "degCA after firing TDC"),
        ("ignition_delay_ms", rec["ignition_delay_ms"], "ms"),
        ("premixed_fraction", rec["premixed_fraction"], "- (Watson beta)"),
        ("energy_residual", rec["energy_residual"], "- (of m_f LHV)"),
        ("mass_residual", rec["mass_residual"], "- (of trapped mass)"),
        ("cycles_run", n_cycles, "-"),
        (
            "converged",
            float("nan") if converged is None else float(converged),
            "1 = cyclic convergence reached",
        ),
    ]
    return pd.DataFrame(rows, columns=["quantity", "value", "unit"]).set_index("quantity")
