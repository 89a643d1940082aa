"""Rezeka–Henein instantaneous friction: six components per crank angle (docs/equations.md §3).

Each component is a torque on the crankshaft [N m] of one cylinder at that cylinder's
crank angle theta [rad] (0 = firing TDC), from the cylinder pressure above crankcase
pressure ``p_gauge`` [Pa], the engine speed and the oil viscosity (thesis NTUA 2007,
chapter 5, after Rezeka & Henein, SAE 840179, 1984):

====  =====================  ============================================================
 i    component              torque
====  =====================  ============================================================
 1    ``ring_viscous``       C1 sqrt(mu |v_p| w_o (p + p_e)) (n_o + 0.4 n_c) D r |R1|
 2    ``ring_mixed``         C2 pi D n_c w_c (p + p_e) (1 - |sin theta|) r |R1|
 3    ``piston_skirt``       C3 mu (|v_p| / h) D L_ps r |R1|
 4    ``valve_train``        C4 n_v N_s r |R1| omega^-0.5
 5    ``auxiliaries``        C5 mu omega
 6    ``loaded_bearings``    C6 (pi D^2 / 4) r_jb |p| |cos theta| omega^-0.5
====  =====================  ============================================================

with v_p = r omega R1 (:func:`enginelab.kinematics.velocity_factor_kernel`) and
C_i = C_opt,i (n/n_ref)^e_i (a power: the thesis' "(N/N_ref)·e_i" is a typesetting slip,
docs/equations.md §3). Default C_opt,i and e_i are :data:`COEFFICIENTS` (thesis tables 1-6).

Guards (so that every component is >= 0 and finite for any trace):

* ``p + p_e`` is clipped at 0 in components 1 and 2 (a gauge pressure below -p_e would
  otherwise put a negative number under the square root);
* component 6 uses |p|: the bearing carries the magnitude of the gas force.

Numba use (the engine model's integration loop)
-----------------------------------------------
``params = pack_parameters(...)`` (indices ``P_*`` below) once; per step
``speed_coefficients_kernel(omega, params, table, coeffs)`` (``table`` from
:func:`coefficient_table`), then per cylinder
``components_kernel(theta, p_gauge, omega, params, coeffs, out)`` which writes the six
torques into ``out[0:6]`` (order :data:`COMPONENTS`) and returns their sum.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pandas as pd

from . import units
from ._arrays import as_float_array
from ._jit import inline_kernel, kernel, njit
from ._validate import numbers, whole_numbers
from .correlations import (  # noqa: F401  (the public API: el.friction.chen_flynn_1965 ...)
    chen_flynn,
    chen_flynn_1965,
    correlation_methods,
    fmep_correlation,
    millington_hartles_1968,
    winterbone_tennant_1981,
)
from .errors import EngineDataError, InputError
from .kinematics import velocity_factor_sc_kernel

#: Component names in kernel output order.
COMPONENTS = (
    "ring_viscous",
    "ring_mixed",
    "piston_skirt",
    "valve_train",
    "auxiliaries",
    "loaded_bearings",
)
#: The one label table of the components (and the total): (short label for figures and the
#: report, long label for the post-processor's summary tables).
COMPONENT_LABELS = {
    "ring_viscous": ("ring viscous", "ring viscous lubrication"),
    "ring_mixed": ("ring mixed", "ring mixed lubrication"),
    "piston_skirt": ("piston skirt", "piston skirt"),
    "valve_train": ("valve train", "valve train"),
    "auxiliaries": ("auxiliaries", "auxiliaries + unloaded bearings"),
    "loaded_bearings": ("loaded bearings", "loaded bearings"),
    "total": ("total", "total"),
}
#: Rezeka–Henein coefficients C_opt,i and speed exponents e_i (thesis ch. 5, tables 1-6; docs/equations.md §3).
COEFFICIENTS = {
    "ring_viscous": {"c_opt": 21.5, "e": 0.115},
    "ring_mixed": {"c_opt": 0.205, "e": 0.413},
    "piston_skirt": {"c_opt": 0.095, "e": 1.573},
    "valve_train": {"c_opt": 1.53, "e": -0.0843},
    "auxiliaries": {"c_opt": 0.149, "e": 0.773},
    "loaded_bearings": {"c_opt": 0.071, "e": 1.868},
}
#: Components whose equation contains the oil viscosity mu (keys of a ``mu`` dict).
MU_COMPONENTS = ("ring_viscous", "piston_skirt", "auxiliaries")
#: Young's modulus of ring cast iron used by the thesis (ch. 5). [Pa]
RING_YOUNGS_MODULUS = 152000.0 * units.MPA

# ---- indices into the packed parameter array (pack_parameters) ----
P_BORE = 0  # D [m]
P_CRANK = 1  # r [m]
P_CONROD = 2  # L [m]
P_MU_RING = 3  # mu of component 1 [Pa s]
P_MU_SKIRT = 4  # mu of component 3 [Pa s]
P_MU_AUX = 5  # mu of component 5 [Pa s]
P_PE = 6  # ring elastic pressure p_e [Pa]
P_N_OIL = 7  # n_o [-]
P_N_COMP = 8  # n_c [-]
P_W_OIL = 9  # w_o [m]
P_W_COMP = 10  # w_c [m]
P_SKIRT_LEN = 11  # L_ps [m]
P_SKIRT_FILM = 12  # h [m]
P_N_VALVES = 13  # n_v [-]
P_SPRING = 14  # N_s [N]
P_R_JB = 15  # r_jb [m]
P_OMEGA_REF = 16  # omega_ref = pi n_ref / 30 [rad/s]
P_P_ADD = (
    17  # added to p_gauge in the ring and bearing terms: 0 (gauge) or p_crankcase (absolute) [Pa]
)
P_M_REC = 18  # reciprocating mass per cylinder in the bearing load (0: gas force only) [kg]
P_M_ROT = 19  # rotating mass per cylinder at the crank pin in the bearing load [kg]
N_PARAMS = 20

#: Reading choices of the thesis' equations (engine-file keys of ``[friction]``), each with the
#: thesis' reading first (the default) and its alternatives. Effects: docs/friction.md.
READINGS = {
    "pressure_reading": ("gauge", "absolute"),
    "ring_radius_reading": ("radius", "outer_diameter"),
    "bearing_loads": ("gas", "gas_and_inertia"),
    "ring_temperature_reading": ("fixed", "liner"),
}

# Columns of the output tables.
COLUMNS = (*COMPONENTS, "total")


# =============================================================================== kernels
@kernel
def speed_coefficients_kernel(omega, params, table, out):
    """C_i = C_opt,i (omega/omega_ref)^e_i into ``out[0:6]``; ``table[i] = (C_opt,i, e_i)``."""
    ratio = omega / params[P_OMEGA_REF]
    for i in range(6):
        out[i] = table[i, 0] * ratio ** table[i, 1]


@inline_kernel  # a theta form calling the sin/cos form: no extra call
def bearing_force_kernel(theta, p, omega, bore, r, conrod, m_rec, m_rot):
    """Magnitude of the crank-pin load of one cylinder: gas force with optional inertia. [N]

    Gas only (``m_rec = m_rot = 0``, the thesis): ``|F| = (pi D^2 / 4) |p|``. With inertia:
    rod force along the cylinder axis F_x = A p + m_rec a_p, where a_p = omega^2 d^2s/dtheta^2
    is the exact piston acceleration (s the pin height above the crank centre), and the
    centrifugal force F_c = m_rot r omega^2 along the crank arm; the pin load is their vector
    sum, ``|F| = sqrt((F_x - F_c cos theta)^2 + (F_c sin theta)^2)`` (rod obliquity neglected
    in the sum). Source: Taylor, The Internal-Combustion Engine in Theory and Practice vol. 2,
    ch. 8 (bearing-load diagrams); Heywood (1988) section 2.2 for the slider-crank kinematics.
    """
    return bearing_force_sc_kernel(
        math.sin(theta), math.cos(theta), p, omega, bore, r, conrod, m_rec, m_rot
    )


@kernel
def bearing_force_sc_kernel(st, ct, p, omega, bore, r, conrod, m_rec, m_rot):
    """:func:`bearing_force_kernel` from st = sin theta, ct = cos theta. [N]"""
    area = 0.25 * math.pi * bore * bore
    if m_rec == 0.0 and m_rot == 0.0:
        return area * abs(p)
    q = math.sqrt(conrod * conrod - r * r * st * st)
    d2s = -r * ct - r * r * (ct * ct - st * st) / q - r**4 * st * st * ct * ct / q**3
    f_x = area * p + m_rec * omega * omega * d2s
    f_c = m_rot * r * omega * omega
    a = f_x - f_c * ct
    b = f_c * st
    return math.sqrt(a * a + b * b)


@inline_kernel  # a theta form calling the sin/cos form: no extra call
def components_kernel(theta, p_gauge, omega, params, coeffs, out):
    """Six Rezeka–Henein torques of one cylinder at one crank angle.

    Parameters
    ----------
    theta : float
        Crank angle of this cylinder from its firing TDC. [rad]
    p_gauge : float
        Cylinder pressure minus crankcase pressure. [Pa]
    omega : float
        Crank angular speed, > 0. [rad/s]
    params : float64[N_PARAMS]
        Packed geometry/oil parameters, indices ``P_*`` (:func:`pack_parameters`).
    coeffs : float64[6]
        Speed-scaled coefficients C_i (:func:`speed_coefficients_kernel`). [-]
    out : float64[>= 6]
        Receives the torques in :data:`COMPONENTS` order. [N m]

    Returns
    -------
    total : float
        Sum of the six. [N m]
    """
    return components_sc_kernel(
        math.sin(theta), math.cos(theta), p_gauge, omega, params, coeffs, out
    )


@kernel
def components_sc_kernel(st, ct, p_gauge, omega, params, coeffs, out):
    """:func:`components_kernel` from st = sin theta, ct = cos theta (the engine loop's form:
    it rotates the cylinders' sines and cosines from cylinder 1's). [N m]"""
    bore = params[P_BORE]
    r = params[P_CRANK]
    ar1 = abs(velocity_factor_sc_kernel(st, ct, r, params[P_CONROD]))
    vp = r * omega * ar1  # |v_p|
    p_cyl = p_gauge + params[P_P_ADD]  # gauge (thesis) or absolute reading
    p_ring = p_cyl + params[P_PE]
    if p_ring < 0.0:  # clip: never a negative square-root argument
        p_ring = 0.0
    inv_sqrt_omega = 1.0 / math.sqrt(omega)
    t1 = (
        coeffs[0]
        * math.sqrt(params[P_MU_RING] * vp * params[P_W_OIL] * p_ring)
        * (params[P_N_OIL] + 0.4 * params[P_N_COMP])
        * bore
        * r
        * ar1
    )
    t2 = (
        coeffs[1]
        * math.pi
        * bore
        * params[P_N_COMP]
        * params[P_W_COMP]
        * p_ring
        * (1.0 - abs(st))
        * r
        * ar1
    )
    t3 = (
        coeffs[2]
        * params[P_MU_SKIRT]
        * (vp / params[P_SKIRT_FILM])
        * bore
        * params[P_SKIRT_LEN]
        * r
        * ar1
    )
    t4 = coeffs[3] * params[P_N_VALVES] * params[P_SPRING] * r * ar1 * inv_sqrt_omega
    t5 = coeffs[4] * params[P_MU_AUX] * omega
    f_pin = bearing_force_sc_kernel(
        st, ct, p_cyl, omega, bore, r, params[P_CONROD], params[P_M_REC], params[P_M_ROT]
    )
    t6 = coeffs[5] * params[P_R_JB] * f_pin * abs(ct) * inv_sqrt_omega
    out[0] = t1
    out[1] = t2
    out[2] = t3
    out[3] = t4
    out[4] = t5
    out[5] = t6
    return t1 + t2 + t3 + t4 + t5 + t6


@njit(cache=True)
def _components_loop(theta, p_gauge, omega, params, coeffs, out, col0):
    """Evaluate components_kernel along 1-d theta/p; write 7 columns from col0 of out (n, m)."""
    buf = np.empty(6)
    for i in range(theta.shape[0]):
        tot = components_kernel(theta[i], p_gauge[i], omega, params, coeffs, buf)
        for j in range(6):
            out[i, col0 + j] = buf[j]
        out[i, col0 + 6] = tot


@njit(cache=True)
def _engine_loop(theta_deg, offsets_deg, p_gauge, omega, params, coeffs, out):
    """All cylinders (rows of p_gauge) at theta_1 - offset_k, then the engine sums in the last 7 columns."""
    n_cyl = p_gauge.shape[0]
    n = theta_deg.shape[0]
    buf = np.empty(6)
    e0 = 7 * n_cyl
    deg = math.pi / 180.0
    for i in range(n):
        for j in range(7):
            out[i, e0 + j] = 0.0
        for k in range(n_cyl):
            tot = components_kernel(
                (theta_deg[i] - offsets_deg[k]) * deg, p_gauge[k, i], omega, params, coeffs, buf
            )
            c0 = 7 * k
            for j in range(6):
                out[i, c0 + j] = buf[j]
                out[i, e0 + j] += buf[j]
            out[i, c0 + 6] = tot
            out[i, e0 + 6] += tot


# =============================================================================== ring pressure
def ring_elastic_pressure(K, E, height, thickness, ring_radius, width, bore_radius):
    """Ring elastic (installed) pressure on the liner, after Bardzimashvili et al. (2004).

    .. math:: F_t = \\frac{K E I}{r_m^2},\\quad I = \\frac{h t^3}{12},\\quad p_e = \\frac{F_t}{b\\,r}

    Parameters
    ----------
    K : float
        Fitting factor, typically 0.01-0.04 (thesis ch. 5). [-]
    E : float
        Young's modulus of the ring material (thesis: 152 000 MPa). [Pa]
    height : float
        Ring axial height h. [m]
    thickness : float
        Ring radial wall thickness t. [m]
    ring_radius : float
        Ring outer radius r_m (the thesis says "outer diameter" but squares it as a radius;
        docs/equations.md §3 reads it as the outer radius, about D/2). [m]
    width : float
        Ring width b (axial face width). [m]
    bore_radius : float
        Cylinder radius r = D/2. [m]

    Returns
    -------
    p_e : float
        Elastic pressure of the ring on the liner. [Pa]

    Examples
    --------
    The bundled 5L16/24 rings (K 0.02, h = b = 5 mm, t = 6 mm, r_m = r = 80 mm):

    >>> round(ring_elastic_pressure(0.02, 152e9, 5e-3, 6e-3, 0.08, 5e-3, 0.08) / 1e5, 4)
    1.0688

    References
    ----------
    Thesis NTUA 2007, ch. 5; T. Bardzimashvili, J. F. Kelly, E. Romelashvili, "Distortion
    inside a piston bore" (2004).
    """
    vals = dict(
        K=K,
        E=E,
        height=height,
        thickness=thickness,
        ring_radius=ring_radius,
        width=width,
        bore_radius=bore_radius,
    )
    for name, v in vals.items():
        a = as_float_array(v)
        if not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise InputError(
                f"ring_elastic_pressure: {name} must be finite and > 0 (SI units), got {v!r}"
            )
    inertia = height * thickness**3 / 12.0
    f_t = K * E * inertia / ring_radius**2
    return f_t / (width * bore_radius)


# =============================================================================== coefficients
def resolve_coefficients(coefficients=None, base=None) -> dict:
    """Merge partial overrides into the coefficient table.

    Parameters
    ----------
    coefficients : dict, optional
        ``{component: {"c_opt": ..., "e": ...}}``; either key may be left out (partial
        overrides merge over ``base``). Extra ``note``/``source`` keys are ignored.
    base : dict, optional
        Table to start from; default :data:`COEFFICIENTS`.

    Returns
    -------
    dict
        A complete ``{component: {"c_opt": float, "e": float}}`` table (a new dict).
    """
    out = {k: dict(v) for k, v in (base or COEFFICIENTS).items()}
    if coefficients is None:
        return out
    if not isinstance(coefficients, dict):
        raise InputError(
            f"coefficients must be a dict {{component: {{'c_opt': ..., 'e': ...}}}}, got {coefficients!r}"
        )
    for comp, over in coefficients.items():
        if comp not in out:
            raise InputError(
                f"coefficients: unknown component {comp!r}; use one of {list(COMPONENTS)}"
            )
        if not isinstance(over, dict):
            raise InputError(
                f"coefficients[{comp!r}] must be a dict with 'c_opt' and/or 'e', got {over!r}"
            )
        for key, val in over.items():
            if key in ("note", "source"):
                continue
            if key not in ("c_opt", "e"):
                raise InputError(
                    f"coefficients[{comp!r}]: unknown key {key!r}; use 'c_opt' and/or 'e'"
                )
            if isinstance(val, bool) or not isinstance(val, int | float) or not math.isfinite(val):
                raise InputError(
                    f"coefficients[{comp!r}][{key!r}] must be a finite number, got {val!r}"
                )
            if key == "c_opt" and val < 0:
                raise InputError(
                    f"coefficients[{comp!r}]['c_opt'] must be >= 0 (a friction torque is never negative), got {val!r}"
                )
            out[comp][key] = float(val)
    return out


def coefficient_table(coefficients=None) -> np.ndarray:
    """The (6, 2) float64 array ``[[C_opt,i, e_i], ...]`` in :data:`COMPONENTS` order for the kernels."""
    coef = resolve_coefficients(coefficients)
    return np.array([[coef[c]["c_opt"], coef[c]["e"]] for c in COMPONENTS], dtype=np.float64)


def speed_coefficients(speed_rpm, n_ref_rpm, coefficients=None) -> dict:
    """C_i = C_opt,i (n/n_ref)^e_i per component at one speed. [-]"""
    _positive("speed_coefficients", speed_rpm=speed_rpm, n_ref_rpm=n_ref_rpm)
    coef = resolve_coefficients(coefficients)
    return {c: v["c_opt"] * (speed_rpm / n_ref_rpm) ** v["e"] for c, v in coef.items()}


# =============================================================================== validation / packing
_positive = numbers  # enginelab._validate
_count = whole_numbers


def _mu_values(where, mu):
    if isinstance(mu, dict):
        unknown = set(mu) - set(MU_COMPONENTS)
        missing = set(MU_COMPONENTS) - set(mu)
        if unknown or missing:
            raise InputError(
                f"{where}: mu dict needs exactly the keys {list(MU_COMPONENTS)}"
                + (f"; unknown {sorted(unknown)}" if unknown else "")
                + (f"; missing {sorted(missing)}" if missing else "")
            )
        vals = [mu[k] for k in MU_COMPONENTS]
    else:
        vals = [mu, mu, mu]
    for name, v in zip(MU_COMPONENTS, vals):
        _positive(where, **{f"mu[{name}]" if isinstance(mu, dict) else "mu": v})
    return [float(v) for v in vals]


def pack_parameters(
    *,
    bore,
    crank_radius,
    conrod,
    mu,
    p_e,
    n_oil_rings,
    n_comp_rings,
    oil_ring_width,
    comp_ring_width,
    skirt_length,
    skirt_film,
    n_valves,
    valve_spring_load,
    bearing_radius,
    n_ref_rpm,
    pressure_offset=0.0,
    reciprocating_mass=0.0,
    rotating_mass=0.0,
    where="pack_parameters",
) -> np.ndarray:
    """Validate the Rezeka–Henein inputs (SI) and pack them for :func:`components_kernel`.

    Keyword arguments as in :func:`rezeka_henein`. Returns a float64 array of length
    :data:`N_PARAMS` indexed by the ``P_*`` constants.
    """
    _positive(
        where,
        allow_zero=("pressure_offset", "reciprocating_mass", "rotating_mass"),
        pressure_offset=pressure_offset,
        reciprocating_mass=reciprocating_mass,
        rotating_mass=rotating_mass,
    )
    _positive(
        where,
        bore=bore,
        crank_radius=crank_radius,
        conrod=conrod,
        skirt_film=skirt_film,
        n_ref_rpm=n_ref_rpm,
    )
    _positive(
        where,
        allow_zero=(
            "p_e",
            "oil_ring_width",
            "comp_ring_width",
            "skirt_length",
            "valve_spring_load",
            "bearing_radius",
        ),
        p_e=p_e,
        oil_ring_width=oil_ring_width,
        comp_ring_width=comp_ring_width,
        skirt_length=skirt_length,
        valve_spring_load=valve_spring_load,
        bearing_radius=bearing_radius,
    )
    _count(where, n_oil_rings=n_oil_rings, n_comp_rings=n_comp_rings, n_valves=n_valves)
    if conrod <= crank_radius:
        raise InputError(
            f"{where}: conrod ({conrod!r} m) must be longer than crank_radius ({crank_radius!r} m)"
        )
    mu_r, mu_s, mu_a = _mu_values(where, mu)
    p = np.empty(N_PARAMS)
    p[P_BORE], p[P_CRANK], p[P_CONROD] = bore, crank_radius, conrod
    p[P_MU_RING], p[P_MU_SKIRT], p[P_MU_AUX] = mu_r, mu_s, mu_a
    p[P_PE], p[P_N_OIL], p[P_N_COMP] = p_e, n_oil_rings, n_comp_rings
    p[P_W_OIL], p[P_W_COMP] = oil_ring_width, comp_ring_width
    p[P_SKIRT_LEN], p[P_SKIRT_FILM] = skirt_length, skirt_film
    p[P_N_VALVES], p[P_SPRING], p[P_R_JB] = n_valves, valve_spring_load, bearing_radius
    p[P_OMEGA_REF] = units.rpm_to_rad_s(n_ref_rpm)
    p[P_P_ADD] = pressure_offset
    p[P_M_REC], p[P_M_ROT] = reciprocating_mass, rotating_mass
    return p


def _angles_pressures(where, theta, p_gauge):
    th = as_float_array(theta)
    pg = as_float_array(p_gauge)
    try:
        th_b, pg_b = np.broadcast_arrays(th, pg)
    except ValueError:
        raise InputError(
            f"{where}: theta (shape {th.shape}) and p_gauge (shape {pg.shape}) do not broadcast; "
            "give one pressure per angle"
        ) from None
    if th_b.ndim > 1:
        raise InputError(
            f"{where}: theta and p_gauge must be scalars or 1-d (got shape {th_b.shape}); "
            "use engine_friction for several cylinders"
        )
    if not np.all(np.isfinite(th_b)):
        raise InputError(
            f"{where}: theta has NaN/inf at index {int(np.flatnonzero(~np.isfinite(np.atleast_1d(th_b)))[0])}; "
            "give finite crank angles [rad]"
        )
    if not np.all(np.isfinite(pg_b)):
        raise InputError(
            f"{where}: p_gauge has NaN/inf at index {int(np.flatnonzero(~np.isfinite(np.atleast_1d(pg_b)))[0])}; "
            "fill or drop the gaps in the pressure trace [Pa]"
        )
    return (
        np.ascontiguousarray(np.atleast_1d(th_b), dtype=np.float64),
        np.ascontiguousarray(np.atleast_1d(pg_b), dtype=np.float64),
    )


def _index_of(theta, p_gauge, n):
    for x in (theta, p_gauge):
        if isinstance(x, pd.Series) and len(x) == n:
            return x.index
    return pd.RangeIndex(n)


def _evaluate(where, theta, p_gauge, speed_rpm, params, coefficients):
    _positive(where, speed_rpm=speed_rpm)
    th, pg = _angles_pressures(where, theta, p_gauge)
    omega = units.rpm_to_rad_s(float(speed_rpm))
    coeffs = np.empty(6)
    speed_coefficients_kernel(omega, params, coefficient_table(coefficients), coeffs)
    out = np.empty((th.shape[0], 7))
    _components_loop(th, pg, omega, params, coeffs, out, 0)
    return out


# =============================================================================== public functions
def rezeka_henein(
    theta,
    p_gauge,
    *,
    speed_rpm,
    bore,
    crank_radius,
    conrod,
    mu,
    p_e,
    n_oil_rings,
    n_comp_rings,
    oil_ring_width,
    comp_ring_width,
    skirt_length,
    skirt_film,
    n_valves,
    valve_spring_load,
    bearing_radius,
    n_ref_rpm,
    coefficients=None,
    pressure_offset=0.0,
    reciprocating_mass=0.0,
    rotating_mass=0.0,
) -> pd.DataFrame:
    """All six Rezeka–Henein friction torques of one cylinder, per crank angle.

    Parameters
    ----------
    theta : float, array_like or pandas.Series
        Crank angle of the cylinder from its firing TDC. [rad]
    p_gauge : float, array_like or pandas.Series
        Cylinder pressure minus crankcase pressure, broadcast against ``theta``. [Pa]
    speed_rpm : float
        Engine speed n. [rpm]
    bore : float
        Cylinder bore D. [m]
    crank_radius : float
        Crank radius r = stroke/2. [m]
    conrod : float
        Connecting-rod length L. [m]
    mu : float or dict
        Dynamic oil viscosity; a dict gives one per component that uses it, keys
        ``ring_viscous``, ``piston_skirt``, ``auxiliaries``. [Pa s]
    p_e : float
        Ring elastic pressure (:func:`ring_elastic_pressure`). [Pa]
    n_oil_rings, n_comp_rings : int
        Numbers of oil-control and compression rings n_o, n_c. [-]
    oil_ring_width, comp_ring_width : float
        Ring widths w_o, w_c. [m]
    skirt_length : float
        Piston-skirt length L_ps. [m]
    skirt_film : float
        Skirt oil-film thickness h. [m]
    n_valves : int
        Valves per cylinder n_v. [-]
    valve_spring_load : float
        Valve-spring load N_s (per valve). [N]
    bearing_radius : float
        Journal-bearing radius r_jb. [m]
    n_ref_rpm : float
        Reference speed of the coefficients C_i = C_opt,i (n/n_ref)^e_i. [rpm]
    coefficients : dict, optional
        Partial overrides of :data:`COEFFICIENTS` (see :func:`resolve_coefficients`).
    pressure_offset : float, optional
        Added to ``p_gauge`` in the ring and loaded-bearing terms: 0 is the thesis' gauge
        reading, the crankcase pressure gives the absolute reading
        (``[friction] pressure_reading``, docs/friction.md). [Pa]
    reciprocating_mass, rotating_mass : float, optional
        Per-cylinder masses whose inertia forces join the gas force in the loaded-bearing
        term (:func:`bearing_force_kernel`); 0 and 0 (default) is the thesis' gas-only
        load. [kg]

    Returns
    -------
    pandas.DataFrame
        One row per theta (the Series index if ``theta`` or ``p_gauge`` is a Series),
        columns ``ring_viscous, ring_mixed, piston_skirt, valve_train, auxiliaries,
        loaded_bearings, total``. [N m]

    Notes
    -----
    ``p + p_e`` is clipped at 0 in the two ring terms and the loaded-bearing term uses
    |p|, so every component is >= 0 for any gauge pressure (see the module docstring).

    References
    ----------
    Rezeka, S. F., Henein, N. A. (1984). A new approach to evaluate instantaneous friction
    and its components in internal combustion engines. SAE 840179. Thesis NTUA 2007, ch. 5.
    """
    params = pack_parameters(
        bore=bore,
        crank_radius=crank_radius,
        conrod=conrod,
        mu=mu,
        p_e=p_e,
        n_oil_rings=n_oil_rings,
        n_comp_rings=n_comp_rings,
        oil_ring_width=oil_ring_width,
        comp_ring_width=comp_ring_width,
        skirt_length=skirt_length,
        skirt_film=skirt_film,
        n_valves=n_valves,
        valve_spring_load=valve_spring_load,
        bearing_radius=bearing_radius,
        n_ref_rpm=n_ref_rpm,
        pressure_offset=pressure_offset,
        reciprocating_mass=reciprocating_mass,
        rotating_mass=rotating_mass,
        where="rezeka_henein",
    )
    out = _evaluate("rezeka_henein", theta, p_gauge, speed_rpm, params, coefficients)
    return pd.DataFrame(
        out, columns=list(COLUMNS), index=_index_of(theta, p_gauge, out.shape[0]), copy=False
    )


# Placeholder values for the inputs a single component does not use (they only have to be valid).
_UNUSED = dict(
    bore=1.0,
    crank_radius=1.0,
    conrod=4.0,
    mu=1.0,
    p_e=0.0,
    n_oil_rings=0,
    n_comp_rings=0,
    oil_ring_width=0.0,
    comp_ring_width=0.0,
    skirt_length=0.0,
    skirt_film=1.0,
    n_valves=0,
    valve_spring_load=0.0,
    bearing_radius=0.0,
)


def _one(name, theta, p_gauge, speed_rpm, n_ref_rpm, coefficients, kw):
    args = dict(_UNUSED)
    args.update(kw)
    params = pack_parameters(n_ref_rpm=n_ref_rpm, where=name, **args)
    out = _evaluate(name, theta, p_gauge, speed_rpm, params, coefficients)[
        :, COMPONENTS.index(name)
    ]
    for x in (theta, p_gauge):
        if isinstance(x, pd.Series):
            return pd.Series(out, index=x.index, name=name)
    if np.ndim(theta) == 0 and np.ndim(p_gauge) == 0:
        return float(out[0])
    return out


def ring_viscous(
    theta,
    p_gauge,
    *,
    speed_rpm,
    bore,
    crank_radius,
    conrod,
    mu,
    p_e,
    n_oil_rings,
    n_comp_rings,
    oil_ring_width,
    n_ref_rpm,
    coefficients=None,
):
    """Ring viscous-lubrication torque T_rvl (component 1). [N m]

    .. math:: T_{rvl} = C_1\\sqrt{\\mu |v_p| w_o (p + p_e)}\\,(n_o + 0.4 n_c)\\,D\\,r\\,|R_1|

    Parameters as in :func:`rezeka_henein` (``mu`` a float [Pa s]); ``p + p_e`` clipped
    at 0. Returns the type of ``theta``/``p_gauge`` (float, ndarray or Series). [N m]
    Source: thesis NTUA 2007 ch. 5 eq. 1, table 1; Rezeka & Henein (1984).
    """
    return _one(
        "ring_viscous",
        theta,
        p_gauge,
        speed_rpm,
        n_ref_rpm,
        coefficients,
        dict(
            bore=bore,
            crank_radius=crank_radius,
            conrod=conrod,
            mu=mu,
            p_e=p_e,
            n_oil_rings=n_oil_rings,
            n_comp_rings=n_comp_rings,
            oil_ring_width=oil_ring_width,
        ),
    )


def ring_mixed(
    theta,
    p_gauge,
    *,
    speed_rpm,
    bore,
    crank_radius,
    conrod,
    p_e,
    n_comp_rings,
    comp_ring_width,
    n_ref_rpm,
    coefficients=None,
):
    """Ring mixed-lubrication torque T_rml (component 2). [N m]

    .. math:: T_{rml} = C_2\\,\\pi D\\,n_c\\,w_c\\,(p + p_e)(1 - |\\sin\\theta|)\\,r\\,|R_1|

    Zero at 0 and 180 °CA (R1 = 0) and at 90 °CA (|sin| = 1). ``p + p_e`` clipped at 0.
    Source: thesis NTUA 2007 ch. 5 eq. 2, table 2; Rezeka & Henein (1984).
    """
    return _one(
        "ring_mixed",
        theta,
        p_gauge,
        speed_rpm,
        n_ref_rpm,
        coefficients,
        dict(
            bore=bore,
            crank_radius=crank_radius,
            conrod=conrod,
            p_e=p_e,
            n_comp_rings=n_comp_rings,
            comp_ring_width=comp_ring_width,
        ),
    )


def piston_skirt(
    theta,
    p_gauge=0.0,
    *,
    speed_rpm,
    bore,
    crank_radius,
    conrod,
    mu,
    skirt_length,
    skirt_film,
    n_ref_rpm,
    coefficients=None,
):
    """Piston-skirt torque T_ps (component 3), independent of pressure. [N m]

    .. math:: T_{ps} = C_3\\,\\mu\\,\\frac{|r\\omega R_1|}{h}\\,D\\,L_{ps}\\,r\\,|R_1|

    Source: thesis NTUA 2007 ch. 5 eq. 3, table 3; Rezeka & Henein (1984).
    """
    return _one(
        "piston_skirt",
        theta,
        p_gauge,
        speed_rpm,
        n_ref_rpm,
        coefficients,
        dict(
            bore=bore,
            crank_radius=crank_radius,
            conrod=conrod,
            mu=mu,
            skirt_length=skirt_length,
            skirt_film=skirt_film,
        ),
    )


def valve_train(
    theta,
    p_gauge=0.0,
    *,
    speed_rpm,
    crank_radius,
    conrod,
    n_valves,
    valve_spring_load,
    n_ref_rpm,
    coefficients=None,
):
    """Valve-train torque T_val (component 4). [N m]

    .. math:: T_{val} = C_4\\,n_v\\,N_s\\,r\\,|R_1|\\,\\omega^{-0.5}

    Source: thesis NTUA 2007 ch. 5 eq. 4, table 4; Rezeka & Henein (1984).
    """
    return _one(
        "valve_train",
        theta,
        p_gauge,
        speed_rpm,
        n_ref_rpm,
        coefficients,
        dict(
            crank_radius=crank_radius,
            conrod=conrod,
            n_valves=n_valves,
            valve_spring_load=valve_spring_load,
        ),
    )


def auxiliaries(theta, p_gauge=0.0, *, speed_rpm, mu, n_ref_rpm, coefficients=None):
    """Auxiliaries and unloaded-bearings torque T_aub (component 5), constant over the cycle. [N m]

    .. math:: T_{aub} = C_5\\,\\mu\\,\\omega

    ``theta`` only sets the shape of the result. Source: thesis NTUA 2007 ch. 5 eq. 5,
    table 5; Rezeka & Henein (1984).
    """
    return _one("auxiliaries", theta, p_gauge, speed_rpm, n_ref_rpm, coefficients, dict(mu=mu))


def loaded_bearings(
    theta,
    p_gauge,
    *,
    speed_rpm,
    bore,
    crank_radius,
    conrod,
    bearing_radius,
    n_ref_rpm,
    coefficients=None,
):
    """Loaded-bearings torque T_lb (component 6). [N m]

    .. math:: T_{lb} = C_6\\,\\frac{\\pi D^2}{4}\\,r_{jb}\\,|p|\\,|\\cos\\theta|\\,\\omega^{-0.5}

    |p| is used (the bearing carries the magnitude of the gas force), so T_lb >= 0.
    Source: thesis NTUA 2007 ch. 5 eq. 6, table 6; Rezeka & Henein (1984).
    """
    return _one(
        "loaded_bearings",
        theta,
        p_gauge,
        speed_rpm,
        n_ref_rpm,
        coefficients,
        dict(bore=bore, crank_radius=crank_radius, conrod=conrod, bearing_radius=bearing_radius),
    )


# =============================================================================== engine level
class EngineFrictionParameters(NamedTuple):
    """What :func:`engine_parameters` returns (unpackable as a 4-tuple)."""

    kwargs: dict  # keyword arguments for rezeka_henein (without theta, p_gauge)
    params: np.ndarray  # packed float64[N_PARAMS] for components_kernel
    table: np.ndarray  # float64[6, 2] (C_opt, e) for speed_coefficients_kernel
    coeffs: np.ndarray  # float64[6] C_i at speed_rpm


def engine_coefficients(engine, coefficients=None) -> dict:
    """Coefficient table of an engine.

    Defaults <- the file's ``[friction.coefficients]``, every C_opt,i times the file's
    ``friction.scale`` (default 1; a calibrated overall scale, docs/calibration.md) <- the
    per-call ``coefficients``.
    """
    fsec = getattr(engine, "friction", None)
    file_over = getattr(fsec, "coefficients", None)
    try:
        base = resolve_coefficients(file_over)
    except InputError as exc:
        raise EngineDataError(f"{engine.source}: [friction.coefficients]: {exc}") from None
    scale = float(getattr(fsec, "scale", 1.0))
    for v in base.values():
        v["c_opt"] *= scale
    return resolve_coefficients(coefficients, base=base)


def engine_readings(engine) -> dict:
    """The reading choices of an engine file (``[friction]`` keys of :data:`READINGS`).

    A key the file leaves out takes the thesis' reading (the first of each tuple).
    """
    fsec = getattr(engine, "friction", None)
    out = {}
    for key, choices in READINGS.items():
        val = getattr(fsec, key, choices[0])
        if val not in choices:
            raise EngineDataError(
                f"{engine.source}: friction.{key} = {val!r}; use one of {list(choices)} "
                "(docs/friction.md explains each)"
            )
        out[key] = val
    return out


def ring_zone_oil_temperature(engine) -> float:
    """Oil-film temperature of the ring viscous term [K].

    ``friction.ring_temperature_reading = "fixed"`` (default): the file's
    ``oil.ring_temperature_C``. ``"liner"``: the film on the liner is a few micrometres
    thick, so it runs at the liner surface temperature plus the heating in the ring
    contact, T_ring = T_liner + dT (``heat_transfer.liner_temperature_C`` and
    ``oil.ring_temperature_rise_K``, default 0). Source: Morris, Rahmani, Rahnejat, King &
    Fitzsimons, Tribology International 59 (2013) 248-258 (the inlet film temperature of a
    compression ring follows the liner surface; contact heating adds to it); Heywood (1988)
    section 12.6 for the liner temperature.
    """
    rd = engine_readings(engine)["ring_temperature_reading"]
    oil = getattr(engine, "oil", None)
    if rd == "fixed":
        t = getattr(oil, "ring_temperature", None)
        if t is None:
            raise EngineDataError(
                f"{engine.source}: oil.ring_temperature_C is missing; add it or set "
                'friction.ring_temperature_reading = "liner"'
            )
        return float(t)
    ht = getattr(engine, "heat_transfer", None)
    t_liner = getattr(ht, "liner_temperature", None)
    if t_liner is None:
        raise EngineDataError(
            f'{engine.source}: friction.ring_temperature_reading = "liner" needs '
            'heat_transfer.liner_temperature_C; add it or use "fixed" with oil.ring_temperature_C'
        )
    return float(t_liner) + float(getattr(oil, "ring_temperature_rise", 0.0))


def engine_parameters(engine, speed_rpm, coefficients=None) -> EngineFrictionParameters:
    """Rezeka–Henein inputs of an :class:`~enginelab.engine.Engine` at one speed.

    Geometry and rings from the engine file; p_e by :func:`ring_elastic_pressure` with the
    ring radius r_m = D/2 (``friction.ring_radius_reading = "radius"``, default) or r_m = D
    (``"outer_diameter"``, the thesis' words read literally); mu per component from
    :mod:`enginelab.oils` at :func:`ring_zone_oil_temperature` (ring viscous),
    ``oil.skirt_temperature`` (skirt) and ``oil.auxiliaries_temperature`` (auxiliaries) [K];
    ``oil.bearing_temperature`` is not used because the loaded-bearing equation has no mu.
    ``friction.pressure_reading = "absolute"`` adds the crankcase pressure
    (``crankshaft.crankcase_pressure_bar``, else 1 bar) to the gauge pressure in the
    ring and bearing terms; ``friction.bearing_loads = "gas_and_inertia"`` adds the inertia
    of ``bearings.reciprocating_mass_kg`` and ``bearings.rotating_mass_kg``.
    Coefficients: :func:`engine_coefficients`.

    Parameters
    ----------
    engine : Engine or str
        Engine object or a name/path for :meth:`Engine.load`.
    speed_rpm : float
        Engine speed. [rpm]
    coefficients : dict, optional
        Per-call partial overrides.

    Returns
    -------
    EngineFrictionParameters
        ``(kwargs, params, table, coeffs)``: ``rezeka_henein(theta, p, **kwargs)`` works
        directly (it includes ``speed_rpm`` and ``coefficients``).
    """
    from .engine import Engine
    from .oils import Oil

    eng = Engine.load(engine)
    _positive("engine_parameters", speed_rpm=speed_rpm)
    g, rg = eng.geometry, eng.rings
    rd = engine_readings(eng)
    r_m = g.bore / 2.0 if rd["ring_radius_reading"] == "radius" else g.bore
    p_e = ring_elastic_pressure(
        rg.fitting_factor,
        rg.youngs_modulus,
        rg.ring_height,
        rg.radial_thickness,
        r_m,
        rg.compression_ring_width,
        g.bore / 2.0,
    )
    oil = Oil.load(eng.oil.grade)
    mu = {
        "ring_viscous": float(oil.dynamic_viscosity(ring_zone_oil_temperature(eng))),
        "piston_skirt": float(oil.dynamic_viscosity(eng.oil.skirt_temperature)),
        "auxiliaries": float(oil.dynamic_viscosity(eng.oil.auxiliaries_temperature)),
    }
    p_off = 0.0
    if rd["pressure_reading"] == "absolute":
        cc = getattr(eng, "crankshaft", None)
        p_off = float(getattr(cc, "crankcase_pressure", units.BAR))
    m_rec = m_rot = 0.0
    if rd["bearing_loads"] == "gas_and_inertia":
        b = eng.bearings
        m_rec = getattr(b, "reciprocating_mass", None)
        m_rot = getattr(b, "rotating_mass", None)
        if m_rec is None or m_rot is None:
            raise EngineDataError(
                f'{eng.source}: friction.bearing_loads = "gas_and_inertia" needs '
                "bearings.reciprocating_mass_kg and bearings.rotating_mass_kg; add them"
            )
    coef = engine_coefficients(eng, coefficients)
    kwargs = dict(
        speed_rpm=float(speed_rpm),
        bore=g.bore,
        crank_radius=g.crank_radius,
        conrod=g.conrod_length,
        mu=mu,
        p_e=p_e,
        n_oil_rings=rg.n_oil,
        n_comp_rings=rg.n_compression,
        oil_ring_width=rg.oil_ring_width,
        comp_ring_width=rg.compression_ring_width,
        skirt_length=eng.skirt.length,
        skirt_film=eng.skirt.film_thickness,
        n_valves=eng.valve_train.valves_per_cylinder,
        valve_spring_load=eng.valve_train.spring_load,
        bearing_radius=eng.bearings.journal_radius,
        n_ref_rpm=eng.friction.n_ref_rpm,
        coefficients=coef,
        pressure_offset=p_off,
        reciprocating_mass=float(m_rec),
        rotating_mass=float(m_rot),
    )
    pk = {k: v for k, v in kwargs.items() if k not in ("speed_rpm", "coefficients")}
    params = pack_parameters(where=f"{eng.source}", **pk)
    table = coefficient_table(coef)
    coeffs = np.empty(6)
    speed_coefficients_kernel(units.rpm_to_rad_s(float(speed_rpm)), params, table, coeffs)
    return EngineFrictionParameters(kwargs, params, table, coeffs)


def engine_friction(theta_deg, p_gauge, engine, speed_rpm, coefficients=None) -> pd.DataFrame:
    """Friction torques of every cylinder and of the engine, per crank angle of cylinder 1.

    Parameters
    ----------
    theta_deg : array_like, shape (n_theta,)
        Crank angle of cylinder 1 from its firing TDC. [°CA]
    p_gauge : array_like, shape (n_cyl, n_theta)
        Gauge pressure of each cylinder; row k is cylinder k+1 at the same instants, i.e. at
        its own crank angle theta_1 - offset_k (offsets from
        :meth:`Engine.firing_offsets_deg`). A DataFrame is read as samples x cylinders
        (one column per cylinder) and transposed. [Pa]
    engine : Engine or str
        The engine (cylinder count, firing order, friction inputs).
    speed_rpm : float
        Engine speed. [rpm]
    coefficients : dict, optional
        Partial overrides of the Rezeka–Henein coefficients.

    Returns
    -------
    pandas.DataFrame
        Index ``theta_deg`` (cylinder 1, as given); columns a MultiIndex
        ``(cylinder, component)`` with cylinder 1..n_cyl (int) and ``"engine"`` last, and
        component in ``ring_viscous ... loaded_bearings, total``. [N m]
        ``df["engine"]`` is the engine total per component (the sum over cylinders),
        ``df[3]`` cylinder 3's table.
    """
    from .engine import Engine

    eng = Engine.load(engine)
    th = as_float_array(theta_deg)
    pg = (
        p_gauge.to_numpy(dtype=float).T
        if isinstance(p_gauge, pd.DataFrame)
        else as_float_array(p_gauge)
    )
    z = eng.engine.cylinders
    if th.ndim != 1:
        raise InputError(f"engine_friction: theta_deg must be 1-d (n_theta,), got shape {th.shape}")
    if pg.shape != (z, th.shape[0]):
        raise InputError(
            f"engine_friction: p_gauge must have shape (n_cyl, n_theta) = ({z}, {th.shape[0]}) "
            f"for {eng.name}, got {pg.shape}; one row per cylinder"
        )
    if not np.all(np.isfinite(th)):
        raise InputError("engine_friction: theta_deg has NaN/inf; give finite crank angles [deg]")
    bad = ~np.isfinite(pg)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise InputError(
            f"engine_friction: p_gauge of cylinder {k + 1} is NaN/inf at sample {i}; fill or drop the gap [Pa]"
        )
    fp = engine_parameters(eng, speed_rpm, coefficients)
    out = np.empty((th.shape[0], 7 * (z + 1)))
    _engine_loop(
        np.ascontiguousarray(th),
        np.asarray(eng.firing_offsets_deg(), dtype=np.float64),
        np.ascontiguousarray(pg),
        units.rpm_to_rad_s(float(speed_rpm)),
        fp.params,
        fp.coeffs,
        out,
    )
    cols = pd.MultiIndex.from_tuples(
        [(k, c) for k in [*range(1, z + 1), "engine"] for c in COLUMNS],
        names=["cylinder", "component"],
    )
    idx = theta_deg.index if isinstance(theta_deg, pd.Series) else pd.Index(th, name="theta_deg")
    return pd.DataFrame(out, index=idx, columns=cols, copy=False)


# =============================================================================== FMEP
def fmep(torque, total_swept_volume):
    """Friction mean effective pressure of a torque over one uniformly sampled cycle.

    .. math:: \\mathrm{FMEP} = \\frac{\\int_0^{4\\pi} T\\,d\\theta}{V_{d}} = \\frac{4\\pi\\,\\overline{T}}{V_d}

    Parameters
    ----------
    torque : array_like, pandas.Series or pandas.DataFrame
        Torque samples uniformly spaced over exactly one 720 °CA cycle (endpoint not
        repeated); a DataFrame gives one FMEP per column. [N m]
    total_swept_volume : float
        Swept volume the torque belongs to (one cylinder's for a cylinder torque, the
        engine's for the engine total). [m^3]

    Returns
    -------
    float or pandas.Series
        FMEP. [Pa]

    References
    ----------
    docs/equations.md §3; Heywood (1988) eq. (2.19) with n_R = 2.
    """
    _positive("fmep", total_swept_volume=total_swept_volume)
    if isinstance(torque, pd.DataFrame):
        a = torque.to_numpy(dtype=float)
    else:
        a = as_float_array(torque)
    if a.ndim == 0 or a.shape[0] < 2:
        raise InputError("fmep: give the torque samples of one whole cycle (at least 2 samples)")
    if not np.all(np.isfinite(a)):
        raise InputError("fmep: torque has NaN/inf samples; fill or drop them first")
    val = 4.0 * math.pi * a.mean(axis=0) / total_swept_volume
    if isinstance(torque, pd.DataFrame):
        return pd.Series(val, index=torque.columns, name="fmep_Pa")
    return float(val) if np.ndim(val) == 0 else val


def fmep_breakdown(table: pd.DataFrame, total_swept_volume) -> pd.DataFrame:
    """FMEP per component and its share of the total.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`rezeka_henein` table (one cylinder; give that cylinder's swept volume) or an
        :func:`engine_friction` table (its ``"engine"`` block is used; give the engine's total
        swept volume), over one uniformly sampled cycle. [N m]
    total_swept_volume : float
        Matching swept volume. [m^3]

    Returns
    -------
    pandas.DataFrame
        Index ``ring_viscous ... loaded_bearings, total``; columns ``fmep_Pa`` [Pa],
        ``fmep_bar`` [bar] and ``share`` (fraction of the total) [-].
    """
    if isinstance(table.columns, pd.MultiIndex):
        if "engine" not in table.columns.get_level_values(0):
            raise InputError(
                "fmep_breakdown: a MultiIndex table needs an 'engine' block (engine_friction output)"
            )
        table = table["engine"]
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise InputError(
            f"fmep_breakdown: table lacks columns {missing}; pass a rezeka_henein/engine_friction table"
        )
    f = fmep(table[list(COLUMNS)], total_swept_volume)
    out = pd.DataFrame({"fmep_Pa": f, "fmep_bar": f / units.BAR})
    tot = f["total"]
    out["share"] = f / tot if tot > 0 else np.nan
    out.index.name = "component"
    return out
