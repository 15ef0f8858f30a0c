"""The whole-arm rig in Pymunk: palm, two motorised fingers, a polygon object, frictionless contacts (SPEC §1).

The plant the learning campaign runs trials on and the planner checks its plans against. Layouts come from
``conf/rig/*.yaml`` and ``conf/object/*.yaml`` (:mod:`ilcframe.wholearm.mechanics.layout`); the rig may be given a
layout that differs from the planner's (mass, centre of mass, tilt, joint friction, torque constant).

Stepping: ``rig.step(dt, commands)`` holds the commands for ``dt`` and runs ``dt / physics.dt_s`` Pymunk steps;
before each one every finger's driver computes its torque from the current joint state (SPEC eq. 6 in velocity
mode, the feedforward in torque mode; :mod:`ilcframe.wholearm.sim.motor`) and it is applied as a body torque, so
the torque limit and torque mode are exact (no Pymunk motor constraint, whose impulse limit is per step and whose
target is a rate). Gravity acts on the object through Pymunk; the links' gravity torque and the joint friction are
applied with the motor torque (each finger is a pinned rotor, see :mod:`ilcframe.wholearm.sim.space`). A joint that
passes one of its stops is put back on it and loses its outward speed (an inelastic stop; it overshoots by at most
one physics step). The control modes can change between any two steps.

State: ``rig.state()`` -> :class:`RigState` (joint angles/rates, object pose and twist, the torques applied in the
last physics step, the contacts with their forces); ``rig.scene()`` -> the world polygons for the camera and the
renderer. ``rig.snapshot()`` / ``rig.restore(snap)`` save and restore the full state, including Pymunk's contact
cache (accumulated impulses used for warm starting) and the held commands, by pickling the space: a restored rig
continues bit-identically to the original. Stepping is deterministic: the same start and commands give the same
state, bit for bit.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymunk._chipmunk import lib as cp

from ilcframe.errors import ConfigError, JointLimitError
from ilcframe.wholearm.mechanics.layout import FingerLayout, ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ControlMode
from ilcframe.wholearm.mechanics.scene import Scene, check_start, scene_of
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.space import (
    PIN_MASS_KG,
    RigContact,
    SpaceHandles,
    body_names,
    build_space,
    object_pose_twist,
    read_contacts,
)


@dataclass(frozen=True)
class RigState:
    """Rig state at time ``t`` (s). theta, thetadot (2,) left/right joints; pose (3,) = (x, y, theta) of the
    object frame; twist (3,) its time derivative; tau_command (2,) the drivers' commands before saturation and
    tau_motor (2,) the delivered motor torques in the last physics step; modes the fingers' control modes."""

    t: float
    theta: np.ndarray
    thetadot: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    tau_command: np.ndarray
    tau_motor: np.ndarray
    modes: tuple[ControlMode, ControlMode]
    contacts: tuple[RigContact, ...]


_ZERO2 = (0.0, 0.0)


@dataclass(frozen=True)
class _FingerConsts:
    """Per-finger floats for the physics loop. The link's gravity torque r x (m g), r = R(theta) com, is
    mgy (cx cos - cy sin) + mgx (cx sin + cy cos) with mgy = m g_y and mgx = -m g_x."""

    k_scale: float
    viscous: float
    coulomb: float
    cx: float
    cy: float
    mgx: float
    mgy: float
    anti_gravity: tuple[float, float]
    lo: float | None
    hi: float | None

    @staticmethod
    def of(f: FingerLayout, gravity: np.ndarray) -> _FingerConsts:
        return _FingerConsts(
            k_scale=f.torque_constant_scale,
            viscous=f.viscous,
            coulomb=f.coulomb,
            cx=float(f.com[0]),
            cy=float(f.com[1]),
            mgx=-f.mass * float(gravity[0]),
            mgy=f.mass * float(gravity[1]),
            anti_gravity=(-PIN_MASS_KG * float(gravity[0]), -PIN_MASS_KG * float(gravity[1])),
            lo=None if f.limits is None else float(f.limits[0]),
            hi=None if f.limits is None else float(f.limits[1]),
        )


@dataclass(frozen=True)
class RigSnapshot:
    """An exact, immutable copy of a rig's state (pickled Pymunk space + the drivers' state)."""

    blob: bytes
    steps: int
    #: digest of the rig and object layouts it was taken with; restore() refuses another rig's snapshot
    layout_digest: str = ""


