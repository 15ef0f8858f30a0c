"""The mismatched plant: the rig and object the trials run on, derived from the planner's model (SPEC §1).

The plan is made for the nominal ``rig`` and ``object`` configs. The "real" rig differs (``mismatch`` section,
:class:`~ilcframe.wholearm.campaign.config.MismatchConfig`):

    m_true        = object_mass_scale * m                     (inertia about the centre of mass scales with it)
    c_true        = c + object_com_offset_m                   (object frame; uniform-density inertia moved to it
                                                               by the parallel-axis rule)
    tilt_true     = tilt + tilt_offset_deg                    (in-plane gravity g cos(tilt_true))
    b_f, c_f      = joint_viscous_Nms[f], joint_coulomb_Nm[f] (replace the rig config's values when given)
    k_f           = torque_constant_scale[f] * k_f            (actual / nominal motor torque constant)
    markers_true  = markers + marker_offset_m                 (drawn there; the estimator keeps the nominal layout)

The velocity finger's servo gains (eq. 6) are the experiment's ``controller`` section, not part of the mismatch:
the plan is made for the rig config as it is.

A changed mass, centre of mass or tilt moves the torque range of eqs. 2-3 and the load on the velocity finger;
friction and torque constant change what a commanded torque delivers; the marker offsets bias the measured pose.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ilcframe.vision.scene import MarkerLayout
from ilcframe.wholearm.campaign.config import ControllerConfig, MismatchConfig
from ilcframe.wholearm.mechanics.geometry import centroid
from ilcframe.wholearm.mechanics.layout import (
    FINGERS,
    ObjectConfig,
    ObjectLayout,
    RigConfig,
    RigLayout,
    object_layout,
    rig_layout,
)


def true_rig_config(rig: RigConfig, m: MismatchConfig, controller: ControllerConfig | None = None) -> RigConfig:
    """The rig config of the real plant (module docstring), with the experiment's servo gains if given."""
    fingers = {}
    for f, name in enumerate(FINGERS):
        fc = getattr(rig, name)
        changes = {"torque_constant_scale": fc.torque_constant_scale * float(m.torque_constant_scale[f])}
        if m.joint_viscous_Nms is not None:
            changes["viscous_Nms"] = float(m.joint_viscous_Nms[f])
        if m.joint_coulomb_Nm is not None:
            changes["coulomb_Nm"] = float(m.joint_coulomb_Nm[f])
        fingers[name] = dataclasses.replace(fc, **changes)
    servo = rig.servo
    if controller is not None:
        gains = {"kP_Nm_per_rad": controller.kP_Nm_per_rad, "kD_Nms_per_rad": controller.kD_Nms_per_rad}
        servo = dataclasses.replace(servo, **{k: float(v) for k, v in gains.items() if v is not None})
    return dataclasses.replace(rig, tilt_deg=rig.tilt_deg + m.tilt_offset_deg, servo=servo, **fingers)


def true_object_config(obj: ObjectConfig, m: MismatchConfig) -> ObjectConfig:
    """The object config of the real plant (module docstring)."""
    com0 = centroid(np.asarray(obj.vertices_m, dtype=float)) if obj.com_m is None else np.asarray(obj.com_m, float)
    com = (com0 + np.asarray(m.object_com_offset_m, dtype=float)).tolist()
    inertia = None if obj.inertia_kgm2 is None else float(obj.inertia_kgm2) * m.object_mass_scale
    return dataclasses.replace(obj, mass_kg=obj.mass_kg * m.object_mass_scale, com_m=com, inertia_kgm2=inertia)


def true_layouts(
    rig: RigConfig, obj: ObjectConfig, m: MismatchConfig, controller: ControllerConfig | None = None
) -> tuple[RigLayout, ObjectLayout]:
    """Validated layouts of the real plant."""
    return rig_layout(true_rig_config(rig, m, controller)), object_layout(true_object_config(obj, m))


def true_markers(nominal: MarkerLayout, m: MismatchConfig) -> MarkerLayout:
    """Where the markers really sit on the object's face (the camera draws these)."""
    pos = nominal.positions_obj + np.asarray(m.marker_offset_m, dtype=float)
    return MarkerLayout(pos, nominal.radius, nominal.face_height)
