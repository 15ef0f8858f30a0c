"""The PNG renderer of rig states: contact points, normals and force arrows."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ilcframe.wholearm.draw import draw_scene, render_png
from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import statics_problem
from ilcframe.wholearm.mechanics.statics_lp import torque_range_solver
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_render_rig_state_png(tmp_path, rig, asym, asym_held):
    theta, pose = asym_held
    sim = WholeArmRig(rig, asym)
    sim.reset(theta, pose)
    sim.step(0.3, [FingerCommand("velocity", float(theta[0])), FingerCommand("torque", tau_ff=0.2)])
    st = sim.state()
    out = render_png(tmp_path / "sub" / "state.png", sim.scene(), st.contacts, modes=st.modes, title="held")
    data = out.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 5000
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (600, 504)  # 5 x 4.2 in at 120 dpi


def test_draw_scene_contents(rig, asym, asym_held):
    theta, pose = asym_held
    sc = scene_of(rig, asym, theta, pose)
    cs = detect_contacts(sc, 5e-4)
    r = torque_range_solver(rig).solve(statics_problem(rig, asym, cs, theta, pose, 1))
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = draw_scene(fig.add_subplot(), sc, cs, forces=r.f_at_max)
    polys = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(polys) == 1 + 2 + 1  # floor, two links, object
    np.testing.assert_allclose(polys[-1].get_xy()[:-1], sc.object)
    assert sum(isinstance(p, Circle) for p in ax.patches) == 3  # markers
    arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
    assert len(arrows) == int(np.sum(r.f_at_max > 0))
    # each arrow starts at its contact point and points along the normal, force_scale m/N long
    for a, c, f in zip(arrows, cs, r.f_at_max):
        np.testing.assert_allclose(a.xyann, c.point)
        np.testing.assert_allclose(np.asarray(a.xy) - c.point, 0.01 * f * c.normal, atol=1e-12)
