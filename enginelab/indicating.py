"""What a lab does with an indicating (cylinder-pressure) record besides friction: pegging, TDC,
checks of the absolute/gauge reference, and the combustion analysis.

* :func:`peg` — absolute-pressure referencing of a piezoelectric signal (which measures only
  pressure changes): ``'inlet'`` sets the pressure around inlet BDC to the intake pressure,
  ``'polytropic'`` fits the offset on the compression stroke with a polytropic law
  (Randolph 1990, SAE 900351; Brunt & Pond 1997, SAE 970036).
* :func:`estimate_tdc` — TDC offset of a motored trace by the thermodynamic method (below).
* :func:`combustion_analysis` — apparent net heat-release rate (single zone, γ(T) from
  :mod:`enginelab.gas`), cumulative heat release, CA10/50/90, peak dp/dθ, polytropic
  exponents of compression and expansion.

Angles here are a cylinder's own crank angle, 0 = its firing TDC, on a uniform grid over
0…720 °CA (as :func:`enginelab.traces.read_trace` returns for cylinder 1).
"""

from __future__ import annotations

import math

import numpy as np

from . import units
from .errors import InputError

__all__ = ["peg", "polytropic_fit", "estimate_tdc", "combustion_analysis", "PEG_WINDOWS"]

#: Crank-angle windows (own angle, 0 = firing TDC, -360..360) used by :func:`peg`. [°CA]
PEG_WINDOWS = {
    # inlet BDC ± 5 °CA: the cylinder is open to the intake and the piston is slow, so the
    # cylinder pressure equals the intake (manifold) pressure (Randolph 1990, method "inlet
    # manifold pressure referencing"; Brunt & Pond 1997, section "Inlet pressure referencing")
    "inlet": (-185.0, -175.0),
    # compression after IVC (and its valve-closing ripple) and before injection: a polytropic
    # p V^n = const holds closely (Randolph 1990; Brunt & Pond 1997, "polytropic index method")
    "polytropic": (-100.0, -40.0),
}
N_BOUNDS = (1.05, 1.60)  # [-] range searched for a fitted polytropic exponent


def _own(theta1, offset):
    """Cylinder-1 angles -> the cylinder's own angle in -360..360."""
    return (np.asarray(theta1) - offset + 360.0) % 720.0 - 360.0


def _volume(theta_own_deg, engine):
    from .kinematics import cylinder_volume

    g = engine.geometry
    return cylinder_volume(
        np.deg2rad(theta_own_deg), g.bore, g.crank_radius, g.conrod_length, g.compression_ratio
    )


def polytropic_fit(V, p, n=None):
    """Least-squares fit of ``p + dp0 = C V^-n`` on a compression (or expansion) stretch.

    For a given n the model is linear in (C, dp0); with ``n=None`` the exponent is found by a
    bounded 1-D search of the residual over :data:`N_BOUNDS`.

    Parameters
    ----------
    V : array_like
        Cylinder volume. [m^3]
    p : array_like
        Measured pressure (any constant offset). [Pa]
    n : float, optional
        Fixed polytropic exponent.

    Returns
    -------
    dict
        ``n`` [-], ``offset_Pa`` (dp0, to be added to p) [Pa], ``C``, ``rms_Pa`` [Pa],
        ``n_on_bound`` (True when a fitted n ended on a bound: not determined).

    References
    ----------
    Randolph, A. L. (1990), "Methods of processing cylinder-pressure transducer signals to
    maximize data accuracy", SAE 900351; Brunt, M. F. J. & Pond, C. R. (1997), "Evaluation of
    techniques for absolute cylinder pressure correction", SAE 970036.
    """
    V = np.asarray(V, dtype=float)
    p = np.asarray(p, dtype=float)

    def solve(nn):
        A = np.column_stack([V**-nn, -np.ones_like(V)])
        sol, *_ = np.linalg.lstsq(A, p, rcond=None)
        res = p - A @ sol
        return sol, float(np.sqrt(np.mean(res**2)))

    on_bound = False
    if n is None:
        from scipy.optimize import minimize_scalar

        r = minimize_scalar(
            lambda nn: solve(nn)[1], bounds=N_BOUNDS, method="bounded", options={"xatol": 1e-6}
        )
        n = float(r.x)
        on_bound = min(n - N_BOUNDS[0], N_BOUNDS[1] - n) < 1e-3
    (C, dp0), rms = solve(float(n))
    return {
        "n": float(n),
        "offset_Pa": float(dp0),
        "C": float(C),
        "rms_Pa": rms,
        "n_on_bound": on_bound,
    }


