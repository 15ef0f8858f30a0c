"""Plan files: a versioned JSON + npz pair that round-trips exactly and refuses another rig or object."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ilcframe.errors import PlanMismatchError
from ilcframe.wholearm.mechanics.layout import RigConfig
from ilcframe.wholearm.planning.plan_file import PLAN_VERSION, Plan, config_hash, load_plan, save_plan
from ilcframe.wholearm.planning.task import load_group


def test_round_trip_is_exact(plans, tmp_path):
    b = plans["asym_hexagon"]
    jpath, npath = save_plan(b, tmp_path / "p")
    assert jpath.name == "p.json" and npath.name == "p.npz"
    rig, obj = load_group("rig", "two_finger"), load_group("object", "asym_hexagon")
    c = load_plan(tmp_path / "p", rig, obj)
    for f in dataclasses.fields(Plan):
        np.testing.assert_array_equal(getattr(c.plan, f.name), getattr(b.plan, f.name), err_msg=f.name)
    for k, v in b.details.items():
        np.testing.assert_array_equal(c.details[k], v)
    assert c.info["subgoals"] == json.loads(json.dumps(b.info["subgoals"]))
    assert c.info["rig_hash"] == config_hash(rig, RigConfig)
    assert list(c.plan.mode_names()[:1]) == ["quasi-static"]


def test_hash_ignores_spelling_of_defaults():
    rig = load_group("rig", "two_finger")
    implicit = {k: v for k, v in rig.items() if k not in ("servo", "physics")}  # the schema's defaults
    assert config_hash(rig, RigConfig) == config_hash(implicit, RigConfig)
    assert config_hash(rig, RigConfig) != config_hash({**rig, "tilt_deg": 20.0}, RigConfig)


@pytest.mark.parametrize(
    ("group", "name", "change", "key"),
    [
        ("rig", "two_finger", {"tilt_deg": 20.0}, "tilt_deg"),
        ("object", "asym_hexagon", {"mass_kg": 0.5}, "mass_kg"),
        ("object", "regular_hexagon", {}, "vertices_m"),
    ],
)
def test_another_rig_or_object_is_refused(plans, tmp_path, group, name, change, key):
    save_plan(plans["asym_hexagon"], tmp_path / "p")
    other = {**load_group(group, name), **change}
    kw = {"rig": other} if group == "rig" else {"obj": other}
    with pytest.raises(PlanMismatchError, match=key) as e:
        load_plan(tmp_path / "p", **kw)
    assert f"another {group} configuration" in str(e.value)


def test_corrupt_or_foreign_files_are_refused(plans, tmp_path):
    jpath, npath = save_plan(plans["regular_hexagon"], tmp_path / "p")
    blob = bytearray(npath.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    npath.write_bytes(bytes(blob))
    with pytest.raises(PlanMismatchError, match="corrupt"):
        load_plan(jpath)
    meta = json.loads(jpath.read_text())
    meta["version"] = PLAN_VERSION + 1
    jpath.write_text(json.dumps(meta))
    with pytest.raises(PlanMismatchError, match="version"):
        load_plan(jpath)
    with pytest.raises(FileNotFoundError, match=r"ilcframe\.plan"):
        load_plan(tmp_path / "missing")
