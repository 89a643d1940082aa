"""The whole-engine kernels on their own (also run without numba's JIT by `make test`).

Two cycles from the default start at a fixed fuel: short enough for the Python reading of the
kernels (NUMBA_DISABLE_JIT=1), long enough to cross every event of every cylinder.
"""

import math

import numpy as np
import pytest

import enginelab as el
from enginelab import engine_model as em
from enginelab import engine_results as er
from enginelab.crankshaft import Load
from enginelab.engine_kernels import HEAD, N_HEAD, NB, STATE


@pytest.fixture(scope="module")
def two_cycles():
    eng = el.Engine.load("man-5l16-24")
    m = em._Model(eng, 1.0)
    Y, evs = m.initial_state(1.0, 1200.0)
    run = em.EngineRun(m, Y, evs, Load.power(500e3, 1200.0))
    out = []
    for _ in range(2):
        y0 = run.Y.copy()
        res = run.cycle(fixed_fuel=0.5e-3, record=True)
        out.append((y0, run.Y.copy(), res))
    return m, run, out


def test_mass_is_conserved_over_each_cycle(two_cycles):
    # compressor air + fuel burned = turbine flow + change of the stored mass, to the integration error
    m, run, out = two_cycles
    for y0, y1, res in out:
        b = er._balances(res, y0, y1, m)
        assert abs(b["mass_residual"]) < 1e-9
        assert abs(b["burned_fuel_residual"] - (res["_fuel"] - res["_fbt"]) / res["_fuel"]) < 1e-12


def test_every_cylinder_gets_its_fuel_at_inlet_closure(two_cycles):
    # the second cycle: each of the five cylinders passes IVC once and is given the fixed fuel
    m, run, out = two_cycles
    res = out[1][2]
    assert res["fuel_per_cycle_mg"] == pytest.approx(500.0, rel=1e-12)  # 0.5 g = 500 mg
    for k in range(m.nc):
        assert run.cyls[k, el.cylinder.CYL.fuel_mass] == 0.5e-3
    # and burns it within the cycle (ignition and Watson's burn of every cylinder)
    burned = sum(out[1][1][N_HEAD + k * NB + STATE.mf] for k in range(m.nc))
    assert burned == pytest.approx(m.nc * 0.5e-3, rel=0.05)


def test_speed_is_held_and_time_advances_by_a_cycle(two_cycles):
    m, run, out = two_cycles
    for y0, y1, _res in out:
        assert y1[HEAD.w] == y0[HEAD.w]  # crankshaft held (steady driver's dynamometer)
        assert y1[HEAD.t] - y0[HEAD.t] == pytest.approx(4 * math.pi / y0[HEAD.w], rel=1e-12)
    table = run.crank_table()
    assert len(table) == m.n_steps + 1 and np.all(np.isfinite(table["cyl1_p_bar"]))


def test_each_cylinder_of_the_engine_loop_is_the_cylinder_kernel_at_its_own_angle(two_cycles):
    # The engine loop rotates sin and cos of cylinder 1's angle to every cylinder's theta_1 - phi_k
    # (engine_kernels.system_rhs_kernel); the cylinder and friction kernels take them. Each
    # cylinder's derivatives and friction torques must equal the theta forms evaluated with
    # math.sin/cos at that cylinder's own angle, over the whole cycle (a wrong sign or offset
    # in the rotation puts a cylinder at another angle).
    from enginelab import cylinder as cy
    from enginelab import friction as fr
    from enginelab.engine_kernels import CREC, system_rhs_kernel

    m, run, _ = two_cycles
    S = run.system()
    Y = run.Y.copy()
    dY = np.zeros_like(Y)
    dy, aux, out = np.zeros(cy.N_Y), np.zeros(cy.N_AUX), np.zeros(len(fr.COMPONENTS))
    loop_y, own_y, loop_f, own_f = [], [], [], []
    for theta1 in run.theta + np.radians(np.arange(0.5, 720.0, 7.0)):
        omega = system_rhs_kernel(theta1, Y, S, dY)
        for k in range(len(S.offsets)):
            b = N_HEAD + k * NB
            th = theta1 - S.offsets[k]
            cy.cylinder_rhs_kernel(
                th, Y[b : b + cy.N_Y], omega, S.cyls[k], S.cdt, S.comb, S.evs[k], S.inlet,
                S.exhaust, S.gas, dy, aux,
            )  # fmt: skip
            loop_y.append(dY[b : b + cy.N_Y].copy())
            own_y.append(dy.copy())
            p_gauge = aux[cy.AUX.p] - S.sp[em.SYS.p_cc]
            fr.components_kernel(th, p_gauge, omega, S.fparams, S.fco, out)
            loop_f.append(S.crec[k, CREC.fr0 : CREC.fr0 + len(out)].copy())
            own_f.append(out.copy())
    # each derivative and torque against its own largest magnitude over the cycle and cylinders
    for loop, own in ((loop_y, own_y), (loop_f, own_f)):
        loop, own = np.array(loop), np.array(own)
        scale = np.maximum(np.abs(own).max(axis=0), 1e-300)
        assert np.max(np.abs(loop - own) / scale) < 1e-9
        assert np.abs(own).max(axis=0).min() >= 0.0 and np.count_nonzero(own) > own.size // 2