def peg(
    theta1,
    p,
    offsets,
    engine,
    *,
    method="inlet",
    intake_pressure=None,
    polytropic_n=None,
    where="trace",
):
    """Absolute-pressure referencing (pegging) of one cycle of each cylinder.

    Parameters
    ----------
    theta1 : array_like, shape (n,)
        Cylinder 1's crank angle, uniform over 0…720. [°CA]
    p : array_like, shape (z, n)
        Pressure of each cylinder against ``theta1``, with an unknown constant offset. [Pa]
    offsets : sequence of float
        Firing offset φ_k of each row of ``p`` (own angle θ_1 − φ_k). [°CA]
    engine : enginelab.Engine
        Geometry (volume for ``'polytropic'``).
    method : {'inlet', 'polytropic'}
        ``'inlet'``: p(inlet BDC ± 5 °CA) = intake pressure; ``'polytropic'``: ``p + Δ = C V^-n``
        fitted over :data:`PEG_WINDOWS['polytropic']`.
    intake_pressure : float or array_like (n,), optional
        Intake pressure (``'inlet'``), absolute; an array is averaged over each cylinder's
        window. [Pa]
    polytropic_n : float, optional
        Fixed exponent for ``'polytropic'`` (default fitted).

    Returns
    -------
    (numpy.ndarray, dict)
        Pegged pressures (z, n) [Pa] and ``{'method', 'offset_Pa': [...], 'n': [...]}``.

    References
    ----------
    Randolph (1990), SAE 900351; Brunt & Pond (1997), SAE 970036.
    """
    th = np.asarray(theta1, dtype=float)
    p = np.array(p, dtype=float, copy=True)
    info = {"method": method, "offset_Pa": [], "n": []}
    for j, off in enumerate(offsets):
        own = _own(th, off)
        lo, hi = PEG_WINDOWS[method]
        m = (own >= lo) & (own <= hi)
        if m.sum() < 3:
            raise InputError(
                f"{where}: pegging '{method}' needs samples in {lo:g}..{hi:g} degCA; the grid is too coarse"
            )
        if method == "inlet":
            if intake_pressure is None:
                raise InputError(
                    f"{where}: pegging 'inlet' needs the intake pressure: pass --intake-pressure BAR "
                    f"(absolute) or give the file an intake-pressure column"
                )
            pin = np.asarray(intake_pressure, dtype=float)
            ref = float(pin[m].mean()) if pin.ndim else float(pin)
            if not (0.1 * units.BAR < ref < 20 * units.BAR):
                raise InputError(
                    f"{where}: intake pressure {ref / units.BAR:g} bar is not physical; give it in "
                    f"bar absolute"
                )
            d = ref - float(p[j, m].mean())
            n = None
        else:
            fit = polytropic_fit(_volume(own[m], engine), p[j, m], polytropic_n)
            if fit["n_on_bound"]:
                raise InputError(
                    f"{where}: the polytropic pegging fit ran to n = {fit['n']:.3f} (bound of "
                    f"{N_BOUNDS}); the compression stroke is not polytropic here: give "
                    f"--polytropic-n or use --pegging inlet"
                )
            d, n = fit["offset_Pa"], fit["n"]
        p[j] += d
        info["offset_Pa"].append(d)
        info["n"].append(n)
    return p, info


# ----------------------------------------------------------------------------- TDC
TDC_WINDOW = (-90.0, 90.0)  # [degCA] own angle: compression and expansion of a motored cycle
T_WALL_MOTORED = 420.0  # [K] wall temperature assumed for the motored heat-loss shape (Heywood 1988 sec. 12.6: 400-450 K)


