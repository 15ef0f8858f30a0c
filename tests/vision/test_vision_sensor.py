"""The in-loop Camera: frame timing and latency, accuracy on a moving object, lost-marker policies, filter,
logged frames, determinism."""

import dataclasses

import cv2
import numpy as np
import pytest

from ilcframe.errors import GeometryError, MarkerLostError
from ilcframe.vision.config import camera_config, marker_config
from ilcframe.vision.scene import MarkerLayout, SceneGeometry, link_polygon, rig_scene
from ilcframe.vision.sensor import Camera
from ilcframe.vision.sim_calibration import calibrated_camera

CFG = camera_config()
LAYOUT = MarkerLayout.from_config(marker_config())
DT = 0.001  # the simulation step


def _camera(**changes):
    est = dataclasses.replace(CFG.estimator, **changes.pop("estimator", {}))
    cfg = dataclasses.replace(CFG, estimator=est, **changes)
    return Camera(cfg, LAYOUT, calibrated_camera(CFG))


def _truth(t):
    """A smooth trajectory and its time derivative: (3,), (3,)."""
    pose = np.array([0.05 * np.sin(3 * t), 0.1 + 0.03 * t, 2.8 + 2.5 * t])  # theta crosses +pi
    twist = np.array([0.15 * np.cos(3 * t), 0.03, 2.5])
    return pose, twist


def _line(t):
    """Constant velocity: (3,), (3,)."""
    twist = np.array([0.1, 0.05, 1.0])
    return np.array([-0.02, 0.08, 0.5]) + t * twist, twist


def _run(cam, duration, rng_seed=0, occlude=None, truth=_truth):
    cam.reset(np.random.default_rng(rng_seed))
    out = []
    for t in np.arange(0.0, duration + 1e-9, DT):
        pose, twist = truth(t)
        scene = rig_scene(pose, LAYOUT, finger_angles=(np.deg2rad(170), np.deg2rad(10)), twist=twist)
        if occlude is not None and occlude[0] <= t < occlude[1]:
            c = scene.marker_centres()[0]
            scene = SceneGeometry(
                scene.object_vertices_obj,
                pose,
                LAYOUT,
                twist,
                [link_polygon(c - np.array([0.05, 0.0]), 0.0, 0.1, 0.02)],
                scene.palm,
            )
        out.append((t, cam(t, scene)))
    return out


def test_frames_are_taken_at_the_frame_rate_and_delivered_after_the_latency():
    cam = _camera()
    out = _run(cam, 0.2)
    rec = cam.measurements
    assert len(rec) == 21  # t = 0, 0.01, ..., 0.2 s at 100 Hz
    np.testing.assert_allclose([r.t_capture for r in rec], np.arange(21) * 0.01, atol=1e-12)
    np.testing.assert_allclose([r.t_available - r.t_capture for r in rec], CFG.latency_s, atol=1e-12)
    for t, m in out:
        due = [r for r in rec if r.t_available <= t + 1e-12]
        if not due:
            assert m is None  # nothing before the first frame's latency has passed
        else:
            assert m.frame_index == due[-1].frame_index  # the newest available one


def test_measured_poses_follow_the_moving_object():
    # the object moves at up to 0.15 m/s and 2.5 rad/s; each frame's pose is the mid-exposure pose within 0.5 mm
    # and 0.3 deg (the pose targets, docs/vision.md), theta continuous through +pi
    cam = _camera()
    _run(cam, 0.3)
    s = cam.series()
    assert s.valid.all()
    truth = np.array([_truth(t)[0] for t in s.t_capture])
    assert np.abs(s.pose[:, :2] - truth[:, :2]).max() < 0.5e-3
    assert np.rad2deg(np.abs(s.pose[:, 2] - truth[:, 2])).max() < 0.3
    assert s.pose[-1, 2] > np.pi  # unwrapped
    # on the simulation grid: capture-aligned interpolation tracks the truth; available-aligned lags by latency
    grid = np.arange(0.05, 0.25, DT)
    truth_grid = np.array([_truth(t)[0] for t in grid])
    assert np.abs(s.on_grid(grid, "capture")[:, :2] - truth_grid[:, :2]).max() < 0.6e-3
    lagged = s.on_grid(grid, "available")
    held = np.array([_truth(np.floor((t - CFG.latency_s) / 0.01 + 1e-9) * 0.01)[0] for t in grid])
    assert np.abs(lagged[:, :2] - held[:, :2]).max() < 0.5e-3


