"""The per-trial push metrics (docs/wholearm_roll.md): the dynamic push's constant and its lead's, read off the
torque finger's feedforward at the first constant-torque window that holds a dynamic part."""

from __future__ import annotations

import numpy as np
from _support import dynamic_window

from ilcframe.wholearm.campaign.record import push_constants


def test_push_and_lead_constants_are_read_from_their_window(make_reference):
    n = 60
    mode, const = dynamic_window(n, slice(30, 40), slice(20, 40))
    ref = make_reference(n=n, switch_at=None, mode=mode, constant=const)
    tau = np.linspace(0.0, 0.59, n)
    tau[20:30], tau[30:40] = 0.21, 0.34  # a split window: lead and push learned apart
    assert push_constants(ref.mode, ref.constant_torque, tau) == {"push_torque_Nm": 0.34, "push_lead_torque_Nm": 0.21}


def test_a_push_without_lead_and_a_plan_without_push(make_reference):
    n = 40
    mode, const = dynamic_window(n, slice(10, 20), slice(10, 20))
    tau = np.full(n, 0.3)
    assert push_constants(mode, const, tau) == {"push_torque_Nm": 0.3}
    assert push_constants(np.zeros(n, dtype=int), np.zeros(n, dtype=bool), tau) == {}