def _tdc_cost(cs, d, T_start, engine, speed_rpm, window, T_wall, step=0.25):
    """Residual of the motored first law for a TDC offset ``d`` and gas temperature ``T_start`` at the
    window start; returns (sum of squares [J^2/rad^2], magnitudes (C_wall, C_blowby), rms)."""
    from . import gas
    from .kinematics import cylinder_volume, volume_derivative

    g = engine.geometry
    tt = np.arange(window[0], window[1] + 1e-9, step)  # true angle
    p = cs(tt + d)  # the trace is on the file's axis: true angle theta sits at theta + d there
    dp = cs(tt + d, 1) * (180.0 / math.pi)  # [Pa/rad]
    thr = np.deg2rad(tt)
    V = cylinder_volume(thr, g.bore, g.crank_radius, g.conrod_length, g.compression_ratio)
    dV = volume_derivative(thr, g.bore, g.crank_radius, g.conrod_length)
    props0 = gas.air_properties(300.0)
    mass = p[0] * V[0] / (props0.R * T_start)
    T = p * V / (mass * props0.R)
    pr = gas.air_properties(np.clip(T, gas.T_MIN, gas.T_MAX))
    gam = np.asarray(pr.gamma)
    q = gam / (gam - 1.0) * p * dV + V * dp / (gam - 1.0)  # apparent heat release [J/rad]
    a_p = math.pi * g.bore**2 / 4.0
    v_c = g.swept_volume / (g.compression_ratio - 1.0)
    area = 2.0 * a_p + math.pi * g.bore * (V - v_c) / a_p
    c_m = 4.0 * g.crank_radius * speed_rpm / 60.0
    omega = speed_rpm * math.pi / 30.0
    h = 3.26 * g.bore**-0.2 * (p / 1e3) ** 0.8 * T**-0.55 * (2.28 * c_m) ** 0.8
    basis = np.column_stack(
        [h * area * (T_wall - T) / omega, -np.asarray(pr.cp) * p * np.sqrt(T) / omega]
    )
    coef, *_ = np.linalg.lstsq(basis, q, rcond=None)
    res = q - basis @ coef
    return float(res @ res), coef, float(np.sqrt(np.mean(res**2)))


