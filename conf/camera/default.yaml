# The emulated camera (ilcframe.vision; SPEC §1: the object pose is measured from three markers by a camera).
# A fixed monochrome 640x480 camera 0.55 m in front of the plate, looking at the workspace (object centre in
# x ∈ [-0.12, 0.12] m, y ∈ [0, 0.2] m, plus the fingers): about 1.3 px per mm on the marker face.
# Units: SI (m, s) unless the key says otherwise (_deg, _px, _dn = 8-bit digital numbers, _level = reflectance 0..1).
resolution: [640, 480]          # width, height, px
frame_rate_hz: 100.0
exposure_s: 0.003               # motion blur integrates the object over this, centred on the capture instant
latency_s: 0.012                # from mid-exposure to the measurement being available to the controller
seed: 7                         # fixed-pattern parts (static background noise); frame noise uses the trial's rng

intrinsics:                     # ground truth of the renderer; the estimator only sees a calibration of it
  fx: 700.0
  fy: 700.0
  cx: 321.3
  cy: 238.6
  distortion: [-0.12, 0.05, 0.0008, -0.0005, 0.0]   # k1, k2, p1, p2, k3 (OpenCV order)

pose:                           # camera relative to the plate; plate frame: x right, y up, z out of the plate
  position_m: [0.0, 0.06, 0.55]
  look_at_m: [0.0, 0.09, 0.0]   # optical axis through this plate point; image up = plate +y
  roll_deg: 0.0

render:
  plate_level: 0.45             # reflectances (times 255 = DN before gain and noise)
  palm_level: 0.62
  object_level: 0.86
  marker_level: 0.07            # dark markers on a light object face
  finger_level: 0.60
  palm_height_m: 0.0            # visible faces above the plate (parallax); fingers are drawn over the object
  finger_height_m: 0.012
  supersample: 4                # sub-pixel rendering around the markers
  body_supersample: 1           # object and finger bodies: anti-aliased fill
  blur_sigma_px: 0.7            # optical blur
  vignetting: 0.20              # relative gain loss at the corners
  gradient: [0.04, -0.03]       # lighting gain slope toward the right / bottom edge
  read_noise_dn: 1.5            # noise variance = read_noise_dn² + shot_noise_gain · signal
  shot_noise_gain: 0.04
  full_frame_noise: false       # true: fresh noise over the whole frame (slower); false: where the scene moved
  motion_blur_step_px: 0.5
  motion_blur_max_samples: 8
  circle_vertices: 32
  edge_step_px: 12.0

calibration:
  source: rendered              # rendered: calibrate from rendered checkerboards; file: read `file`
  file: null                    # a camera file from `python -m ilcframe.vision calibrate`
  n_views: 16
  pattern: [9, 6]               # inner corners (cols, rows)
  square_m: 0.025
  seed: 20240611
  plate_pose_source: reference_view   # reference_view: solvePnP on a board lying on the plate; config: `pose`
  reference_origin_m: [-0.12, 0.0]    # plate x, y of the reference board's origin corner (next key)
  reference_origin_corner: bottom-left  # the board's inner corner nearest this image corner
  reference_x_axis: right             # image directions of the plate's x and y in the reference view
  reference_y_axis: up
  reference_square_m: 0.03            # a big board (0.24 x 0.15 m of corners) pins the plate's tilt
  board_supersample: 8                # rendered boards drawn 8x finer (corners within ~0.08 px)

estimator:
  lost_policy: hold_last        # hold_last | interpolate | raise (MarkerLostError)
  max_residual_m: 0.0008        # RMS rigid-fit residual above which a frame is invalid
  use_roi: true                 # search around the last pose first, then the full frame
  min_contrast_dn: 40.0
  area_tolerance: 0.4
  ring_tolerance: 0.25
  max_candidates: 10
  perspective_correction: false  # true: marker size per position + perspective bias of centres removed (real frames)
  filter:
    kind: none                  # none | constant_velocity (Kalman, white acceleration)
    accel_noise_m_s2: 2.0
    angular_accel_noise_rad_s2: 30.0
    position_noise_m: 0.0001
    orientation_noise_rad: 0.002

log:                            # frames kept for the trial's MCAP (foxglove.CompressedImage)
  decimation: 10                # every 10th frame (10 Hz at 100 fps); 0 = none
  format: jpeg                  # jpeg | png
  jpeg_quality: 85
  frame_id: camera
