"""The tendon_tap and tendon_tap_ilc experiments called directly (builder, run_trial, learner.update)."""

from __future__ import annotations

import numpy as np
import pytest
from _support import compose_config
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError

from ilcframe.errors import ConfigError
from ilcframe.experiment import build_experiment
from ilcframe.tendon.ilc import lifted_closed_loop
from ilcframe.tendon.params import DAMPING_NMS_PER_RAD, DATA_NOTE_DAMPING_NMS_PER_RAD
from ilcframe.tendon.results import metrics_frame, paper_claims, results_table, settling_time


def load(name: str, **overrides) -> DictConfig:
    """The run config of experiment ``name`` as the CLI composes it (conf/config.yaml + experiment=name), plus
    ``overrides`` applied after composition (values of any type)."""
    cfg = compose_config([f"experiment={name}"])
    OmegaConf.set_struct(cfg, False)
    for key, value in overrides.items():
        OmegaConf.update(cfg, key, value)
    return cfg


def run(exp, n, seed=0, memory=None, start=1):
    ss = np.random.SeedSequence(seed).spawn(start + n)
    memory = exp.learner.initial() if memory is None else memory
    records = []
    for k in range(start, start + n):
        rec = exp.run_trial(memory, k, np.random.default_rng(ss[k - 1]))
        memory = exp.learner.update(memory, rec, k)
        records.append(rec)
    return records, memory


@pytest.fixture(scope="module")
def ilqg_tap():
    return build_experiment(load("tendon_tap_ilqg"))


def test_tap_ilqg_records_metrics_and_determinism(ilqg_tap):
    recs, memory = run(ilqg_tap, 3)
    assert memory == {} and set(ilqg_tap.metrics) >= {"terminal_error_rad", "rms_joint_error_rad", "control_effort"}
    r = recs[0]
    assert r.status == "ok" and r.t.shape == (43,) and r.signals["theta"].shape == (43, 3)
    assert r.signals["command"].shape == (43, 7) and r.info["units"]["tension"] == "N"
    end = r.signals["theta"][-1] - np.radians([210.0, 45.0, 15.0])
    assert r.metrics["terminal_error_rad"] == pytest.approx(np.linalg.norm(end), rel=1e-12)
    assert r.metrics["terminal_error_dip_rad"] == pytest.approx(end[2], rel=1e-12)
    assert r.metrics["control_effort"] == pytest.approx(np.sum(r.signals["command"][:-1] ** 2) * 0.01, rel=1e-12)
    # 128-trial bench: terminal error 0.012 mean, per-joint std <= 0.007 rad; these three: 0.052, 0.008, 0.012
    assert all(x.metrics["terminal_error_rad"] < 0.1 and x.metrics["success"] == 1.0 for x in recs)
    again, _ = run(ilqg_tap, 3)  # same seeds: bit-identical
    for a, b in zip(recs, again):
        np.testing.assert_array_equal(a.signals["theta"], b.signals["theta"])
    assert not np.array_equal(recs[0].signals["theta"], recs[1].signals["theta"])  # trials differ by their noise


def test_tap_mppi_and_fbsde_on_reduced_settings():
    mppi = build_experiment(load("tendon_tap_mppi", **{"controller.n_samples": 64, "controller.warmup_iterations": 5}))
    (r,), _ = run(mppi, 1)
    assert r.status == "ok" and r.info["mppi_sample_steps"] == 42 * 64 * 20
    assert np.isfinite(list(r.metrics.values())).all()
    pytest.importorskip("torch", reason="the deep FBSDE needs the optional extra 'deep' (torch)")
    fb = build_experiment(load("tendon_tap_fbsde", **{"controller.iterations": 3, "controller.batch_size": 8}))
    (r,), _ = run(fb, 1)
    assert r.status == "ok" and r.t.shape == (22,) and r.info["dt"] == 0.02  # the paper's FBSDE step


def test_a_diverging_plant_gives_a_failed_trial_not_a_crash(ilqg_tap, monkeypatch):
    import ilcframe.tendon.campaign as mod

    def boom(*args, **kwargs):
        raise mod.DivergenceError("tendon finger state became non-finite at step 7 (t = 0.070 s)")

    monkeypatch.setattr(mod, "simulate", boom)
    r = ilqg_tap.run_trial({}, 1, np.random.default_rng(0))
    assert r.status == "failed" and "step 7" in r.info["fault"]


def test_the_sensitivity_case_differs_from_the_paper_mppi_config_only_in_the_damping():
    base, note = load("tendon_tap_mppi"), load("tendon_tap_mppi_data_note")
    assert note.tendon_finger.damping_nms_per_rad == list(DATA_NOTE_DAMPING_NMS_PER_RAD)
    assert base.tendon_finger.damping_nms_per_rad == list(DAMPING_NMS_PER_RAD)
    note.tendon_finger.damping_nms_per_rad = base.tendon_finger.damping_nms_per_rad
    assert note == base