def estimate_tdc(theta_deg, p_abs, engine, speed_rpm, *, window=TDC_WINDOW, T_wall=T_WALL_MOTORED):
    """TDC offset of a motored cylinder-pressure trace by thermodynamic heat-release shaping.

    In a motored cycle nothing burns, so the first law of the closed cylinder says that the
    apparent heat release computed from the trace,

    .. math:: \\frac{dQ}{d\\theta} = \\frac{\\gamma}{\\gamma-1} p \\frac{dV}{d\\theta}
              + \\frac{1}{\\gamma-1} V \\frac{dp}{d\\theta},

    is only the heat lost to the walls and the enthalpy lost by blow-by. Both make the pressure
    peak come *before* TDC (the thermodynamic loss angle, Hohenberg; about 0.3–1 °CA), so the
    peak is not TDC. A TDC error δ adds :math:`-\\frac{\\gamma}{\\gamma-1} p V''\\,δ` around TDC,
    which a heat loss cannot produce. The offset is therefore the δ (with the gas temperature at
    the window start, i.e. the trapped mass) for which the apparent heat release over the window
    is best explained by

    .. math:: \\frac{dQ}{d\\theta} = C_w\\, h_{Wo} A (T_w - T)/\\omega - C_b\\, c_p\\, p\\sqrt{T}/\\omega,

    Woschni's motored heat-transfer coefficient times area and temperature difference (shape,
    magnitude C_w fitted) plus a choked-orifice blow-by (magnitude C_b fitted), with γ(T), c_p(T)
    of air from :mod:`enginelab.gas` and T = pV/(mR). This is the heat-release-shaping idea of
    Tunestål (2011), who assumed a constant heat-loss rate in a narrow window, with the loss
    shaped physically over a wide window instead (as in model-based identification, Eriksson
    1998), which removes the bias a constant loss leaves (about half the loss angle on the
    synthetic cycles of ``tests/test_postprocess.py``).

    Parameters
    ----------
    theta_deg : array_like
        Crank angle on the file's axis with firing TDC near 0 (any 720 window; only
        ``window`` ± 20 °CA is used). [°CA]
    p_abs : array_like
        Motored cylinder pressure (absolute or any constant offset, which drops out of dp/dθ but
        not of p: peg it first). [Pa]
    engine : enginelab.Engine
        Geometry.
    speed_rpm : float
        Engine speed (scales the fitted magnitudes only). [rpm]
    window : (float, float)
        Own-angle window of the fit. [°CA]
    T_wall : float
        Wall temperature of the heat-loss shape. [K]

    Returns
    -------
    dict
        ``offset_deg`` (true TDC on the file's axis: pass it as ``tdc_offset``), ``peak_deg``
        (pressure peak on the file's axis), ``loss_angle_deg`` (peak − TDC, negative),
        ``T_start_K`` (fitted gas temperature at the window start), ``heat_multiplier``
        (C_w, relative to Woschni), ``blowby_coefficient`` (C_b), ``rms_J_per_rad`` (fit residual
        of dQ/dθ), ``method``.

    Raises
    ------
    InputError
        A trace that does not look motored (peak after TDC by more than 2 °CA or a rise of
        apparent heat release), too few samples in the window, a fit that ran to a bound.

    References
    ----------
    Tunestål, P. (2011), "TDC offset estimation from motored cylinder pressure data based on
    heat release shaping", Oil & Gas Sci. Technol. 66(4), 705-716; Eriksson, L. (1998),
    "Requirements for and a systematic method for identifying heat-release model parameters",
    SAE 980626; Hohenberg, G. (1979), SAE 790825 (heat transfer, loss angle); Woschni, G.
    (1967), SAE 670931; Heywood (1988) sections 9.2, 12.4.
    """
    from scipy.interpolate import CubicSpline
    from scipy.optimize import minimize_scalar

    th = np.asarray(theta_deg, dtype=float)
    p = np.asarray(p_abs, dtype=float)
    own = (th + 360.0) % 720.0 - 360.0
    o = np.argsort(own)
    own, p = own[o], p[o]
    lo, hi = window[0] - 20.0, window[1] + 20.0
    m = (own >= lo) & (own <= hi)
    if m.sum() < 40:
        raise InputError(
            f"TDC estimate needs samples over {lo:g}..{hi:g} degCA around firing TDC; got {int(m.sum())}"
        )
    cs = CubicSpline(own[m], p[m])
    fine = np.arange(-10.0, 10.0 + 1e-9, 0.01)
    peak = float(fine[np.argmax(cs(fine))])
    if not (-5.0 < peak < 2.0) or cs(peak) < 3.0 * float(p[m].min()):
        raise InputError(
            f"the pressure peak at {peak:+.2f} degCA (x{cs(peak) / p[m].min():.1f} the lowest) does not "
            f"look like a motored cycle phased near TDC; give a motored trace (no combustion) and "
            f"--firing-tdc"
        )

    def cost(d, T0):
        return _tdc_cost(cs, d, T0, engine, speed_rpm, window, T_wall)[0]

    def best_d(T0):
        ds = np.arange(peak - 1.0, peak + 4.0, 0.25)  # TDC lies after the peak (loss angle < 0)
        k = int(np.argmin([cost(d, T0) for d in ds]))
        r = minimize_scalar(
            lambda d: cost(d, T0),
            bounds=(ds[max(k - 1, 0)], ds[min(k + 1, ds.size - 1)]),
            method="bounded",
            options={"xatol": 1e-4},
        )
        return float(r.x), float(r.fun)

    # nested search: the offset for each gas temperature, the temperature by the residual
    T_BOUNDS = (200.0, 1000.0)
    rt = minimize_scalar(
        lambda T0: best_d(T0)[1], bounds=T_BOUNDS, method="bounded", options={"xatol": 0.5}
    )
    T_start = float(rt.x)
    d = best_d(T_start)[0]
    if min(T_start - T_BOUNDS[0], T_BOUNDS[1] - T_start) < 2.0:
        raise InputError(
            f"TDC estimate: the fitted gas temperature at {window[0]:g} degCA ran to {T_start:.0f} K "
            f"(bound); the trace does not behave like a motored cycle there"
        )
    _, coef, rms = _tdc_cost(cs, d, T_start, engine, speed_rpm, window, T_wall)
    return {
        "offset_deg": d,
        "peak_deg": peak,
        "loss_angle_deg": peak - d,
        "T_start_K": T_start,
        "heat_multiplier": float(coef[0]),
        "blowby_coefficient": float(coef[1]),
        "rms_J_per_rad": rms,
        "method": "thermodynamic heat-release shaping (Tunestal 2011) with a Woschni-shaped wall "
        "loss and choked blow-by, gamma(T) of air",
    }


# ----------------------------------------------------------------------------- combustion
T_IVC_DEFAULT = 330.0  # [K] trapped-gas temperature at IVC when none is given (charge air after the
# cooler, ~310-320 K, warmed by the walls and residual gas; Heywood 1988 sec. 6.4): only sets the
# temperature scale of gamma(T): CA50 of the model trace moves by 0.15 degCA per 30 K

