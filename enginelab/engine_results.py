"""Results of the whole-engine model: per-cycle and crank-angle tables, balances, plots.

The layer above :mod:`enginelab.engine_kernels`: it reads the integrated state (layouts
:data:`~enginelab.engine_kernels.HEAD`, :data:`~enginelab.engine_kernels.BLOCK`, ...) of an
:class:`enginelab.engine_model.EngineRun` and turns it into pandas tables in user units, and
holds the result classes of the drivers (:class:`SteadyResult`, :class:`TransientResult`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import cylinder as _cyl
from . import friction as _fr
from . import gas as _gas
from . import valves as _valves
from .engine_kernels import BLOCK, CYCLE, HEAD, N_CYC_SCALARS, N_HEAD, NB, REC, REC_CYL, SYS
from .indicating import _own
from .units import BAR, G_PER_KG, KJ, KW, KWH, L_PER_M3, MG_PER_KG, ZERO_CELSIUS


def cycle_result(run, Y0) -> dict:
    """The results of the cycle a run has just integrated (``Y0``: the state at its start)."""
    m = run.m
    Y = run.Y
    nc = m.nc
    eng = m.engine
    vd_tot = eng.geometry.total_swept_volume
    co = run.cyc_out
    t_cyc = co[CYCLE.cycle_time]
    w_gas = sum(Y[N_HEAD + k * NB + BLOCK.wgas] for k in range(nc))
    w_fr_c = np.array([[Y[N_HEAD + k * NB + BLOCK.fr0 + i] for i in range(6)] for k in range(nc)])
    w_fr = w_fr_c.sum()
    w_brake = w_gas - w_fr
    fuel = sum(Y[N_HEAD + k * NB + _cyl.STATE.mf] for k in range(nc))
    q_wall = sum(Y[N_HEAD + k * NB + _cyl.STATE.q] for k in range(nc))
    h_in = sum(Y[N_HEAD + k * NB + _cyl.STATE.hin] for k in range(nc))
    h_ex = sum(Y[N_HEAD + k * NB + _cyl.STATE.hex] for k in range(nc))
    h_f = sum(Y[N_HEAD + k * NB + _cyl.STATE.hf] for k in range(nc))
    m_in = sum(Y[N_HEAD + k * NB + _cyl.STATE.min] for k in range(nc))
    m_ex = sum(Y[N_HEAD + k * NB + _cyl.STATE.mex] for k in range(nc))
    w_ind_cyl = sum(Y[N_HEAD + k * NB + _cyl.STATE.w] for k in range(nc))
    omega_mean = 4.0 * math.pi / t_cyc
    speed_rpm = omega_mean * 30.0 / math.pi
    m_c = Y[HEAD.a_mc]
    m_t = Y[HEAD.a_mt]
    res = dict(
        cycle=run.cycle_index,
        time_s=Y[HEAD.t],
        speed_rpm=speed_rpm,
        speed_end_rpm=Y[HEAD.w] * 30 / math.pi,
        tc_speed_rpm=Y[HEAD.wtc] * 30 / math.pi,
        charge_air_pressure_bar=co[CYCLE.p_ir_mean] / BAR,
        exhaust_receiver_pressure_bar=co[CYCLE.p_er_mean] / BAR,
        charge_air_temperature_C=Y[HEAD.ir_t] - ZERO_CELSIUS,
        exhaust_receiver_temperature_C=Y[HEAD.er_t] - ZERO_CELSIUS,
        fuel_per_cycle_mg=co[CYCLE.fuel_mean] * MG_PER_KG,
        fuel_burned_g=fuel * G_PER_KG,
        limiter_active=bool(co[CYCLE.limiter] > 0.5),
        imep_bar=w_gas / vd_tot / BAR,
        fmep_bar=w_fr / vd_tot / BAR,
        bmep_bar=w_brake / vd_tot / BAR,
        brake_power_kW=w_brake / t_cyc / KW,
        indicated_power_kW=w_gas / t_cyc / KW,
        friction_power_kW=w_fr / t_cyc / KW,
        load_power_kW=Y[HEAD.a_wload] / t_cyc / KW,
        air_flow_kg_s=m_c / t_cyc,
        turbine_flow_kg_s=m_t / t_cyc,
        compressor_power_kW=Y[HEAD.a_pc] / t_cyc / KW,
        turbine_power_kW=Y[HEAD.a_pt] / t_cyc / KW,
        surge_margin=Y[HEAD.a_sm] / (4 * math.pi),
        surge_margin_min=co[CYCLE.surge_margin_min],
        turbine_outlet_temperature_C=(Y[HEAD.a_t4] / m_t - ZERO_CELSIUS)
        if m_t > 0
        else float("nan"),
        cooler_outlet_temperature_C=(Y[HEAD.a_tc2] / m_c - ZERO_CELSIUS)
        if m_c > 0
        else float("nan"),
        p_max_bar=co[N_CYC_SCALARS : N_CYC_SCALARS + nc].max() / BAR,
        compressor_pressure_ratio=co[CYCLE.p2_mean] / run.sp[SYS.p_amb],
        compressor_efficiency=co[CYCLE.eta_c_mean],
        turbine_efficiency=co[CYCLE.eta_t_mean],
        turbine_pressure_ratio=co[CYCLE.p_er_mean] / run.sp[SYS.p_t_out],
        compressor_corrected_flow_kg_s=(m_c / t_cyc)
        * math.sqrt(run.sp[SYS.t_amb] / run.sp[SYS.t_ref])
        / (run.sp[SYS.p_amb] / run.sp[SYS.p_ref]),
        compressor_corrected_speed_rpm=Y[HEAD.wtc]
        * 30
        / math.pi
        / math.sqrt(run.sp[SYS.t_amb] / run.sp[SYS.t_ref]),
        # undefined at no load (below 0.1 % of the rated power it printed 3e8 g/kWh at idle)
        bsfc_g_kWh=(fuel * G_PER_KG) / (w_brake / KWH)
        if w_brake > 1e-3 * eng.engine.rated_power * t_cyc
        else float("nan"),
        wall_heat_kJ=q_wall / KJ,
        fuel_energy_kJ=fuel * m.lhv / KJ,
        inlet_valve_mass_g=m_in * G_PER_KG,
        exhaust_valve_mass_g=m_ex * G_PER_KG,
        _e_fix=co[CYCLE.energy_fix],
        _w_ind_cyl=w_ind_cyl,
        _h_in=h_in,
        _h_ex=h_ex,
        _h_f=h_f,
        _q=q_wall,
        _fuel=fuel,
        _m_c=m_c,
        _m_t=m_t,
        _m_in=m_in,
        _m_ex=m_ex,
        _w_fr_c=w_fr_c,
        _w_gas=w_gas,
        _t=t_cyc,
        _pmax=co[N_CYC_SCALARS : N_CYC_SCALARS + nc].copy(),
        _th_pmax=co[N_CYC_SCALARS + nc : N_CYC_SCALARS + 2 * nc].copy(),
        _hc=Y[HEAD.a_hc],
        _ht=Y[HEAD.a_ht],
        _pc=Y[HEAD.a_pc],
        _pt=Y[HEAD.a_pt],
        _fbt=Y[HEAD.a_fbt],
    )
    for i, name in enumerate(_fr.COMPONENTS):
        res[f"fmep_{name}_bar"] = w_fr_c[:, i].sum() / vd_tot / BAR
        res[f"torque_{name}_Nm"] = w_fr_c[:, i].sum() / (4 * math.pi)
        for k in range(nc):
            res[f"torque_{name}_cyl{k + 1}_Nm"] = w_fr_c[k, i] / (4 * math.pi)
    return res


# ------------------------------------------------------------------ crank table


def crank_table(run) -> pd.DataFrame:
    """The recorded cycle as a per-degCA table (cylinder 1 angle 0..720)."""
    m = run.m
    rh = run.rec_head
    rc = run.rec_cyl
    # absolute angle -> 0..720 of the cycle (rounded: 4 pi k in degrees is not exact)
    deg = np.mod(np.round(np.degrees(rh[:, REC.theta] - rh[0, REC.theta]), 6), 720.0)
    deg[-1] = 720.0 if deg[-1] == 0 else deg[-1]
    cols = {
        "theta_deg": deg,
        "time_s": rh[:, REC.time],
        "speed_rpm": rh[:, REC.speed] * 30 / math.pi,
        "tc_speed_rpm": rh[:, REC.tc] * 30 / math.pi,
        "p_inlet_receiver_bar": rh[:, REC.pir] / BAR,
        "T_inlet_receiver_K": rh[:, REC.tir],
        "p_exhaust_receiver_bar": rh[:, REC.per] / BAR,
        "T_exhaust_receiver_K": rh[:, REC.ter],
        "mdot_compressor_kg_s": rh[:, REC.mc],
        "mdot_turbine_kg_s": rh[:, REC.mt],
        "surge_margin": rh[:, REC.sm],
        "torque_gas_Nm": rh[:, REC.tqg],
        "torque_friction_Nm": rh[:, REC.tqf],
        "torque_brake_Nm": rh[:, REC.tqg] - rh[:, REC.tqf],
        "torque_load_Nm": rh[:, REC.tql],
    }
    for i, name in enumerate(_fr.COMPONENTS):
        cols[f"engine_{name}_Nm"] = rc[:, :, REC_CYL.fr0 + i].sum(axis=1)
    cols["engine_friction_total_Nm"] = rc[:, :, REC_CYL.fr0 : REC_CYL.fr0 + 6].sum(axis=(1, 2))
    names = {
        REC_CYL.p: ("p", 1 / BAR, "bar"),
        REC_CYL.T: ("T", 1.0, "K"),
        REC_CYL.V: ("V", L_PER_M3, "dm3"),
        REC_CYL.m: ("m", G_PER_KG, "g"),
        REC_CYL.phi: ("phi", 1.0, ""),
        REC_CYL.min: ("mdot_inlet", 1.0, "kg_s"),
        REC_CYL.mex: ("mdot_exhaust", 1.0, "kg_s"),
        REC_CYL.hrr: ("hrr", 1 / KW, "kW"),
        REC_CYL.qw: ("q_wall", 1 / KW, "kW"),
        REC_CYL.tqg: ("torque_gas", 1.0, "Nm"),
    }
    for k in range(m.nc):
        for j, (nm, f, u) in names.items():
            cols[f"cyl{k + 1}_{nm}" + (f"_{u}" if u else "")] = rc[:, k, j] * f
        for i, name in enumerate(_fr.COMPONENTS):
            cols[f"cyl{k + 1}_{name}_Nm"] = rc[:, k, REC_CYL.fr0 + i]
        cols[f"cyl{k + 1}_friction_total_Nm"] = rc[:, k, REC_CYL.fr0 : REC_CYL.fr0 + 6].sum(axis=1)
    df = pd.DataFrame(cols)
    df.attrs["note"] = (
        "theta_deg is the crank angle of cylinder 1 (0 = its firing TDC); cylinder k columns "
        "are at its own angle theta - offset_k"
    )
    return df


def cylinder_diagnostics(crank: pd.DataFrame, engine, gas, inlet_mass_kg=None) -> dict:
    """Gas-exchange and combustion figures of a recorded cycle, the mean over the cylinders.

    Each cylinder is read at its own crank angle (``theta - offset_k``, 0 = its firing TDC):

    * ``gross_imep_bar``: the high-pressure loop, ∮p dV from BDC (-180) to BDC (+180) over the
      swept volume; ``pmep_bar``: the pumping mean effective pressure of the gas-exchange loop
      BDC (180) -> BDC (540), **Heywood's sign**: the work the piston does on the gas, so
      pmep > 0 is a pumping loss and imep (net) = gross imep - pmep (Heywood 1988 eq. 2.19-2.20
      and section 5.4). With the charge air above the exhaust receiver a well-matched
      constant-pressure turbocharged engine has pmep < 0 (Watson & Janota 1982 ch. 8).
    * pmep split by where it goes (the three add up to ``pmep_bar``; each over the swept
      volume, receiver pressures at the same instants): ``pmep_receivers_bar`` =
      -(∫ p_exhaust receiver dV over the exhaust stroke + ∫ p_inlet receiver dV over the intake
      stroke), what the loop would be with the cylinder at the receiver pressures (< 0 with the
      charge air above the exhaust receiver); ``pmep_exhaust_stroke_bar`` = -∫ (p - p_er) dV
      over the exhaust stroke, the cost of pushing the gas out through the exhaust valves (the
      end of a slow blow-down included); ``pmep_intake_stroke_bar`` = ∫ (p_ir - p) dV over the
      intake stroke, the cost of drawing the charge in through the inlet valves;
    * ``p_evo_bar``, ``p_bdc_bar``: cylinder pressure at exhaust-valve opening and at the
      expansion BDC (how far the blow-down has gone at BDC);
      ``blowdown_before_bdc``: the share of the cycle's exhaust-valve outflow that leaves
      before the expansion BDC (firing TDC -> BDC; the rest the piston pushes out on the
      exhaust stroke, or the scavenge air carries out in the overlap): a measure of how fast
      the blow-down is;
    * ``ca10_deg``, ``ca50_deg``, ``ca90_deg`` [°CA after firing TDC] and ``burn_10_90_deg``:
      angles at 10 / 50 / 90 % of the cycle's fuel heat release (the model's burn rate times the
      lower heating value, not the net apparent heat release a pressure analysis gives);
    * ``volumetric_efficiency``: air delivered through the inlet valves per cylinder and cycle
      over the swept volume at the inlet-receiver density (Heywood 1988 eq. 2.27 with the
      manifold density, section 6.2; with scavenging, the delivery ratio). The mass is the
      cycle's accumulated inlet-valve mass ``inlet_mass_kg`` (all cylinders; integrated with
      the Runge-Kutta stages) when given, else the record's flows summed at its angles, which
      at a long valve overlap read a few per cent high at 1 degCA (docs/calibration.md);
      ``trapped_mass_g``: cylinder mass at inlet-valve closure (fresh charge and residual);
    * ``inlet_mach_index``: Taylor's inlet Mach index Z of the inlet valves at the cycle's
      speed and inlet-receiver temperature (:func:`enginelab.valves.inlet_mach_index`; above
      about 0.6 the volumetric efficiency falls steeply, Heywood 1988 section 6.3).

    Parameters
    ----------
    crank : pandas.DataFrame
        The recorded cycle (:func:`crank_table`).
    engine : enginelab.Engine
    gas : numpy.ndarray
        The packed gas coefficients of the model (air gas constant).
    """
    vd = engine.geometry.swept_volume
    tm = engine.timing
    th1 = crank["theta_deg"].to_numpy()
    t = crank["time_s"].to_numpy()
    dt = np.diff(t)  # interval i: rows i -> i+1, in the order of time
    step = np.diff(th1)
    t_ir = float(crank["T_inlet_receiver_K"].to_numpy().mean())
    rho_ir = crank["p_inlet_receiver_bar"].to_numpy().mean() * BAR / (gas[_gas.I_R_AIR] * t_ir)

    def mid(x):
        return 0.5 * (x[1:] + x[:-1])

    p_er = mid(crank["p_exhaust_receiver_bar"].to_numpy()) * BAR
    p_ir = mid(crank["p_inlet_receiver_bar"].to_numpy()) * BAR

    out = {k: [] for k in DIAGNOSTIC_UNITS if k != "inlet_mach_index"}  # per cylinder
    for k, off in enumerate(engine.firing_offsets_deg(), start=1):
        # own angle in [-360, 360), 0 = firing TDC: of each interval's start and of each row
        a0 = _own(th1[:-1], off)
        am = a0 + 0.5 * step
        p = crank[f"cyl{k}_p_bar"].to_numpy() * BAR
        V = crank[f"cyl{k}_V_dm3"].to_numpy() / L_PER_M3
        pm, dv = mid(p), np.diff(V)
        w = pm * dv  # p dV of each interval [J]
        hp = (am > -180.0) & (am < 180.0)
        out["gross_imep_bar"].append(w[hp].sum() / vd / BAR)
        out["pmep_bar"].append(-w[~hp].sum() / vd / BAR)  # work the piston does on the gas
        ex, im = am >= 180.0, am <= -180.0  # exhaust stroke 180..360, intake -360..-180
        out["pmep_receivers_bar"].append(
            -(np.sum(p_er[ex] * dv[ex]) + np.sum(p_ir[im] * dv[im])) / vd / BAR
        )
        out["pmep_exhaust_stroke_bar"].append(-np.sum((pm - p_er)[ex] * dv[ex]) / vd / BAR)
        out["pmep_intake_stroke_bar"].append(np.sum((p_ir - pm)[im] * dv[im]) / vd / BAR)
        o = np.argsort(a0, kind="stable")
        a = a0[o]
        for key, col, angle in (
            ("p_evo_bar", "p_bar", tm.evo_deg),
            ("p_bdc_bar", "p_bar", 180.0),
            ("trapped_mass_g", "m_g", tm.ivc_deg),
        ):
            y = crank[f"cyl{k}_{col}"].to_numpy()[:-1][o]
            out[key].append(float(np.interp(_own(angle, 0.0), a, y)))
        # fuel heat release: the burn rate [W] integrated in time, in the cylinder's own order
        dq = (mid(crank[f"cyl{k}_hrr_kW"].to_numpy()) * KW * dt)[o]
        q = np.r_[0.0, np.cumsum(dq)]
        ends = np.r_[a[0], a + step[o]]
        if q[-1] > 0:
            ca = {x: float(np.interp(x * q[-1], q, ends)) for x in (0.1, 0.5, 0.9)}
        else:
            ca = dict.fromkeys((0.1, 0.5, 0.9), float("nan"))
        out["ca10_deg"].append(ca[0.1])
        out["ca50_deg"].append(ca[0.5])
        out["ca90_deg"].append(ca[0.9])
        out["burn_10_90_deg"].append(ca[0.9] - ca[0.1])
        # exhaust-valve flow is signed into the cylinder; its outflow before expansion BDC
        out_ex = np.maximum(-mid(crank[f"cyl{k}_mdot_exhaust_kg_s"].to_numpy()), 0.0) * dt
        total_ex = out_ex.sum()
        early = (am > 0.0) & (am < 180.0)
        out["blowdown_before_bdc"].append(
            out_ex[early].sum() / total_ex if total_ex > 0 else float("nan")
        )
        if inlet_mass_kg is None:
            m_in = np.sum(mid(crank[f"cyl{k}_mdot_inlet_kg_s"].to_numpy()) * dt)
        else:
            m_in = inlet_mass_kg / engine.engine.cylinders
        out["volumetric_efficiency"].append(m_in / (rho_ir * vd))
    res = {k: float(np.mean(v)) for k, v in out.items()}
    _, cp, cv, *_ = _gas.props_kernel(t_ir, 0.0, gas)
    res["inlet_mach_index"] = _valves.inlet_mach_index(
        engine,
        float(crank["speed_rpm"].to_numpy().mean()),
        t_ir,
        gamma=cp / cv,
        R=gas[_gas.I_R_AIR],
    )
    return res


DIAGNOSTIC_UNITS = {
    "gross_imep_bar": "bar (high-pressure loop BDC -> BDC)",
    "pmep_bar": "bar (Heywood: > 0 = pumping loss; imep = gross imep - pmep)",
    "pmep_receivers_bar": "bar (pmep with the cylinder at the receiver pressures)",
    "pmep_exhaust_stroke_bar": "bar (pmep part: cylinder above the exhaust receiver)",
    "pmep_intake_stroke_bar": "bar (pmep part: cylinder below the inlet receiver)",
    "p_evo_bar": "bar (cylinder, at exhaust-valve opening)",
    "p_bdc_bar": "bar (cylinder, at expansion BDC)",
    "blowdown_before_bdc": "- (share of the exhaust-valve outflow that leaves before expansion BDC)",
    "ca10_deg": "degCA after firing TDC (10 % of the fuel heat)",
    "ca50_deg": "degCA after firing TDC",
    "ca90_deg": "degCA after firing TDC",
    "burn_10_90_deg": "degCA",
    "volumetric_efficiency": "- (inlet air / swept volume at inlet-receiver density)",
    "trapped_mass_g": "g per cylinder at inlet-valve closure",
    "inlet_mach_index": "- (Taylor's Z of the inlet valves; > ~0.6: volumetric efficiency falls)",
}


#: The gas-exchange and combustion rows of a steady point (summary key -> (label, format)):
#: the study report's table and docs/calibration.md's (tools/reference_docs.py) print these.
GAS_EXCHANGE_ROWS = {
    "speed_rpm": ("speed [rpm]", ".0f"),
    "charge_air_pressure_bar": ("charge air [bar abs]", ".2f"),
    "exhaust_receiver_pressure_bar": ("exhaust receiver [bar abs]", ".2f"),
    "p_evo_bar": ("cylinder at EVO [bar]", ".1f"),
    "p_bdc_bar": ("cylinder at expansion BDC [bar]", ".1f"),
    "blowdown_before_bdc": ("exhaust outflow before expansion BDC [-]", ".2f"),
    "pmep_bar": ("pmep (> 0 = pumping loss) [bar]", "+.2f"),
    "pmep_receivers_bar": ("of it: the receivers' difference [bar]", "+.2f"),
    "pmep_exhaust_stroke_bar": ("of it: exhaust stroke above the exhaust receiver [bar]", "+.2f"),
    "pmep_intake_stroke_bar": ("of it: intake stroke below the charge air [bar]", "+.2f"),
    "volumetric_efficiency": ("delivery ratio at charge-air density [-]", ".3f"),
    "trapped_mass_g": ("trapped at IVC [g]", ".2f"),
    "inlet_mach_index": ("inlet Mach index Z [-]", ".3f"),
    "ca10_deg": ("CA10 [degCA]", ".1f"),
    "ca50_deg": ("CA50 [degCA]", ".1f"),
    "ca90_deg": ("CA90 [degCA]", ".1f"),
    "burn_10_90_deg": ("10-90 % burn [degCA]", ".1f"),
}


def _public(res: dict) -> dict:
    return {k: v for k, v in res.items() if not k.startswith("_")}


_SUMMARY_UNITS = {
    "speed_rpm": "rpm",
    "brake_power_kW": "kW",
    "bmep_bar": "bar",
    "imep_bar": "bar",
    "fmep_bar": "bar",
    "mechanical_efficiency": "-",
    "bsfc_g_kWh": "g/kWh",
    "fuel_per_cycle_mg": "mg per cylinder per cycle",
    "p_max_bar": "bar",
    "theta_pmax_deg": "degCA after firing TDC",
    "charge_air_pressure_bar": "bar abs",
    "charge_air_temperature_C": "degC",
    "air_flow_kg_s": "kg/s",
    "exhaust_flow_kg_s": "kg/s",
    "exhaust_receiver_pressure_bar": "bar abs",
    "turbine_inlet_temperature_C": "degC",
    "turbine_outlet_temperature_C": "degC",
    "tc_speed_rpm": "rpm",
    "compressor_pressure_ratio": "-",
    "compressor_corrected_flow_kg_s": "kg/s",
    "compressor_corrected_speed_rpm": "rpm",
    "compressor_efficiency": "-",
    "turbine_pressure_ratio": "-",
    "turbine_efficiency": "-",
    "surge_margin": "- (negative = left of the surge line)",
    "compressor_power_kW": "kW",
    "turbine_power_kW": "kW",
    "wall_heat_kW": "kW",
    "air_fuel_equivalence_ratio": "- (lambda, overall)",
}


def _summary_frame(res: dict, model, n_cycles: int, converged: bool, crank=None) -> pd.DataFrame:
    t = res["_t"]
    vals = {
        "speed_rpm": res["speed_rpm"],
        "brake_power_kW": res["brake_power_kW"],
        "bmep_bar": res["bmep_bar"],
        "imep_bar": res["imep_bar"],
        "fmep_bar": res["fmep_bar"],
    }
    for name in _fr.COMPONENTS:
        vals[f"fmep_{name}_bar"] = res[f"fmep_{name}_bar"]
        _SUMMARY_UNITS.setdefault(f"fmep_{name}_bar", "bar")
    vals.update(
        {
            "mechanical_efficiency": res["bmep_bar"] / res["imep_bar"]
            if res["imep_bar"] > 0
            else float("nan"),
            "bsfc_g_kWh": res["bsfc_g_kWh"],
            "fuel_per_cycle_mg": res["fuel_per_cycle_mg"],
            "p_max_bar": res["p_max_bar"],
            "theta_pmax_deg": float(np.degrees(np.mean(res["_th_pmax"])) % 720.0),
            "charge_air_pressure_bar": res["charge_air_pressure_bar"],
            "charge_air_temperature_C": res["charge_air_temperature_C"],
            "air_flow_kg_s": res["air_flow_kg_s"],
            "exhaust_flow_kg_s": res["turbine_flow_kg_s"],
            "exhaust_receiver_pressure_bar": res["exhaust_receiver_pressure_bar"],
            "turbine_inlet_temperature_C": res["exhaust_receiver_temperature_C"],
            "turbine_outlet_temperature_C": res["turbine_outlet_temperature_C"],
            "tc_speed_rpm": res["tc_speed_rpm"],
            "compressor_pressure_ratio": res["compressor_pressure_ratio"],
            "compressor_corrected_flow_kg_s": res["compressor_corrected_flow_kg_s"],
            "compressor_corrected_speed_rpm": res["compressor_corrected_speed_rpm"],
            "compressor_efficiency": res["compressor_efficiency"],
            "turbine_pressure_ratio": res["turbine_pressure_ratio"],
            "turbine_efficiency": res["turbine_efficiency"],
            "surge_margin": res["surge_margin"],
            "compressor_power_kW": res["compressor_power_kW"],
            "turbine_power_kW": res["turbine_power_kW"],
            "wall_heat_kW": res["_q"] / t / KW,
            "air_fuel_equivalence_ratio": (res["_m_c"] / res["_fuel"]) * model.f_s
            if res["_fuel"] > 0
            else float("nan"),
        }
    )
    if crank is not None:
        vals.update(cylinder_diagnostics(crank, model.engine, model.gas, res["_m_in"]))
    df = pd.DataFrame(
        {
            "value": pd.Series(vals, dtype=float),
            "unit": pd.Series(
                {k: _SUMMARY_UNITS.get(k, DIAGNOSTIC_UNITS.get(k, "")) for k in vals}
            ),
        }
    )
    df.index.name = "quantity"
    df.attrs["cycles"] = n_cycles
    df.attrs["converged"] = converged
    return df


def _balances(res: dict, Y0, Y1, model) -> dict:
    """Mass, energy and turbocharger balances of one cycle (relative residuals)."""
    gas = model.gas
    nc = model.nc

    def masses(Y):
        return (
            Y[HEAD.ir_m] + Y[HEAD.er_m] + sum(Y[N_HEAD + k * NB + _cyl.STATE.m] for k in range(nc))
        )

    def energy(Y):
        e = 0.0
        for i_m, i_t, i_p in (
            (HEAD.ir_m, HEAD.ir_t, HEAD.ir_phi),
            (HEAD.er_m, HEAD.er_t, HEAD.er_phi),
        ):
            e += Y[i_m] * _gas.props_kernel(Y[i_t], Y[i_p], gas)[4]
        for k in range(nc):
            b = N_HEAD + k * NB
            e += (
                Y[b + _cyl.STATE.m]
                * _gas.props_kernel(Y[b + _cyl.STATE.T], Y[b + _cyl.STATE.phi], gas)[4]
            )
        return e

    fuel, m_c, m_t = res["_fuel"], res["_m_c"], res["_m_t"]
    dM = masses(Y1) - masses(Y0)
    dU = energy(Y1) - energy(Y0)
    e_fuel = fuel * model.lhv
    W = res["_w_gas"]
    Q = res["_q"]
    # first law, absolute enthalpies: H_cooler + H_fuel = H_turbine + W + Q + dU; the exhaust's net
    # enthalpy referred to the fuel's heating value is E_exh = H_t - H_c - H_f + m_f LHV.
    e_exh = res["_ht"] - res["_hc"] - res["_h_f"] + e_fuel
    eta_m = model.sp[SYS.eta_m]
    return {
        "mass_residual": (m_c + fuel - m_t - dM) / m_c,
        "mass_residual_steady": (m_c + fuel - m_t) / m_c,
        "energy_residual": (e_fuel - W - Q - e_exh - dU) / e_fuel if e_fuel > 0 else float("nan"),
        "energy_residual_steady": (e_fuel - W - Q - e_exh) / e_fuel if e_fuel > 0 else float("nan"),
        "burned_fuel_residual": (fuel - res["_fbt"]) / fuel if fuel > 0 else float("nan"),
        # the energy the cylinders' conservative step correction moved (cylinder.
        # conserve_step_kernel), relative to the fuel energy: the step's own energy error
        "energy_step_correction": res["_e_fix"] / e_fuel if e_fuel > 0 else float("nan"),
        "tc_power_residual": (eta_m * res["_pt"] - res["_pc"]) / res["_pc"]
        if res["_pc"] > 0
        else float("nan"),
        "fuel_energy_kJ": e_fuel / KJ,
        "indicated_work_kJ": W / KJ,
        "brake_work_kJ": (W - res["_w_fr_c"].sum()) / KJ,
        "friction_work_kJ": res["_w_fr_c"].sum() / KJ,
        "wall_heat_kJ": Q / KJ,
        "exhaust_enthalpy_kJ": e_exh / KJ,
    }


class SteadyResult:
    """A converged steady operating point.

    Attributes
    ----------
    crank : pandas.DataFrame
        The converged cycle per crank angle of cylinder 1 (0..720 degCA): per cylinder p, T,
        V, m, Phi, valve flows, heat release, wall heat, gas torque and the six friction
        components; engine gas, friction, brake and load torque; receivers and TC.
    cycle : pandas.DataFrame
        Per-cycle history of the run to convergence.
    summary : pandas.DataFrame
        ``value`` and ``unit`` per quantity (brake power, BMEP, IMEP, FMEP and components,
        BSFC, p_max, charge air, flows, exhaust temperatures, TC and compressor point...).
    balances : dict
        Relative residuals of mass, energy, burned fuel and TC power over the last cycle.
    cycles_to_converge : int
        Cycles of the run at ``step_deg``.
    cycles_all_steps : int
        Cycles of this point at every step it ran (the coarser steps included).
    step_deg : float
        The integration step that ran [degCA] (:func:`enginelab.simulate_steady` halves the
        default where it diverges, finds no periodic state or its energy error is too large).
    """

    def __init__(
        self, engine, load, speed_rpm, crank, cycle, summary, balances, converged, state, model
    ):
        self.engine = engine
        self.load = load
        self.speed_rpm = speed_rpm
        self.crank = crank
        self.cycle = cycle
        self.summary = summary
        self.balances = balances
        self.converged = converged
        self.cycles_to_converge = len(cycle)
        # with the steps before it (simulate_steady halves its default step)
        self.cycles_all_steps = len(cycle)
        self._state = state
        self._model = model
        self.step_deg = model.step_deg

    def __getitem__(self, key):
        return float(self.summary.loc[key, "value"])

    @property
    def cause(self) -> str:
        """Why the engine does not run at this point, one line; '' where it does (converged,
        right of the compressor's surge line). The causes (:func:`enginelab.sweeps.classify`):
        the fuel-rack limit or the charge-air (smoke) limiter holding the brake power short of
        the load, surge, no periodic state, or a turbocharger still drifting."""
        from .sweeps import classify

        target_kW = self.load * self.engine.engine.rated_power / 1e3
        return classify(self, target_kW, self.step_deg)[1]

    @property
    def state(self) -> str:
        """'converged', 'load NOT reached' (the fuel rack or the charge-air limiter holds the
        brake power short of the load) or 'NOT converged'."""
        from .sweeps import FUEL_LIMIT_CAUSES

        if self.converged:
            return "converged"
        return "load NOT reached" if self.cause.startswith(FUEL_LIMIT_CAUSES) else "NOT converged"

    def __repr__(self):
        s = self.summary
        head = (
            f"SteadyResult: {self.engine.name}, load {self.load:.0%} at {self.speed_rpm:.2f} rpm, "
            f"{'converged' if self.converged else 'NOT converged'} after {self.cycles_to_converge} cycles"
        )
        return head + "\n" + s.to_string(float_format=lambda v: f"{v:.4g}")

    # -------------------------------------------------------------- plots
    def plot_pv(self, cylinder=1, ax=None):
        """p-V diagram of one cylinder (log-log), units on the axes."""
        import matplotlib.pyplot as plt

        ax = ax or plt.subplots(figsize=(6, 4.5))[1]
        c = self.crank
        ax.loglog(c[f"cyl{cylinder}_V_dm3"], c[f"cyl{cylinder}_p_bar"], lw=1.2)
        ax.set_xlabel("cylinder volume V [dm$^3$]")
        ax.set_ylabel("cylinder pressure p [bar]")
        ax.set_title(f"p-V, cylinder {cylinder}, {self.load:.0%} load, {self.speed_rpm:.0f} rpm")
        ax.grid(True, which="major", alpha=0.3)
        from .plotting import tidy_log_pv_axes

        tidy_log_pv_axes(ax)
        return ax.figure

    def plot_p_theta(self, ax=None):
        """Cylinder pressures of all cylinders against the crank angle of cylinder 1."""
        import matplotlib.pyplot as plt

        ax = ax or plt.subplots(figsize=(7, 4.5))[1]
        c = self.crank
        for k in range(self._model.nc):
            ax.plot(c["theta_deg"], c[f"cyl{k + 1}_p_bar"], lw=1, label=f"cylinder {k + 1}")
        ax.set_xlabel("crank angle of cylinder 1 [°CA] (0 = its firing TDC)")
        ax.set_ylabel("cylinder pressure [bar]")
        ax.set_xlim(0, 720)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        return ax.figure

    def plot_compressor_map(self, ax=None):
        """The compressor map (speed lines, surge line) with this operating point."""
        return plot_compressor_map(
            self._model.cmap_obj,
            [
                (
                    self["compressor_corrected_flow_kg_s"],
                    self["compressor_pressure_ratio"],
                    f"{self.load:.0%}",
                )
            ],
            ax=ax,
        )

    def plot_friction(self, cylinder=None, ax=None):
        """The six friction components per crank angle (one cylinder or the engine) [N m]."""
        import matplotlib.pyplot as plt

        ax = ax or plt.subplots(figsize=(7, 4.5))[1]
        c = self.crank
        pre = "engine" if cylinder is None else f"cyl{cylinder}"
        for name in _fr.COMPONENTS:
            ax.plot(c["theta_deg"], c[f"{pre}_{name}_Nm"], lw=1, label=name.replace("_", " "))
        tot = (
            c["engine_friction_total_Nm"]
            if cylinder is None
            else c[f"cyl{cylinder}_friction_total_Nm"]
        )
        ax.plot(c["theta_deg"], tot, "k", lw=1.5, label="total")
        ax.set_xlabel(
            "crank angle of cylinder 1 [°CA]" if cylinder is None else "crank angle [°CA]"
        )
        ax.set_ylabel("friction torque [N m]")
        ax.set_xlim(0, 720)
        ax.legend(fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
        return ax.figure


def plot_compressor_map(cmap, points=(), ax=None, n_lines=8):
    """Speed lines and surge line of a compressor map, with operating points (flow, PR, label).

    Speed lines are solid right of the surge line and dotted left of it (the extrapolation
    that keeps transients running); labels give the corrected speed in 1000 rpm.
    """
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(6.5, 5))[1]
    speeds = np.asarray(cmap.speed)
    pr_all = np.asarray(cmap.pressure_ratio)
    top = speeds.max() / 1.2  # the design-speed line (tables run to 1.2 x design)
    wanted = np.linspace(0.3, 1.1, n_lines) * top
    for n_w in wanted:
        i = int(np.argmin(np.abs(speeds - n_w)))
        m = np.asarray(cmap.mass_flow[i])
        pr = pr_all[i] if pr_all.ndim == 2 else pr_all
        ms = cmap.surge_mass_flow[i]
        right = m >= ms
        ax.plot(m[right], pr[right], color="0.45", lw=0.9)
        ax.plot(m[~right & (m > 0)], pr[~right & (m > 0)], color="0.6", lw=0.7, ls=":")
        ax.annotate(
            f"{speeds[i] / 1000:.0f}k",
            (ms, cmap.surge_pressure_ratio[i]),
            fontsize=7,
            color="0.3",
            xytext=(-18, 3),
            textcoords="offset points",
        )
    ax.plot(cmap.surge_mass_flow, cmap.surge_pressure_ratio, "r--", lw=1.2, label="surge line")
    for flow, pr, label in points:
        ax.plot(flow, pr, "o", ms=7, label=f"operating point {label}")
    ax.set_xlabel("corrected mass flow [kg/s]")
    ax.set_ylabel("pressure ratio p$_2$/p$_1$ [-]")
    ax.set_title(
        "Compressor map (generic shape scaled to this engine)\nspeed lines: corrected speed [1000 rpm]",
        fontsize=9,
    )
    ax.set_ylim(1.0, max(5.5, 1.15 * max([p[1] for p in points], default=0)))
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    return ax.figure


class TransientResult:
    """Result of :func:`simulate`.

    Attributes
    ----------
    cycle : pandas.DataFrame
        One row per engine cycle (720 degCA of cylinder 1): time at its end, speed, TC
        speed, charge air, fuel per cycle, IMEP, BMEP, FMEP, each friction component's
        cycle-mean torque per cylinder and for the engine, surge margin.
    crank : dict[int, pandas.DataFrame]
        Per-degCA tables of the recorded cycles (keyed by cycle number).
    initial_speed_rpm : float
        Crank speed at t = 0 (cylinder 1 at firing TDC). [rpm]
    step_deg : float
        The integration step that ran [degCA] (by default the start's).
    """

    def __init__(self, engine, scenario, cycle, crank, start):
        self.engine = engine
        self.scenario = scenario
        self.cycle = cycle
        self.crank = crank
        self.start = start

    def __repr__(self):
        c = self.cycle
        return (
            f"TransientResult {self.scenario.name!r}: {len(c)} cycles, {c['time_s'].iloc[-1]:.2f} s, speed "
            f"{c['speed_rpm'].min():.1f}-{c['speed_rpm'].max():.1f} rpm"
        )

    def plot(
        self,
        columns=("speed_rpm", "fuel_per_cycle_mg", "charge_air_pressure_bar", "fmep_bar"),
        axes=None,
    ):
        """Per-cycle quantities against time, one panel each, units in the labels."""
        import matplotlib.pyplot as plt

        cols = list(columns)
        if axes is None:
            fig, axes = plt.subplots(len(cols), 1, figsize=(7, 2.2 * len(cols)), sharex=True)
        axes = np.atleast_1d(axes)
        c = self.cycle
        for ax, col in zip(axes, cols):
            ax.plot(c["time_s"], c[col], lw=1.2)
            ax.set_ylabel(_label(col))
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("time [s]")
        return axes[0].figure


#: Axis labels of per-cycle columns whose name alone does not say enough (else from the unit suffix).
_LABELS = {
    "fuel_per_cycle_mg": "fuel [mg/cyl/cycle]",
    "charge_air_pressure_bar": "charge air [bar abs]",
    "exhaust_receiver_pressure_bar": "exh. receiver [bar abs]",
    "fmep_bar": "FMEP [bar]",
    "imep_bar": "IMEP [bar]",
    "bmep_bar": "BMEP [bar]",
    "speed_rpm": "engine speed [rpm]",
    "tc_speed_rpm": "TC speed [rpm]",
}


def _label(col: str) -> str:
    if col in _LABELS:
        return _LABELS[col]
    for suf, unit in (
        ("_rpm", "rpm"),
        ("_bar", "bar"),
        ("_mg", "mg"),
        ("_kW", "kW"),
        ("_Nm", "N m"),
        ("_C", "°C"),
        ("_kg_s", "kg/s"),
        ("_s", "s"),
    ):
        if col.endswith(suf):
            return f"{col[: -len(suf)].replace('_', ' ')} [{unit}]"
    return col.replace("_", " ")


def points_markdown(points: dict, quantities: dict, corner: str = "quantity") -> str:
    """A markdown table of summary quantities, one column per labelled steady point.

    Parameters
    ----------
    points : dict
        Column label -> :class:`SteadyResult` (or any mapping of the quantities' keys).
    quantities : dict
        Summary key -> (row label, format spec), e.g. ``{"pmep_bar": ("pmep [bar]", ".2f")}``.
    corner : str
        The header of the row-label column.
    """
    head = f"| {corner} | " + " | ".join(points) + " |"
    rule = "|---|" + "---|" * len(points)
    rows = [
        f"| {label} | " + " | ".join(format(r[key], spec) for r in points.values()) + " |"
        for key, (label, spec) in quantities.items()
    ]
    return "\n".join([head, rule, *rows])