def test_bad_controller_configs_name_the_key():
    with pytest.raises(ConfigError) as e:
        build_experiment(load("tendon_tap_ilqg", **{"controller.name": "pid"}))
    assert e.value.key == "controller.name"
    with pytest.raises(ConfigError) as e:
        build_experiment(load("tendon_tap_ilqg", **{"controller.q": [1.0] * 12}))
    assert e.value.key == "controller.q"
    cfg = load("tendon_tap_mppi")
    with pytest.raises(ConfigAttributeError, match="lambda_"):
        cfg.controller.lambda_ = 3.0  # the composed section is typed by its schema: no unknown key gets in
    plain = OmegaConf.create(OmegaConf.to_container(cfg))  # and a config from elsewhere is checked on build
    plain.controller.lambda_ = 3.0
    with pytest.raises(ConfigError) as e:
        build_experiment(plain)
    assert e.value.key.startswith("controller")


def test_lifted_closed_loop_matches_a_perturbed_simulation():
    """G's column for u_j equals d theta / d u_j of the noise-free closed loop (central differences, du = 1e-4 N).

    The closed loop is stepped without the plant's saturation: the plan has commands at exactly u = 0 whose
    feedback rows are free (not clamped by the box QP), so the saturated plant has a kink at the nominal, and the
    lifted model, like any linearisation, describes the unsaturated side.
    """
    exp = build_experiment(load("tendon_tap_ilc", **{"plant.moment_arm_scale": 1.0}))
    plan, dt, finger = exp.plan, exp.model.dt, exp.model.finger
    A, B = finger.step_jacobians(plan.X[:-1], plan.U, dt)
    G = lifted_closed_loop(A, B, plan.K, 1.0)
    j, i, du = 5, 0, 1e-4

    def theta(delta):
        u_ff = plan.U.copy()
        u_ff[j, i] += delta
        x, out = plan.X[0], []
        for k in range(42):
            x = finger.step(x, u_ff[k] + plan.K[k] @ (x - plan.X[k]), dt)
            out.append(x[:3])
        return np.array(out)

    col = ((theta(du) - theta(-du)) / (2 * du)).reshape(-1)
    np.testing.assert_allclose(G[:, 7 * j + i], col, atol=1e-4 * np.abs(col).max())  # second-order FD error


def test_ilc_halves_the_terminal_error_and_resumes_exactly():
    exp = build_experiment(load("tendon_tap_ilc"))
    recs, memory = run(exp, 6)
    err = [r.metrics["terminal_error_rad"] for r in recs]
    assert err[0] > 0.1  # the 20 % moment-arm mismatch is felt
    assert err[-1] < 0.5 * err[0]
    # a second experiment object continuing from trial 3's memory reproduces trials 4..6 bit for bit
    _, mem3 = run(exp, 3)
    rest, mem6 = run(build_experiment(load("tendon_tap_ilc")), 3, memory=mem3, start=4)
    for a, b in zip(recs[3:], rest):
        np.testing.assert_array_equal(a.signals["theta"], b.signals["theta"])
    np.testing.assert_array_equal(memory["u_ff"], mem6["u_ff"])
    # the learner is pure: no mutation of its inputs
    before = mem3["u_ff"].copy()
    exp.learner.update(mem3, recs[3], 4)
    np.testing.assert_array_equal(mem3["u_ff"], before)


def test_results_table_and_claims_on_synthetic_records(ilqg_tap):
    recs, _ = run(ilqg_tap, 4)
    target = np.radians([210.0, 45.0, 15.0])
    t_settle = settling_time(recs, target, 0.1)
    assert 0 < t_settle < 0.42
    frame = metrics_frame(recs)
    groups = {
        "ilqg": frame,
        "mppi": frame.assign(terminal_error_dip_rad=frame["terminal_error_dip_rad"] * 0.5),
        "fbsde": frame.assign(terminal_error_mcp_rad=0.0, terminal_error_pip_rad=0.0, terminal_error_dip_rad=0.0),
    }
    table = results_table(groups, wall_s={"ilqg": 10.0, "mppi": 20.0, "fbsde": 30.0})
    assert table.loc["ilqg", "speedup_vs_paper"] == pytest.approx(626.1536317)
    assert table.loc["fbsde", "success_rate"] == 1.0
    claims = paper_claims(table, {"ilqg": 0.3, "mppi": 0.1, "fbsde": 0.2}).set_index("claim")["holds"]
    assert claims["FBSDE has the lowest terminal variance"] and claims["MPPI converges fastest"]
    assert claims["iLQG is worst on the DIP joint"]
