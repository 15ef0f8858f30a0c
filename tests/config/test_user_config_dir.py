"""A user's config directory on Hydra's search path reaches every command: the campaign's composition, the
planner's named references (a task's ``object:``), the vision command's ``--markers NAME`` and the benchmarks.

The directory is ``tests/user_conf`` (the asymmetric hexagon with one vertex cut off, and a task on it), plus a
marker layout written here.
"""

from __future__ import annotations

import subprocess
import sys

from _support import ROOT

from ilcframe.config.store import compose_config, compose_group, set_user_searchpath
from ilcframe.wholearm.planning.config import TaskConfig
from ilcframe.wholearm.planning.task import setup_task

USER = ROOT / "tests" / "user_conf"
SEARCHPATH = f"hydra.searchpath=[file://{USER}]"


def test_campaign_composition_takes_the_users_object_and_task():
    cfg = compose_config("config", ["object=cut_hexagon", "task=cut_hexagon_tilt", SEARCHPATH])
    assert cfg.object.name == "cut_hexagon" and len(cfg.object.vertices_m) == 5
    assert cfg.object.marker_radius_m == 0.005  # the schema's default under the user's values
    assert cfg.task.object == "cut_hexagon" and cfg.task.goal.tilt_deg == -13.26


def test_a_tasks_named_object_resolves_through_the_same_search_path():
    set_user_searchpath([f"file://{USER}"])
    try:
        task = compose_group("task", "cut_hexagon_tilt")
        task.pop("defaults", None)
        from ilcframe.experiment import typed_section

        setup = setup_task(typed_section(task, TaskConfig, "task"))
        assert setup.obj.name == "cut_hexagon" and len(setup.obj.vertices) == 5
    finally:
        set_user_searchpath([])


def test_the_vision_command_takes_the_search_path(tmp_path):
    (tmp_path / "markers").mkdir()
    (tmp_path / "markers" / "lab_dots.yaml").write_text("radius_m: 0.004\npolarity: bright\n")
    code = (
        "import sys; from ilcframe.config.store import take_searchpath_args; "
        "from ilcframe.vision.config import marker_config; "
        "rest = take_searchpath_args(sys.argv[1:]); m = marker_config('lab_dots'); print(rest, m.radius_m, m.polarity)"
    )
    out = subprocess.run([sys.executable, "-c", code, f"hydra.searchpath=[file://{tmp_path}]", "--frames", "x"],
                         capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['--frames', 'x'] 0.004 bright"
    # the CLI itself: with the search path, --markers lab_dots resolves and the empty frames folder is the error;
    # without it, the layout is unknown and the error names it
    (tmp_path / "cam.yaml").write_text(
        "resolution: [640, 480]\n"
        "intrinsics: {fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0, distortion: [0.0, 0.0, 0.0, 0.0, 0.0]}\n"
        "plate_pose: {rvec: [0.0, 0.0, 0.0], tvec_m: [0.0, 0.0, 0.5]}\n")
    (tmp_path / "frames").mkdir()
    estimate = [sys.executable, "-m", "ilcframe.vision", "estimate", "--camera", str(tmp_path / "cam.yaml"),
                "--markers", "lab_dots", "--frames", str(tmp_path / "frames"), "--out", str(tmp_path / "p.csv")]
    found = subprocess.run([*estimate, f"hydra.searchpath=[file://{tmp_path}]"], capture_output=True, text=True)
    assert found.returncode == 2 and "holds no images" in found.stderr, found.stderr
    missing = subprocess.run(estimate, capture_output=True, text=True)
    assert missing.returncode == 2 and "no config named 'lab_dots'" in missing.stderr, missing.stderr
