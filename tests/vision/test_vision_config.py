"""Camera and marker configs: the shipped YAML equals the defaults, bad values name their key."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ilcframe.errors import ConfigError
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.scene import ASYMMETRIC_HEXAGON, REGULAR_HEXAGON, MarkerLayout

CONF = Path(__file__).resolve().parents[2] / "conf"


def test_shipped_configs_are_the_defaults():
    assert camera_config(CONF / "camera" / "default.yaml") == camera_config()
    assert marker_config(CONF / "markers" / "default.yaml") == marker_config()


def test_default_markers_fit_inside_both_spec_hexagons():
    layout = MarkerLayout.from_config(marker_config())
    layout.check_inside(ASYMMETRIC_HEXAGON)
    layout.check_inside(REGULAR_HEXAGON)
    with pytest.raises(ConfigError, match="from the object's edge"):
        MarkerLayout(layout.positions_obj * 2.5, 0.005).check_inside(ASYMMETRIC_HEXAGON)


@pytest.mark.parametrize(
    ("section", "key"),
    [
        ({"frame_rate_hz": -1.0}, "camera.frame_rate_hz"),
        ({"exposure_s": 0.02}, "camera.exposure_s"),  # longer than a frame at 100 Hz
        ({"estimator": {"lost_policy": "ignore"}}, "camera.estimator.lost_policy"),
        ({"estimator": {"filter": {"kind": "particle"}}}, "camera.estimator.filter.kind"),
        ({"intrinsics": {"distortion": [0.1, 0.2]}}, "camera.intrinsics.distortion"),
        ({"pose": {"position_m": [0.0, 0.0, -0.5]}}, "camera.pose.position_m"),
        ({"calibration": {"pattern": [6, 6]}}, "camera.calibration.pattern"),
        ({"render": {"marker_level": 0.8}}, "camera.render.marker_level"),
        ({"log": {"format": "bmp"}}, "camera.log.format"),
        ({"lens": {}}, "camera.lens"),
        ({"calibration": {"reference_origin_corner": "middle"}}, "camera.calibration.reference_origin_corner"),
        ({"calibration": {"reference_y_axis": "down"}}, "camera.calibration.reference_x_axis"),  # z into the plate
    ],
)
def test_bad_camera_values_name_their_key(section, key):
    with pytest.raises(ConfigError, match=re.escape(f"'{key}'")):
        camera_config(section)


def test_bad_marker_values_name_their_key(tmp_path):
    with pytest.raises(ConfigError, match=r"markers\.positions_obj_m"):
        marker_config({"positions_obj_m": [[0.0, 0.0], [0.01, 0.0]]})
    with pytest.raises(ConfigError, match="overlap"):
        MarkerLayout.from_config(marker_config({"positions_obj_m": [[0, 0], [0.01, 0], [0.0, 0.03]]}))
    with pytest.raises(ConfigError, match="does not exist"):
        marker_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match=r"markers\.polarity"):
        marker_config({"polarity": "white"})
    with pytest.raises(ConfigError, match=r"markers\.polarity"):
        MarkerLayout(MarkerLayout.from_config(marker_config()).positions_obj, polarity="grey")


def test_bright_markers_are_valid_but_markers_need_contrast():
    r = camera_config({"render": {"object_level": 0.5, "marker_level": 0.95, "plate_level": 0.1}}).render
    assert (r.object_level, r.marker_level) == (0.5, 0.95)  # bright on dark is accepted as given
    with pytest.raises(ConfigError, match=r"render\.marker_level.*contrast"):
        camera_config({"render": {"object_level": 0.5, "marker_level": 0.6}})


def test_benchmark_prints_one_json_line_per_noise_level():
    r = subprocess.run(
        [sys.executable, "-m", "ilcframe.bench", "vision", "--n", "6", "--levels", "low,default"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert [x["noise_level"] for x in lines] == ["low", "default"]
    for x in lines:
        assert {"position_rms_mm", "orientation_rms_deg", "render_ms", "estimate_ms"} <= set(x)
        assert x["gross_errors"] == 0
