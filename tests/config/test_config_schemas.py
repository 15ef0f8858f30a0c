"""Config schemas served to Hydra (ilcframe.config.schema_source): composition type-checks every section,
and a default has one home.

Each area's ``schemas.py`` registers its section dataclasses as ``schema/<area>/<section>``; the YAML files name
them in their defaults lists. The dataclass is the one home of a default: a YAML value equal to its schema's
default is a copy that would drift, and this test refuses it (identity keys ``name``, ``rig``, ``object`` excepted:
a config says what it is and what it refers to).
"""

from __future__ import annotations

import dataclasses

import pytest
import yaml
from _support import CONF
from omegaconf import OmegaConf

from ilcframe.config.store import compose_config
from ilcframe.errors import ConfigError

EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
IDENTITY_KEYS = {"name", "rig", "object"}


def _schemas() -> dict[tuple[str, str], object]:
    from ilcframe.config.schema_source import SCHEMAS, register_all

    register_all()
    return {tuple(path.split("/")[1:]): node for path, node in SCHEMAS.nodes.items()}


def _schema_entries(doc: dict) -> list[tuple[str, str, str]]:
    """(area, schema, package) of every ``/schema/<area>@<package>: <schema>`` entry of a defaults list."""
    out = []
    for entry in doc.get("defaults") or []:
        if isinstance(entry, dict):
            ((key, value),) = entry.items()
            if str(key).startswith("/schema/"):
                area, _, package = str(key).removeprefix("/schema/").partition("@")
                out.append((area, str(value), package))
    return out


def _copies(values: dict, default: dict, path: str, top: bool = True) -> list[str]:
    found = []
    for key, value in values.items():
        if key not in default or (top and key in IDENTITY_KEYS):
            continue
        if isinstance(value, dict) and isinstance(default[key], dict):
            found += _copies(value, default[key], f"{path}.{key}", top=False)
        elif value == default[key] and not isinstance(value, dict):
            found.append(f"{path}.{key}={value!r}")
    return found


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_section_of_every_experiment_is_typed_by_its_schema(name):
    cfg = compose_config("config", [f"experiment={name}"])
    typed = {key for key in cfg if dataclasses.is_dataclass(OmegaConf.get_type(cfg[key]))}
    assert "campaign" in typed
    assert len(typed) >= 3, f"{name}: only {sorted(typed)} typed"


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["experiment=finger", "plant.link_mass=abc"], "plant.link_mass"),
        (["experiment=finger", "campaign.n_trials=many"], "campaign.n_trials"),
        (["experiment=wholearm_asym_hexagon", "rig.left.length_m=long"], "rig.left.length_m"),
        (["experiment=tendon_tap_ilqg", "tendon_finger.tau_s=slow"], "tendon_finger.tau_s"),
        (["experiment=finger", "learner.no_such_key=1"], "learner.no_such_key"),
    ],
)
def test_composition_itself_refuses_a_wrong_type_or_an_unknown_key(overrides, key):
    with pytest.raises(ConfigError) as err:
        compose_config("config", overrides)
    assert key in str(err.value)


def test_no_yaml_file_repeats_a_schema_default():
    schemas = _schemas()
    copies, named = [], 0
    for path in sorted(CONF.rglob("*.yaml")):
        doc = yaml.safe_load(path.read_text()) or {}
        for area, schema, package in _schema_entries(doc):
            named += 1
            default = OmegaConf.to_container(schemas[(area, schema)])
            values = doc if package == "_here_" else doc.get(package) or {}
            copies += [f"{path.relative_to(CONF)}: {c}" for c in _copies(values, default, package)]
    assert named >= 20  # every group and experiment file names its schemas
    assert not copies, "values equal to their schema's default (drop them from the YAML):\n" + "\n".join(copies)


def test_composing_one_experiment_imports_no_other_area():
    import subprocess
    import sys

    code = ("import sys; from ilcframe.config.store import compose_config; "
            "c = compose_config('config', ['experiment=finger']); "
            "print(sorted({m.split('.')[1] for m in sys.modules if m.startswith('ilcframe.')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    areas = {"finger", "hand", "tendon", "wholearm"} & set(eval(out))
    assert areas == {"finger"}, out
