"""Slider-crank kinematics of the piston (docs/equations.md §1; Heywood 1988, section 2.2).

Symbols: r crank radius [m], L connecting-rod length [m], lambda = r/L [-],
theta crank angle [rad] from TDC. Arrays broadcast; scalars give floats; a pandas
Series gives a Series with the same index.

The ``*_kernel`` functions are numba-compiled scalar versions used inside the
engine model's integration loop; the public functions wrap the same arithmetic
for arrays, so there is one implementation of each equation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import vectorize

from ._arrays import wrap_like
from ._jit import inline_kernel, kernel
from ._validate import array
from .errors import InputError


@kernel
def piston_position_kernel(theta, crank_radius, conrod):
    """x(theta) = r(1 - cos theta) + L(1 - sqrt(1 - lambda^2 sin^2 theta)) [m]."""
    lam = crank_radius / conrod
    s = math.sin(theta)
    return crank_radius * (1.0 - math.cos(theta)) + conrod * (
        1.0 - math.sqrt(1.0 - lam * lam * s * s)
    )


@kernel
def velocity_factor_sc_kernel(s, c, crank_radius, conrod):
    """R1 from s = sin theta, c = cos theta: s [1 + lambda c / sqrt(1 - lambda^2 s^2)] [-]."""
    lam = crank_radius / conrod
    return s * (1.0 + lam * c / math.sqrt(1.0 - lam * lam * s * s))


@inline_kernel  # a theta form calling the sin/cos form: no extra call
def velocity_factor_kernel(theta, crank_radius, conrod):
    """R1(theta) = sin theta [1 + lambda cos theta / sqrt(1 - lambda^2 sin^2 theta)] [-]."""
    return velocity_factor_sc_kernel(math.sin(theta), math.cos(theta), crank_radius, conrod)


@kernel
def position_velocity_sc_kernel(s, c, crank_radius, conrod):
    """(x [m], R1 [-]) together from s = sin theta, c = cos theta: one sqrt for both.

    The engine loop passes the sines and cosines of all cylinders, rotated from cylinder 1's
    (:func:`enginelab.engine_kernels.system_rhs_kernel`), so the trigonometry is evaluated once
    per right-hand side instead of in every cylinder and friction term.
    """
    lam = crank_radius / conrod
    root = math.sqrt(1.0 - lam * lam * s * s)
    return crank_radius * (1.0 - c) + conrod * (1.0 - root), s * (1.0 + lam * c / root)


@inline_kernel  # a theta form calling the sin/cos form: no extra call
def position_velocity_kernel(theta, crank_radius, conrod):
    """(x(theta) [m], R1(theta) [-]) together: one sin, cos and sqrt for both (the time loop needs both)."""
    return position_velocity_sc_kernel(math.sin(theta), math.cos(theta), crank_radius, conrod)


# compiled on the first call (float64), not at import: an eager signature cost ~0.35 s of every
# `import enginelab`, paid also by the CLI and kernels that never call these ufuncs
@vectorize(cache=True)
def _piston_position_u(theta, crank_radius, conrod):
    return piston_position_kernel(theta, crank_radius, conrod)


@vectorize(cache=True)
def _velocity_factor_u(theta, crank_radius, conrod):
    return velocity_factor_kernel(theta, crank_radius, conrod)


def _check_geometry(crank_radius, conrod):
    array("crank_radius", crank_radius, positive=True, unit="m")
    if not np.all(np.asarray(conrod) > np.asarray(crank_radius)):
        raise InputError(
            f"conrod ({conrod!r} m) must be longer than the crank radius ({crank_radius!r} m)"
        )


def piston_position(theta, crank_radius, conrod):
    """Piston displacement from TDC.

    .. math:: x(\\theta) = r(1-\\cos\\theta) + L\\left(1-\\sqrt{1-\\lambda^2\\sin^2\\theta}\\right)

    Parameters
    ----------
    theta : float, array_like or pandas.Series
        Crank angle from TDC. [rad]
    crank_radius : float
        Crank radius r = stroke/2. [m]
    conrod : float
        Connecting-rod length L (centre to centre). [m]

    Returns
    -------
    x : same type as ``theta``
        Distance of the piston from its TDC position. [m]

    References
    ----------
    Heywood, J. B. (1988). Internal Combustion Engine Fundamentals, eq. (2.5).
    """
    _check_geometry(crank_radius, conrod)
    return wrap_like(
        theta,
        _piston_position_u(np.asarray(theta, dtype=float), float(crank_radius), float(conrod)),
    )


def velocity_factor(theta, crank_radius, conrod):
    """Dimensionless piston-velocity factor R1 of Rezeka & Henein (1984).

    .. math:: R_1(\\theta) = \\sin\\theta\\left[1 + \\frac{\\lambda\\cos\\theta}{\\sqrt{1-\\lambda^2\\sin^2\\theta}}\\right]

    so that the piston speed is :math:`v_p = r\\,\\omega\\,R_1` and
    :math:`dV/d\\theta = A_p\\,r\\,R_1`.

    Parameters
    ----------
    theta : float, array_like or pandas.Series
        Crank angle from TDC. [rad]
    crank_radius : float
        Crank radius r. [m]
    conrod : float
        Connecting-rod length L. [m]

    Returns
    -------
    R1 : same type as ``theta``
        Velocity factor. [-]

    References
    ----------
    Rezeka, S. F., Henein, N. A. (1984). SAE 840179; thesis (NTUA 2007) chapter 5.
    """
    _check_geometry(crank_radius, conrod)
    return wrap_like(
        theta,
        _velocity_factor_u(np.asarray(theta, dtype=float), float(crank_radius), float(conrod)),
    )


def piston_speed(theta, crank_radius, conrod, omega):
    """Instantaneous piston speed v_p = r omega R1. [m/s] (omega in [rad/s])."""
    return velocity_factor(theta, crank_radius, conrod) * crank_radius * omega


def cylinder_volume(theta, bore, crank_radius, conrod, compression_ratio):
    """Cylinder volume V = V_c + A_p x(theta) with V_c = V_d/(eps - 1). [m^3]

    Parameters
    ----------
    theta : float, array_like or pandas.Series
        Crank angle from firing TDC. [rad]
    bore : float
        Cylinder bore D. [m]
    crank_radius, conrod : float
        Crank radius and connecting-rod length. [m]
    compression_ratio : float
        Geometric compression ratio eps > 1. [-]
    """
    if compression_ratio <= 1:
        raise InputError(f"compression_ratio must be > 1, got {compression_ratio!r}")
    area = math.pi * bore**2 / 4.0
    v_d = area * 2.0 * crank_radius
    return v_d / (compression_ratio - 1.0) + area * piston_position(theta, crank_radius, conrod)


def volume_derivative(theta, bore, crank_radius, conrod):
    """dV/dtheta = A_p r R1. [m^3/rad]"""
    return math.pi * bore**2 / 4.0 * crank_radius * velocity_factor(theta, crank_radius, conrod)


def mean_piston_speed(stroke, speed_rpm):
    """Mean piston speed c_m = 2 s n / 60. [m/s] (stroke [m], speed [rpm])."""
    return 2.0 * stroke * speed_rpm / 60.0