class WholeArmRig:
    """Pymunk whole-arm rig. Build it, ``reset(theta, pose)``, then ``step(dt, commands)`` and ``state()``."""

    def __init__(self, rig: RigLayout, obj: ObjectLayout):
        self.layout = rig
        self.object = obj
        self.h: SpaceHandles | None = None
        self._names = body_names(rig)
        self._joints = [(float(f.joint[0]), float(f.joint[1])) for f in rig.fingers]
        self._finger_consts = [_FingerConsts.of(f, rig.gravity) for f in rig.fingers]
        self._commands: list[FingerCommand] = [FingerCommand(), FingerCommand()]
        self._cmd_age = 0.0  # time since the held commands were given (s)
        self._steps = 0
        self._tau_cmd = [0.0, 0.0]
        self._tau_motor = [0.0, 0.0]
        # contacts of the last step carried by a snapshot: a restored space only lists its arbiters on the
        # bodies after its next step, so state() reports these until then
        self._restored_contacts: tuple[RigContact, ...] | None = None
        self._digest = hashlib.sha256(pickle.dumps((rig, obj))).hexdigest()[:16]

    # ------------------------------------------------------------------------------------------------ set-up
    def reset(
        self,
        theta: Sequence[float],
        pose: Sequence[float],
        thetadot: Sequence[float] = (0.0, 0.0),
        twist: Sequence[float] = (0.0, 0.0, 0.0),
        commands: Sequence[FingerCommand] | None = None,
    ) -> None:
        """Start a fresh space at joint angles ``theta`` (2,) and object pose ``pose`` (3,), time 0.

        Raises :class:`JointLimitError` for an angle outside a finger's stops and :class:`GeometryError` if the
        object overlaps a finger or the environment (more than the contact tolerance) or the links overlap.
        Without ``commands`` both fingers hold their angle in velocity mode.
        """
        theta = np.asarray(theta, dtype=float)
        pose = np.asarray(pose, dtype=float)
        for f in self.layout.fingers:
            if f.limits is not None and not f.limits[0] <= theta[f.index] <= f.limits[1]:
                raise JointLimitError(
                    f"finger {f.name}: start angle {np.rad2deg(theta[f.index]):.2f} deg is outside its stops "
                    f"{np.rad2deg(f.limits).round(2).tolist()} deg (rig.{f.name}.limits_deg)"
                )
        check_start(
            scene_of(self.layout, self.object, theta, pose), self.object.name, self.layout.mechanics.contact_tol_m
        )
        self.h = build_space(
            self.layout, self.object, theta, pose, np.asarray(thetadot, float), np.asarray(twist, float)
        )
        self._steps = 0
        self._tau_cmd = [0.0, 0.0]
        self._tau_motor = [0.0, 0.0]
        self._restored_contacts = None
        if commands is None:
            v = ControlMode.VELOCITY
            commands = [FingerCommand(v, float(theta[0])), FingerCommand(v, float(theta[1]))]
        self.set_commands(commands)

    def set_commands(self, commands: Sequence[FingerCommand]) -> None:
        """Give both drivers new commands (left, right); they are held until the next call."""
        if len(commands) != 2 or not all(isinstance(c, FingerCommand) for c in commands):
            raise ValueError("commands must be two FingerCommand objects (left, right)")
        self._commands = list(commands)
        self._cmd_age = 0.0

    @property
    def commands(self) -> tuple[FingerCommand, FingerCommand]:
        """The held commands (left, right)."""
        return (self._commands[0], self._commands[1])

    @property
    def dt(self) -> float:
        """The physics step (s)."""
        return self.layout.physics.dt_s

    @property
    def time(self) -> float:
        return self._steps * self.dt

    # ------------------------------------------------------------------------------------------------ stepping
    def n_substeps(self, dt: float) -> int:
        """Number of physics steps in ``dt``; ``dt`` must be a positive multiple of the physics step."""
        n = round(dt / self.dt)
        if n < 1 or abs(n * self.dt - dt) > 1e-9 * max(1.0, dt):
            raise ConfigError("rig.physics.dt_s", f"step dt = {dt} s is not a multiple of the physics step {self.dt} s")
        return n

    def step(self, dt: float, commands: Sequence[FingerCommand] | None = None) -> None:
        """Advance ``dt`` seconds; new ``commands`` (left, right) first if given, else the held ones."""
        if self.h is None:
            raise RuntimeError("call reset(theta, pose) before step()")
        if commands is not None:
            self.set_commands(commands)
        n = self.n_substeps(dt)
        self._restored_contacts = None
        h = self.dt
        # The hot loop calls Chipmunk through Pymunk's cffi module directly (the calls Pymunk's property setters
        # and Space.step make, without their Python wrappers) and inlines the formulas of ilcframe.wholearm.sim.motor
        # (same arithmetic: commanded_torque, motor_torque, friction_torque), about 3x faster per physics step.
        space_ptr = self.h.space._space
        kP, kD = self.layout.servo.kP_Nm_per_rad, self.layout.servo.kD_Nms_per_rad
        eps = self.layout.servo.coulomb_smoothing_radps
        lim = self.layout.tau_limit
        loop = []
        for b, joint, f, c in zip(self.h.fingers, self._joints, self._finger_consts, self._commands):
            torque_mode = c.mode is ControlMode.TORQUE
            loop.append((b._body, joint, f, torque_mode, c.theta_d, c.thetadot_d, c.tau_ff))
        tau_cmd, tau_motor = self._tau_cmd, self._tau_motor
        s = self._cmd_age
        for _ in range(n):
            for i, (b, joint, f, torque_mode, th_d, thd_d, ff) in enumerate(loop):
                # the pinned rotor back on its axis, at rest (sim/space.py); gravity's force on it cancelled
                cp.cpBodySetPosition(b, joint)
                cp.cpBodySetVelocity(b, _ZERO2)
                cp.cpBodySetForce(b, f.anti_gravity)
                th, om = cp.cpBodyGetAngle(b), cp.cpBodyGetAngularVelocity(b)
                if f.lo is not None and not f.lo <= th <= f.hi:  # joint stop: inelastic
                    th = f.lo if th < f.lo else f.hi
                    cp.cpBodySetAngle(b, th)
                    if (th == f.lo and om < 0) or (th == f.hi and om > 0):
                        om = 0.0
                        cp.cpBodySetAngularVelocity(b, 0.0)
                u = ff if torque_mode else kP * (th_d + thd_d * s - th) + kD * (thd_d - om) + ff
                tm = f.k_scale * (lim if u > lim else (-lim if u < -lim else u))
                tau_cmd[i], tau_motor[i] = u, tm
                x = om / eps
                fr = -f.viscous * om - f.coulomb * (1.0 if x > 1.0 else (-1.0 if x < -1.0 else x))
                c, sn = math.cos(th), math.sin(th)
                cp.cpBodySetTorque(b, tm + fr + f.mgx * (c * f.cy + sn * f.cx) + f.mgy * (c * f.cx - sn * f.cy))
            cp.cpSpaceStep(space_ptr, h)
            s += h
            self._steps += 1
        self._cmd_age = s

    # ------------------------------------------------------------------------------------------------ readout
    def state(self, with_contacts: bool = True) -> RigState:
        """The current state (after the last step); contact forces are those of the last physics step.

        ``with_contacts=False`` skips reading the contacts (``contacts`` is then empty), about 5x cheaper."""
        if self.h is None:
            raise RuntimeError("call reset(theta, pose) before state()")
        fl, fr = self.h.fingers
        pose, twist = object_pose_twist(self.h.obj, self.object.com)
        return RigState(
            t=self.time,
            theta=np.array([fl.angle, fr.angle]),
            thetadot=np.array([fl.angular_velocity, fr.angular_velocity]),
            pose=pose,
            twist=twist,
            tau_command=np.array(self._tau_cmd),
            tau_motor=np.array(self._tau_motor),
            modes=(self._commands[0].mode, self._commands[1].mode),
            contacts=self._contacts() if with_contacts else (),
        )

    def _contacts(self) -> tuple[RigContact, ...]:
        if self._restored_contacts is not None:
            return self._restored_contacts
        return read_contacts(self.h, self._names, self.dt) if self._steps else ()

    def scene(self) -> Scene:
        """World-frame polygons of the current configuration (object, finger links, palm/environment)."""
        st = self.state(with_contacts=False)
        return scene_of(self.layout, self.object, st.theta, st.pose)

    def joint_error(self) -> np.ndarray:
        """(2,) distance (m) of each finger body's origin from its joint axis: the pivot constraint's drift."""
        return np.array(
            [np.hypot(*(np.asarray(b.position) - f.joint)) for b, f in zip(self.h.fingers, self.layout.fingers)]
        )

    # ------------------------------------------------------------------------------------------ snapshot/restore
    def snapshot(self) -> RigSnapshot:
        """An exact copy of the state: bodies, constraints, Pymunk's contact cache, held commands and timing."""
        extra = (
            self._commands,
            self._cmd_age,
            self._steps,
            list(self._tau_cmd),
            list(self._tau_motor),
            self._contacts(),
        )
        return RigSnapshot(pickle.dumps((self.h, extra), protocol=pickle.HIGHEST_PROTOCOL), self._steps, self._digest)

    def restore(self, snap: RigSnapshot) -> None:
        """Return to the state of ``snap`` (any number of times); it must come from a rig with the same layouts."""
        if snap.layout_digest != self._digest:
            raise ValueError(
                "this snapshot was taken on a rig with other layouts (rig or object config differs); "
                "restore it into a WholeArmRig built from the same RigLayout and ObjectLayout"
            )
        self.h, extra = pickle.loads(snap.blob)
        commands, self._cmd_age, self._steps, tau_cmd, tau_motor, self._restored_contacts = extra
        self._commands = list(commands)
        self._tau_cmd, self._tau_motor = list(tau_cmd), list(tau_motor)
