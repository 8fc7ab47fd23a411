"""Joint torques from the reduced model (snakeplan.mechanics.torques) against the full
unreduced model's KKT solve, and against energy balance."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import snakeplan as sp
from snakeplan.mechanics import joint_torques, kinetic_energy

#: Torques of the two derivations agree to this, relative to the largest torque (N m); both
#: are exact, so the difference is round-off (measured: 1e-15).
TORQUE_TOL = 1e-8
#: Work and the change of kinetic energy over an interval agree to this, relative to the
#: largest |work| (J); the ODE is integrated at rtol 1e-12.
ENERGY_TOL = 1e-8


def _systems():
    custom = sp.load_problem("custom-unequal-snake-x").build_system()
    return [sp.systems.variable_inertia_snakeboard(), sp.systems.snakeboard(), custom]


@pytest.mark.parametrize("system", _systems(), ids=["vis", "snakeboard", "custom"])
def test_reduced_torques_are_the_full_models_kkt_torques(system, rng):
    """At random states (any heading: the reduced torque does not depend on the fiber), the
    torque the reduced base equation gives is the one the full model's constrained (KKT)
    solve needs to follow the same base acceleration."""
    fm, red = system.full_model, system.reduced
    tau_reduced = joint_torques(system)
    worst = 0.0
    for _ in range(25):
        r = rng.uniform(-1.0, 1.0, system.m)
        rd, rdd, p = rng.normal(size=system.m), rng.normal(size=system.m), rng.normal(size=red.n_p)
        q = np.concatenate([rng.normal(size=2), [rng.uniform(-math.pi, math.pi)], r])
        qd = np.concatenate([np.array(fm.initial_fiber_velocity(q, rd, p).full()).ravel(), rd])
        want = np.array(fm.joint_torques(q, qd, rdd)[0].full()).ravel()
        got = np.array(tau_reduced(r, rd, rdd, p)[0].full()).ravel()
        assert np.all(np.isfinite(got)) and np.max(np.abs(want)) > 1e-3
        worst = max(worst, float(np.max(np.abs(got - want)) / np.max(np.abs(want))))
    assert worst <= TORQUE_TOL


@pytest.mark.parametrize("system", _systems(), ids=["vis", "snakeboard", "custom"])
def test_the_work_of_the_joints_is_the_change_of_kinetic_energy(system):
    """Along a gait with momentum, the integral of sum tau_i rdot_i over [0, t] equals
    T(t) - T(0) at every t (the constraint forces do no work)."""
    red = system.reduced
    m = system.m
    t_end = 3.0
    w = 2 * math.pi / 2.0
    amp = np.array([0.5, 0.4, 0.3][:m])

    def base(t):
        phase = np.arange(m) * 0.9
        return amp * np.sin(w * t + phase), amp * w * np.cos(w * t + phase), -amp * w**2 * np.sin(w * t + phase)

    tau_fn, energy = joint_torques(system), kinetic_energy(system)

    def rhs(t, y):
        r, rd, rdd = base(t)
        p = y[:red.n_p]
        pdot = np.array(red.pdot(r, rd, p).full()).ravel()
        tau = np.array(tau_fn(r, rd, rdd, p)[0].full()).ravel()
        return np.concatenate([pdot, [tau @ rd]])

    p0 = np.full(red.n_p, 0.7)
    times = np.linspace(0.0, t_end, 7)
    sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([p0, [0.0]]), t_eval=times, rtol=1e-12, atol=1e-13)
    assert sol.success
    kinetic = np.array([float(energy(*base(t)[:2], sol.y[:red.n_p, i])) for i, t in enumerate(times)])
    work = sol.y[-1]
    scale = max(np.max(np.abs(work)), 1e-6)
    assert np.max(np.abs(work - (kinetic - kinetic[0]))) / scale <= ENERGY_TOL
    assert np.ptp(kinetic) > 1e-3  # (the energy changes: the check is not trivial)


def test_evaluate_reports_torques_power_and_work(vis):
    """evaluate's Motion carries the torques at its samples (the same on the reduced and the
    full model, to the integrators' tolerance), their power and the positive work."""
    gait = sp.gaits.table1("kinodynamic-1")
    reduced = sp.evaluate(vis, gait, cycles=1)
    full = sp.evaluate(vis, gait, cycles=1, full_model=True)
    assert reduced.tau.shape == (reduced.t.size, 2)
    scale = np.max(np.abs(reduced.tau))
    assert np.max(np.abs(full.tau - reduced.tau)) <= 1e-6 * scale
    np.testing.assert_allclose(reduced.power, np.sum(reduced.tau * reduced.rdot, axis=1))
    assert np.all(reduced.positive_work >= 0) and reduced.work == pytest.approx(float(np.sum(reduced.positive_work)))
    # positive work is at least the net work, which is the change of kinetic energy (rest to rest: >= 0 here)
    net = float(np.trapezoid(reduced.power, reduced.t))
    assert reduced.work >= net - 1e-9
    assert reduced.work_per_metre == pytest.approx(reduced.work / math.hypot(reduced.displacement.x,
                                                                             reduced.displacement.y))
