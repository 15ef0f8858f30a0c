"""Chain simulation, computed-torque PID, the GA tuner and SPEC §2 Table 3.

References: the closed-form E of the linear error dynamics under a perfect model (Lyapunov Gramian); energy balance
of the simulated plant; analytic test functions for the GA; the paper's Table 3 values.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ilcframe.errors import ConfigError, DivergenceError
from ilcframe.hand.chain_sim import ChainPlant, simulate
from ilcframe.hand.compare import (
    PAPER_E,
    exact_pid_error,
    oscillations,
    overshoot,
    run_controller,
    table3,
    tune_finger,
)
from ilcframe.hand.config import load_controller
from ilcframe.hand.ga import GAConfig, minimise
from ilcframe.hand.pid import ComputedTorquePID, PIDGains
from ilcframe.hand.planar_chain import ChainParams, PlanarChain
from ilcframe.hand.runs import output_grid
from ilcframe.hand.tuning import pid_error_exact


class _Zero:
    n_aux = 0

    def __init__(self, n, gain=0.0):
        self.n, self.gain = n, gain

    def initial_aux(self):
        return np.zeros(0)

    def __call__(self, t, q, qd, aux):
        return self.gain * qd, aux  # gain > 0 pumps energy in: an unstable "controller"

    def torques(self, t, q, qd, aux):
        return self.gain * qd


def test_simulated_energy_balance():
    # friction b: dE/dt = -b |qd|^2, so E(T) - E(0) = -int b |qd|^2 dt (integrated as the running cost);
    # tolerance 1e-6 of the energy swing at rtol 1e-10
    chain = PlanarChain(ChainParams(lengths=(0.04, 0.04, 0.03), masses=(0.045, 0.025, 0.017)))
    plant = ChainPlant.of(chain, 1e-4)
    t = np.linspace(0, 1.0, 101)
    traj = simulate(
        plant,
        _Zero(3),
        np.full(3, 0.5),
        np.ones(3),
        t,
        running_cost=lambda _t, _q, qd: float(1e-4 * qd @ qd),
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
    )
    energy = chain.energy(traj.q, traj.qd)
    swing = np.ptp(chain.energy(traj.q, np.zeros_like(traj.qd)))
    assert traj.total_cost > 1e-3 * swing  # friction really dissipates
    np.testing.assert_allclose(energy - energy[0], -traj.cost, rtol=0, atol=1e-6 * swing)


def test_divergence_is_an_error():
    chain = PlanarChain(ChainParams(lengths=(0.04, 0.04), masses=(0.04, 0.03), gravity=(0.0, 0.0)))
    with pytest.raises(DivergenceError, match="beyond"):
        simulate(ChainPlant.of(chain), _Zero(2, gain=1.0), np.zeros(2), np.ones(2), np.linspace(0, 5, 11), blowup=1e3)


def test_pid_simulation_matches_closed_form(hand, refs):
    """With plant = model, computed torque makes e''' + KD e'' + KP e' + KI e = 0: the simulated E (BDF, rtol 1e-6)
    equals the Gramian closed form to 1e-4 relative; the closed form itself is checked by direct integration."""
    cfg = load_controller({"name": "pid"})
    for name in ("thumb", "little"):
        g = cfg.gains[name]
        gains = PIDGains(np.array(g.kp), np.array(g.ki), np.array(g.kd))
        exact = pid_error_exact(gains, refs[name].q[0], horizon=20.0)
        run = run_controller(hand, refs, cfg, output_grid(hand), fingers=[name])[name]
        assert run.E == pytest.approx(exact, rel=1e-4)
    # closed form vs integrating the 3-state error ODE of the thumb's first joint (rtol 1e-10): 1e-7 relative
    kp, ki, kd, e0 = 976.0, 779.0, 170.0, 1.3
    a = np.array([[0, 1, 0], [0, 0, 1], [-ki, -kp, -kd]])
    sol = solve_ivp(
        lambda _t, y: np.concatenate([a @ y[:3], [y[1] ** 2]]),
        (0, 20),
        [0, e0, 0, 0],
        method="Radau",
        rtol=1e-10,
        atol=1e-14,
    )
    one = PIDGains(np.array([kp]), np.array([ki]), np.array([kd]))
    assert pid_error_exact(one, np.array([e0])) == pytest.approx(sol.y[3, -1], rel=1e-7)
    assert pid_error_exact(PIDGains(np.ones(1), np.ones(1), np.zeros(1)), np.ones(1)) == np.inf  # unstable
    # repeated poles (the Gramian fallback): e'' + 20 e' + 100 e = 0, e = (1 + 10 t) e^-10t, int e^2 = 1/8
    crit = PIDGains(np.array([100.0]), np.array([0.0]), np.array([20.0]))
    assert pid_error_exact(crit, np.ones(1)) == pytest.approx(0.125, rel=1e-9)


def test_table3_within_20_percent(hand, refs):
    """E per finger with the printed GA gains within 20 % of Table 3 (measured 0.99 .. 1.15)."""
    rows = table3(hand, refs, load_controller({}), output_grid(hand))
    assert [r.finger for r in rows] == list(PAPER_E)
    for r in rows:
        assert 0.8 <= r.ratio <= 1.2, r
        assert r.E_sim == pytest.approx(r.E_exact, rel=1e-4)
    # same geometry and gains: the masses cancel (Table 3), exactly in the closed form; the two simulations (BDF,
    # adaptive steps that differ with the masses) agree to the 1e-4 that each keeps to the closed form (this VM's
    # CPU gave 1.6e-5 between them on 2026-12-21; another CI machine gave less than 1e-5)
    exact = {r.finger: r.E_exact for r in rows}
    assert exact["ring"] == pytest.approx(exact["index"], rel=1e-12)
    by = {r.finger: r.E_sim for r in rows}
    assert by["ring"] == pytest.approx(by["index"], rel=1e-4)


def test_pid_overshoots_and_oscillates_like_the_paper(hand, refs):
    # SPEC §2: GA-PID overshoots on the thumb, overshoots and oscillates on the index
    runs = run_controller(hand, refs, load_controller({"name": "pid"}), output_grid(hand), fingers=["thumb", "index"])
    assert overshoot(runs["thumb"].error).max() > 0.05
    assert overshoot(runs["index"].error).max() > 0.3 and oscillations(runs["index"].error).max() >= 3


def test_integral_clamp_limits_the_integral(hand, refs):
    f = hand.fingers["thumb"]
    g = load_controller({}).gains["thumb"]
    law = ComputedTorquePID(
        f.chain(), PIDGains(np.array(g.kp), np.array(g.ki), np.array(g.kd)), refs["thumb"].signal(), integral_limit=0.05
    )
    traj = simulate(ChainPlant.of(f.chain()), law, np.zeros(2), np.zeros(2), np.linspace(0, 2, 201))
    assert np.abs(traj.aux).max() <= 0.05 + 1e-4  # the switch happens inside a solver step: rtol-level excess
    free = ComputedTorquePID(f.chain(), law.gains, refs["thumb"].signal())
    assert (
        np.abs(simulate(ChainPlant.of(f.chain()), free, np.zeros(2), np.zeros(2), np.linspace(0, 2, 201)).aux).max()
        > 0.1
    )


def test_overshoot_and_oscillation_definitions():
    t = np.linspace(0, 10, 10001)
    e = (np.exp(-t) * np.cos(3 * t))[:, None] * np.array([1.0, -2.0])  # damped oscillation, both signs
    # first extremum past zero: tan 3t = -1/3, value e^-t* cos(atan(1/3)) relative to e(0); grid error ~1e-6
    t_star = (np.pi - np.arctan(1 / 3)) / 3
    np.testing.assert_allclose(overshoot(e), np.exp(-t_star) * np.cos(np.arctan(1 / 3)), rtol=1e-5)
    assert np.all(oscillations(e) == oscillations(e)[0]) and oscillations(e)[0] >= 3
    assert overshoot(np.exp(-t)[:, None]).item() == 0.0


def test_gains_validation():
    with pytest.raises(ConfigError, match=r"controller\.ki"):
        PIDGains(np.ones(2), np.ones(3), np.ones(2))
    with pytest.raises(ConfigError, match=r"controller\.name"):
        load_controller({"name": "mpc"})


def _sphere(x):
    return float(np.sum((x - np.array([0.3, -0.2, 0.7])) ** 2))


def test_ga_finds_minimum_and_is_seeded():
    lo, hi = -np.ones(3), np.ones(3)
    cfg = GAConfig(population=30, generations=60, seed=3)
    a = minimise(_sphere, lo, hi, cfg)
    b = minimise(_sphere, lo, hi, cfg)
    np.testing.assert_array_equal(a.best, b.best)  # same seed, same result
    assert a.best_fitness < 1e-4  # tolerance: 1e-2 in each coordinate
    assert a.n_evaluations == 30 + 60 * 28
    c = minimise(_sphere, lo, hi, replace(cfg, seed=4))
    assert not np.array_equal(a.best, c.best)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_ga_elitism_keeps_the_best_and_the_box(seed):
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 5.0])
    res = minimise(
        lambda x: float(np.sin(5 * x[0]) + (x[1] - 2) ** 2), lo, hi, GAConfig(population=10, generations=8, seed=seed)
    )
    assert np.all(np.diff(res.history_best) <= 0)
    assert np.all(res.population >= lo) and np.all(res.population <= hi)


def test_ga_tuning_beats_table3_under_the_exact_objective(refs):
    # the GA minimises E; with plant = model its objective is the closed form. Paper's thumb gains: E = 0.356.
    res = tune_finger(exact_pid_error(refs["thumb"], 20.0), 2, GAConfig(population=16, generations=12, seed=0), "thumb")
    assert res.E < 0.356
    assert res.E == pytest.approx(pid_error_exact(res.gains, refs["thumb"].q[0]), rel=1e-12)
