"""Shared fixtures of the whole-arm tests: the configured rig and objects, and standard configurations."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.config.store import compose_group
from ilcframe.wholearm.mechanics.geometry import outward_normals, rot, transform
from ilcframe.wholearm.mechanics.grasp import held_configuration, touching_angle
from ilcframe.wholearm.mechanics.layout import ObjectLayout, RigLayout, object_layout, rig_layout


def load_yaml(group: str, name: str) -> dict:
    """The composed config ``<group>/<name>`` (schema defaults under the file's values)."""
    return compose_group(group, name)


@pytest.fixture(scope="session")
def rig() -> RigLayout:
    return rig_layout(load_yaml("rig", "two_finger"))


@pytest.fixture(scope="session")
def asym() -> ObjectLayout:
    return object_layout(load_yaml("object", "asym_hexagon"))


@pytest.fixture(scope="session")
def regular() -> ObjectLayout:
    return object_layout(load_yaml("object", "regular_hexagon"))


@pytest.fixture(scope="session")
def asym_held(rig, asym) -> tuple[np.ndarray, np.ndarray]:
    """Asymmetric hexagon on its rest edge, both fingers touching it: (theta (2,), pose (3,))."""
    return held_configuration(rig, asym)


@pytest.fixture(scope="session")
def yaml_config():
    """load(group, name) -> the dict of conf/<group>/<name>.yaml."""
    return load_yaml


@pytest.fixture(scope="session")
def leaning():
    """The Fig. 2(a)-like configuration builder :func:`leaning_on_left_finger`."""
    return leaning_on_left_finger


def leaning_on_left_finger(
    rig: RigLayout, obj: ObjectLayout, phi: float, edge: int, gap: float = 1e-5
) -> tuple[np.ndarray, np.ndarray]:
    """Object rotated by ``phi`` resting on its lowest vertex on the floor, its ``edge`` flush against the left
    finger's inner face (an edge-edge contact), the right finger rotated in until it touches (Fig. 2(a) situation).
    Returns (theta (2,), pose (3,))."""
    v = obj.vertices @ rot(phi).T
    y = -float(v[:, 1].min())
    n = outward_normals(v)[edge]
    theta_left = float(np.arctan2(-n[0], n[1]))  # the link's inner face normal (sin, -cos) equals -n
    half_width = 0.5 * float(np.ptp(rig.fingers[0].polygon[:, 1]))
    # the edge line lies half a link width (+ gap) from the joint axis
    x = (n @ (rig.fingers[0].joint - v[edge] - np.array([0.0, y])) - half_width - gap) / n[0]
    pose = np.array([x, y, phi])
    theta_right = touching_angle(rig, 1, transform(obj.vertices, pose), np.pi / 2, +1.0, gap)
    return np.array([theta_left, theta_right]), pose