def test_same_trial_seed_gives_identical_measurements():
    a, b, c = _camera(), _camera(), _camera()
    _run(a, 0.1, rng_seed=5)
    _run(b, 0.1, rng_seed=5)
    _run(c, 0.1, rng_seed=6)
    np.testing.assert_array_equal(a.series().raw_pose, b.series().raw_pose)
    assert not np.array_equal(a.series().raw_pose, c.series().raw_pose)
    d = np.abs(a.series().raw_pose - c.series().raw_pose)
    assert d[:, :2].max() < 5e-5 and d[:, 2].max() < 1e-3  # only the noise differs: 50 um, 0.06 deg


@pytest.mark.parametrize("policy", ["hold_last", "interpolate"])
def test_lost_frames_are_flagged_and_filled_by_the_policy(policy):
    cam = _camera(estimator={"lost_policy": policy})
    _run(cam, 0.2, occlude=(0.075, 0.125))
    s = cam.series()
    lost = ~s.valid
    np.testing.assert_array_equal(np.flatnonzero(lost), [8, 9, 10, 11, 12])  # frames at 0.08 .. 0.12 s
    assert np.all(np.isnan(s.raw_pose[lost]))
    online = np.array([m.pose for m in cam.measurements])
    np.testing.assert_array_equal(online[lost], online[[7] * 5])  # online: the last valid pose, held
    if policy == "hold_last":
        np.testing.assert_array_equal(s.pose[lost], s.pose[[7] * 5])
    else:  # linear between frames 7 and 13
        w = (np.arange(8, 13) - 7) / 6
        np.testing.assert_allclose(s.pose[lost], (1 - w)[:, None] * s.pose[7] + w[:, None] * s.pose[13])


def test_raise_policy_raises_when_the_lost_frame_is_delivered():
    cam = _camera(estimator={"lost_policy": "raise"})
    with pytest.raises(MarkerLostError, match=r"camera frame 8 at t = 0\.0800 s") as info:
        _run(cam, 0.2, occlude=(0.075, 0.125))
    assert "lost_policy" in str(info.value)
    assert cam.measurements[-1].t_capture >= 0.08 + CFG.latency_s - 0.01  # not before it was available


def test_kalman_filter_smooths_the_measured_track():
    # on a constant-velocity track (true second differences zero) with 3x the default noise, a filter tuned for
    # it (small acceleration noise) cuts the frame-to-frame jitter (RMS second difference) below 40 %; off by default
    noisy = dataclasses.replace(CFG.render, read_noise_dn=4.5, shot_noise_gain=0.36)
    kf = dataclasses.replace(
        CFG.estimator.filter,
        kind="constant_velocity",
        accel_noise_m_s2=1e-3,
        angular_accel_noise_rad_s2=0.1,
        position_noise_m=2e-5,
    )
    assert CFG.estimator.filter.kind == "none"
    cam = _camera(render=noisy, estimator={"filter": kf})
    _run(cam, 0.4, truth=_line)
    rec = cam.measurements
    raw = np.array([r.raw_pose for r in rec])
    filt = np.array([r.pose for r in rec])
    jitter = lambda p: np.sqrt(np.mean(np.diff(p[10:, :2], 2, axis=0) ** 2))  # noqa: E731
    assert jitter(filt) < 0.4 * jitter(raw)


def test_a_scene_with_another_marker_layout_is_refused():
    cam = _camera()
    cam.reset(np.random.default_rng(0))
    other = MarkerLayout(LAYOUT.positions_obj, LAYOUT.radius, face_height=0.0)  # thickness differs
    with pytest.raises(GeometryError, match=r"camera\.markers"):
        cam(0.0, rig_scene(np.array([0.0, 0.1, 0.0]), other))


def test_frames_are_logged_at_the_decimation():
    cam = _camera(log=dataclasses.replace(CFG.log, decimation=4, format="png"))
    _run(cam, 0.2)
    assert [f.t for f in cam.frames] == pytest.approx([0.0, 0.04, 0.08, 0.12, 0.16, 0.2])
    img = cv2.imdecode(np.frombuffer(cam.frames[0].data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img.shape == (480, 640) and img.dtype == np.uint8
    assert cam.frames[0].format == "png" and cam.frames[0].frame_id == "camera"
    jpeg = _camera()
    _run(jpeg, 0.1)
    assert len(jpeg.frames) == 2 and jpeg.frames[0].data[:2] == b"\xff\xd8"  # JPEG, every 10th frame