#: Heat-release window [degCA, own angle] of an engine file without a [timing] table (a
#: friction-only file): IVC 30 degCA after BDC and EVO 50 degCA before BDC, the usual timing of a
#: turbocharged four-stroke diesel (Woodyard, Pounder's Marine Diesel Engines, 9th ed., ch. 1;
#: Heywood 1988 sec. 6.1) and the estimates of the bundled MAN 5L16/24. CA10/50/90 are read
#: between the cumulative release's minimum and maximum, so they move little with the window as
#: long as it holds the combustion.
TYPICAL_IVC_DEG = -150.0
TYPICAL_EVO_DEG = 130.0


def combustion_analysis(
    theta_own_deg, p_abs, engine, *, T_ivc=T_IVC_DEFAULT, ivc_deg=None, evo_deg=None
):
    """Apparent net heat release of one cylinder cycle (single zone) and its usual figures.

    .. math:: \\frac{dQ_n}{d\\theta} = \\frac{\\gamma}{\\gamma-1} p \\frac{dV}{d\\theta}
              + \\frac{1}{\\gamma-1} V \\frac{dp}{d\\theta}

    (Heywood 1988, eq. 9.25), with γ(T) of air from :mod:`enginelab.gas` and the bulk
    temperature T = pV/(mR) of the trapped mass m = p V / (R T_ivc) at IVC. The net heat release
    is the fuel's heat minus the wall loss; cumulative from IVC to EVO, CA10/50/90 where it
    reaches 10/50/90 % of its rise (from its minimum before the maximum to the maximum).

    Parameters
    ----------
    theta_own_deg : array_like, shape (n,)
        The cylinder's own crank angle, uniform over one cycle (0 = firing TDC). [°CA]
    p_abs : array_like, shape (n,)
        Absolute (pegged) cylinder pressure. [Pa]
    engine : enginelab.Engine
        Geometry; IVC and EVO from its ``timing`` table unless given (a file without one:
        :data:`TYPICAL_IVC_DEG`, :data:`TYPICAL_EVO_DEG`).
    T_ivc : float
        Trapped-gas temperature at IVC. [K]
    ivc_deg, evo_deg : float, optional
        Inlet closing and exhaust opening, own angle. [°CA]

    Returns
    -------
    dict
        ``theta`` (IVC..EVO) [°CA], ``hrr`` [J/°CA], ``q_cum`` [J], ``ca10``, ``ca50``, ``ca90``
        [°CA], ``q_total`` [J], ``hrr_max`` [J/°CA] and ``theta_hrr_max``, ``dpdtheta_max``
        [Pa/°CA] and ``theta_dpdtheta_max``, ``n_compression`` and ``n_expansion`` (polytropic
        exponents, log-log slope of p over V on -100..-40 and 40..100 °CA) [-], ``V`` [m^3] and
        ``p`` [Pa] of the whole cycle for the p–V plot.

    References
    ----------
    Heywood, J. B. (1988), Internal Combustion Engine Fundamentals, sections 9.3.2 and 9.2;
    Brunt, M. F. J. & Emtage, A. L. (1997), "Evaluation of burn rate routines and analysis errors",
    SAE 970037 (CA10/50/90 from the cumulative net heat release).
    """
    from . import gas

    th = np.asarray(theta_own_deg, dtype=float)
    p = np.asarray(p_abs, dtype=float)
    own = (th + 360.0) % 720.0 - 360.0
    o = np.argsort(own)
    own, p = own[o], p[o]
    step = float(np.median(np.diff(own)))
    t = getattr(engine, "timing", None)
    if ivc_deg is None:
        ivc_deg = t.ivc_deg if t is not None else TYPICAL_IVC_DEG
    if evo_deg is None:
        evo_deg = t.evo_deg if t is not None else TYPICAL_EVO_DEG
    ivc = (ivc_deg + 360.0) % 720.0 - 360.0
    evo = (evo_deg + 360.0) % 720.0 - 360.0
    V = _volume(own, engine)
    dV = np.gradient(V, np.deg2rad(step))
    dp = np.gradient(p, np.deg2rad(step))  # [Pa/rad], central differences
    m = (own >= ivc) & (own <= evo)
    if m.sum() < 20:
        raise InputError(
            f"combustion analysis needs samples between IVC {ivc:g} and EVO {evo:g} degCA"
        )
    R = float(gas.air_properties(300.0).R)
    i0 = int(np.flatnonzero(m)[0])
    mass = p[i0] * V[i0] / (R * T_ivc)
    T = np.clip(p[m] * V[m] / (mass * R), gas.T_MIN, gas.T_MAX)
    gam = np.asarray(gas.air_properties(T).gamma)
    hrr = (gam / (gam - 1.0) * p[m] * dV[m] + V[m] * dp[m] / (gam - 1.0)) * (
        math.pi / 180.0
    )  # [J/degCA]
    thm = own[m]
    q = np.concatenate([[0.0], np.cumsum(0.5 * (hrr[1:] + hrr[:-1]) * np.diff(thm))])
    k_max = int(np.argmax(q))
    k_min = int(np.argmin(q[: k_max + 1]))
    q0, q1 = q[k_min], q[k_max]

    def ca(x):
        target = q0 + x * (q1 - q0)
        seg = q[k_min : k_max + 1]
        j = int(np.flatnonzero(seg >= target)[0])
        if j == 0:
            return float(thm[k_min])
        a, b = seg[j - 1], seg[j]
        return float(
            thm[k_min + j - 1] + (target - a) / (b - a) * (thm[k_min + j] - thm[k_min + j - 1])
        )

    def n_fit(lo, hi):
        w = (own >= lo) & (own <= hi)
        slope = np.polyfit(np.log(V[w]), np.log(p[w]), 1)[0]
        return float(-slope)

    dpd = dp * (math.pi / 180.0)  # [Pa/degCA]
    w = (own > -30.0) & (own < 60.0)
    j = int(np.argmax(np.where(w, dpd, -np.inf)))
    jh = int(np.argmax(hrr))
    return {
        "theta": thm,
        "hrr": hrr,
        "q_cum": q - q0,
        "ca10": ca(0.1),
        "ca50": ca(0.5),
        "ca90": ca(0.9),
        "q_total": float(q1 - q0),
        "hrr_max": float(hrr[jh]),
        "theta_hrr_max": float(thm[jh]),
        "dpdtheta_max": float(dpd[j]),
        "theta_dpdtheta_max": float(own[j]),
        "n_compression": n_fit(-100.0, -40.0),
        "n_expansion": n_fit(40.0, 100.0),
        "V": V,
        "p": p,
        "theta_cycle": own,
    }


