"""Shared fixtures of the whole-arm ILC tests: synthetic references for the learner, configs for the experiment."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.config.store import compose_group
from ilcframe.wholearm.campaign.reference import Reference


def load_yaml(group: str, name: str) -> dict:
    """The composed config ``<group>/<name>`` (schema defaults under the file's values)."""
    return compose_group(group, name)


def synthetic_reference(
    n: int = 60,
    switch_at: int | None = 30,
    mode: np.ndarray | None = None,
    constant: np.ndarray | None = None,
    lo: np.ndarray | None = None,
    hi: np.ndarray | None = None,
    tau1: np.ndarray | float = 0.5,
    tau2: np.ndarray | float = 0.3,
) -> Reference:
    """A reference on a 0.01 s grid for learner tests: left finger velocity-controlled before ``switch_at``, right
    after; modes, constant-torque mask, range and the two trial torques as given (defaults: quasi-static, range
    [0, 1] N m)."""
    t = np.arange(n) * 0.01
    V = np.zeros(n, dtype=int)
    if switch_at is not None:
        V[switch_at:] = 1
    full = lambda x: np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()  # noqa: E731
    return Reference(
        t=t,
        velocity_finger=V,
        theta_V=np.linspace(1.0, 1.1, n),
        thetadot_V=np.full(n, 0.1 / (n * 0.01)),
        tau_T_first=full(tau1),
        tau_T_second=full(tau2),
        tau_lo=np.zeros(n) if lo is None else lo,
        tau_hi=np.ones(n) if hi is None else hi,
        mode=np.zeros(n, dtype=int) if mode is None else mode,
        constant_torque=np.zeros(n, dtype=bool) if constant is None else constant,
        pose_d=np.zeros((n, 3)),
        theta_plan=np.ones((n, 2)),
        theta0=np.array([1.0, 2.0]),
        pose0=np.zeros(3),
        goal_pose=np.zeros(3),
        source="synthetic",
    )


@pytest.fixture(scope="session")
def make_reference():  # session scope: a plain function, safe under hypothesis
    return synthetic_reference


@pytest.fixture(scope="session")
def conf_yaml():
    return load_yaml


@pytest.fixture(scope="module")
def plan_cache(tmp_path_factory):
    """A plan cache of the test module's own: the module's campaigns plan once and share the plan."""
    return tmp_path_factory.mktemp("plans")

