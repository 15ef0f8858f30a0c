"""Rig and object configs: Hydra composition, SPEC §1 values, and the errors bad configs and starts produce."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from _support import compose_config
from omegaconf import OmegaConf

from ilcframe.errors import ConfigError, GeometryError, JointLimitError
from ilcframe.wholearm.mechanics.layout import object_layout, rig_layout
from ilcframe.wholearm.sim.rig import WholeArmRig

# plain dicts (not struct-mode DictConfigs) so a test can add unknown keys
_CONFIGS = {
    "rig": OmegaConf.to_container(compose_config(["experiment=finger", "+rig=two_finger"])["rig"]),
    "object": OmegaConf.to_container(compose_config(["experiment=finger", "+object=asym_hexagon"])["object"]),
}


def test_hydra_composes_rig_and_object_groups():
    for obj_name in ("asym_hexagon", "regular_hexagon"):
        cfg = compose_config(["experiment=finger", "+rig=two_finger", f"+object={obj_name}"])
        rig, obj = rig_layout(cfg.rig), object_layout(cfg.object)
        assert obj.name == obj_name
        assert rig.name == "two_finger"


def test_spec_values(rig, asym, regular):
    # SPEC §1 "Rig": fingers 0.15 m, joints 0.20 m apart, tau_limit 7 N m, 0.353 kg, gravity -g cos(15 deg)
    assert [f.length for f in rig.fingers] == [0.15, 0.15]
    assert np.linalg.norm(rig.fingers[1].joint - rig.fingers[0].joint) == pytest.approx(0.20)
    assert rig.tau_limit == 7.0
    np.testing.assert_allclose(rig.gravity, [0.0, -9.81 * np.cos(np.deg2rad(15.0))])
    assert asym.mass == regular.mass == 0.353
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(np.vstack([regular.vertices, regular.vertices[:1]]), axis=0), axis=1), 0.05, rtol=1e-9
    )
    assert rig.fingers[0].inertia_joint == 5e-3
    assert rig.fingers[0].inertia_com == pytest.approx(5e-3 - 0.08 * 0.075**2)
    assert len(asym.markers) == 3


def test_configured_centre_of_mass_shifts_inertia(yaml_config):
    cfg = yaml_config("object", "asym_hexagon")
    base = object_layout(cfg)
    cfg["com_m"] = [0.01, 0.0]
    shifted = object_layout(cfg)
    d = shifted.com - base.com
    assert shifted.inertia_com == pytest.approx(base.inertia_com + 0.353 * float(d @ d), rel=1e-12)


def _bad(group: str, path: list, value):
    cfg = copy.deepcopy(_CONFIGS[group])
    node = cfg
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return cfg


@pytest.mark.parametrize(
    "path, value, key",
    [
        (["left", "mass_kg"], -1.0, "rig.left.mass_kg"),
        (["right", "limits_deg"], [90, 10], "rig.right.limits_deg"),
        (["servo", "kP_Nm_per_rad"], -5.0, "rig.servo.kP_Nm_per_rad"),
        (["mechanics", "lp_backend"], "gurobi", "rig.mechanics.lp_backend"),
        (["physics", "dt_s"], 0.0, "rig.physics.dt_s"),
        (["tilt_deg"], 95.0, "rig.tilt_deg"),
        (["left", "inertia_kgm2"], 1e-4, "rig.left.inertia_kgm2"),
        (["left", "massx"], 1.0, "rig.left.massx"),
        (["left", "joint_m"], [0.3, 0.0], "rig.left.joint_m"),
    ],
)
def test_bad_rig_config_names_key(path, value, key):
    with pytest.raises(ConfigError) as e:
        rig_layout(_bad("rig", path, value))
    assert f"'{key}'" in str(e.value)


def test_bad_geometry_names_body_and_vertex():
    cfg = _bad(
        "rig", ["environment", "floor"], [[-0.09, -0.02], [0.09, -0.02], [0.0, -0.01], [0.09, 0.0], [-0.09, 0.0]]
    )
    with pytest.raises(GeometryError, match=r"'environment floor'.*not convex at vertex 2"):
        rig_layout(cfg)
    cfg = _bad("object", ["vertices_m"], [[0, 0], [0.05, 0.0], [0.0, 0.05], [0.05, 0.05]])
    with pytest.raises(GeometryError, match=r"'object asym_hexagon'.*self-intersecting"):
        object_layout(cfg)
    with pytest.raises(GeometryError, match="marker 1"):
        object_layout(_bad("object", ["markers_m"], [[0.0, 0.0], [0.2, 0.0]]))
    with pytest.raises(GeometryError, match="centre of mass"):
        object_layout(_bad("object", ["com_m"], [0.2, 0.0]))
    with pytest.raises(ConfigError, match=r"object\.rest_edge"):
        object_layout(_bad("object", ["rest_edge"], 6))
    with pytest.raises(ConfigError, match="named like a finger"):
        rig_layout(_bad("rig", ["environment", "left"], [[0, -1], [1, -1], [1, 0]]))


def test_custom_convex_polygons_via_config():
    cfg = _bad("rig", ["left", "polygon_m"], [[0.0, -0.01], [0.15, -0.005], [0.15, 0.005], [0.0, 0.01]])
    cfg["environment"]["wall"] = [[0.12, 0.0], [0.14, 0.0], [0.14, 0.2], [0.12, 0.2]]
    rig = rig_layout(cfg)
    assert rig.fingers[0].polygon.shape == (4, 2)
    assert [n for n, _ in rig.environment] == ["floor", "wall"]
    tri = _bad("object", ["vertices_m"], [[0.0, 0.0], [0.06, 0.0], [0.03, 0.05]])
    tri["markers_m"], tri["rest_edge"] = [[0.03, 0.015]], 0
    obj = object_layout(tri)
    assert len(obj.vertices) == 3 and len(obj.markers) == 1


def test_start_overlap_refused_with_body_and_vertex(rig, asym, asym_held):
    theta, pose = asym_held
    sim = WholeArmRig(rig, asym)
    with pytest.raises(GeometryError, match=r"'object asym_hexagon' overlaps 'finger left' by .*vertex \d"):
        sim.reset(theta - [0.05, 0.0], pose)
    with pytest.raises(GeometryError, match=r"overlaps 'environment floor'"):
        sim.reset(theta, pose - [0.0, 0.005, 0.0])
    with pytest.raises(GeometryError, match=r"'finger left' overlaps 'finger right'"):
        sim.reset([np.deg2rad(30), np.deg2rad(150)], pose + np.array([0.0, 0.2, 0.0]))
    with pytest.raises(JointLimitError, match="finger right"):
        sim.reset([theta[0], np.deg2rad(179)], pose)
    sim.reset(theta, pose)  # the touching start itself is accepted
