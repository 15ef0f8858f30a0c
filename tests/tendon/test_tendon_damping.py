"""Why finger/default uses 0.3 x the data note's joint damping (docs/tendon_finger.md, "Joint damping").

The joint damping is given by no source. The paper hand-tuned its MPPI weights on its own model until the tap
"converged"; its MPPI then ends near the target. With the data note's first guess b = (0.005, 0.003, 0.002) no
controller can do that with those weights: the exact optimum of the paper's MPPI cost (solved by iLQG over the
whole 0.42 s, no noise) ends 0.125 rad short on the PIP, beyond the 0.1 rad tolerance. With the default damping it
ends within 0.05 rad (half the tolerance) on every joint. Figures measured 2026-12-13; margins of >= 20 % here.
"""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.tendon.common import TapTask
from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.ilqg import IlqgSettings, ilqg, rollout
from ilcframe.tendon.model import DiscreteFinger, TendonFinger
from ilcframe.tendon.params import DATA_NOTE_DAMPING_NMS_PER_RAD, FingerParams

# SPEC §3, MPPI: Q, Q_T, r = 10, dt = 0.01 s
Q = [1e2, 1e2, 2e2, 0, 1, 10] + [1] * 7
Q_T = [5e2, 4e2, 5.5e2, 1e2, 0, 1e2] + [1] * 7


def optimum_end_error(params: FingerParams) -> np.ndarray:
    """theta(T) - theta_T of the noise-free optimum of the paper's MPPI cost on the finger ``params``."""
    task, dt = TapTask(), 0.01
    cost = QuadraticCost(
        q=np.array(Q, float), q_terminal=np.array(Q_T, float), r=np.full(7, 10.0), target=task.eta, dt=dt
    )
    dyn = DiscreteFinger(TendonFinger(params), dt)
    sol = ilqg(dyn, cost, task.x0, np.zeros((task.n_steps(dt), 7)), IlqgSettings(max_iter=300))
    return rollout(dyn, task.x0, sol.U)[-1, :3] - task.target


@pytest.mark.parametrize(
    ("damping", "pip_bounds", "others_below"),
    [
        (None, (-0.05, 0.05), 0.05),  # default: measured (+0.0045, +0.0217, -0.0106)
        (list(DATA_NOTE_DAMPING_NMS_PER_RAD), (0.1, 0.2), 0.1),  # data note: measured (-0.0085, +0.1252, -0.0783)
    ],
)
def test_the_paper_mppi_weights_reach_the_target_only_with_the_default_damping(damping, pip_bounds, others_below):
    params = FingerParams() if damping is None else FingerParams(damping_nms_per_rad=damping)
    err = optimum_end_error(params)
    assert pip_bounds[0] < err[1] < pip_bounds[1]
    assert abs(err[0]) < others_below and abs(err[2]) < others_below