def plot_combustion(ca, title=""):
    """Heat-release rate and cumulative heat release vs crank angle, beside a log-log p–V diagram.

    Parameters
    ----------
    ca : dict
        Result of :func:`combustion_analysis`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.plot(ca["theta"], ca["hrr"], color="C3", label="net heat-release rate")
    a1.set_xlabel("crank angle after firing TDC [°CA]")
    a1.set_ylabel("dQ/dθ [J/°CA]")
    a1.set_xlim(-40, 100)
    b1 = a1.twinx()
    b1.plot(ca["theta"], ca["q_cum"] / 1e3, color="C0", label="cumulative")
    b1.set_ylabel("cumulative net heat release [kJ]")
    for k in ("ca10", "ca50", "ca90"):
        a1.axvline(ca[k], color="0.6", lw=0.8, ls="--")
        a1.text(ca[k], a1.get_ylim()[1] * 0.95, k.upper(), rotation=90, va="top", fontsize=8)
    a1.set_title(f"CA50 {ca['ca50']:.1f} °CA, peak dp/dθ {ca['dpdtheta_max'] / 1e5:.2f} bar/°CA")
    a2.loglog(ca["V"] * 1e3, ca["p"] / 1e5, color="k", lw=1)
    a2.set_xlabel("cylinder volume [dm³]")
    a2.set_ylabel("cylinder pressure [bar]")
    a2.set_title(f"log p – log V: n_comp {ca['n_compression']:.3f}, n_exp {ca['n_expansion']:.3f}")
    a2.grid(True, which="major", lw=0.3)
    from .plotting import tidy_log_pv_axes

    tidy_log_pv_axes(a2)  # 1-2-5 ticks over the data (a bare log axis labels only 10^0 here)
    if title:
        fig.suptitle(title)
    # fixed margins instead of tight_layout (a layout pass per save); the twin axis needs the right
    fig.subplots_adjust(
        left=0.07, right=0.985, bottom=0.13, top=0.86 if title else 0.91, wspace=0.38
    )
    return fig
