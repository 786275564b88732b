# Calibration of a thermal + RGB camera pair, for `emberline perceive BAG --calibration FILE`.
# Copy it and put your own numbers in. JSON with the same fields works too (any other suffix).
# These values are the simulator's (FLIR Boson 640, 50 deg lens, at 120 m; RGB 1280x720).

# Thermal ground sample distance, metres per pixel, at the altitude you flew (nadir).
# Leave it out to have it follow each frame's altitude from the lens below and the pose topic.
gsd_m: 0.1749

# The thermal lens (optional with gsd_m): image size in pixels and the horizontal field of
# view in radians, or fx_px, the focal length in pixels (as in camera_info's K[0]); the
# principal point is taken at the image centre and pixels square. Used to place the perimeter
# in the world with the pose topic.
thermal_intrinsics:
  width_px: 640
  height_px: 512
  hfov_rad: 0.8727   # 50 deg; or: fx_px: 686.3

# Homography from thermal pixels (x right, y down, pixel centres at integers) to RGB pixels,
# row-major 3x3. For boresighted cameras: the scale between them and the centre offset.
thermal_to_rgb:
  - [1.3319, 0.0, 213.95]
  - [0.0, 1.3319, 19.20]
  - [0.0, 0.0, 1.0]

# Radiometric calibration (optional): kelvin = gain * counts + offset. Leave it out for an
# uncalibrated camera; the pipeline then works on counts alone.
counts_to_kelvin: [0.02, 200.0]

# WGS84 position of the local ENU frame's origin (optional): latitude and longitude in degrees,
# alt_m the ellipsoidal height of the ground there, metres. With it, perimeters.geojson is
# written; without it, perimeters_enu.json in local metres. A NavSatFix pose topic needs it.
origin:
  lat_deg: 38.7012
  lon_deg: 27.9104
  alt_m: 240.0

# How the pose topic is read (optional).
pose:
  # camera_optical: a PoseStamped of the thermal camera's optical frame (REP 103: x right,
  #   y down, z along the optical axis) in local ENU metres, z the height above the ground.
  # body_flu: a PoseStamped/Odometry of the vehicle body (x forward, y left, z up, as MAVROS
  #   publishes local_position/pose), the camera on a stabilised mount as below.
  convention: camera_optical
  # body_flu and NavSatFix: the optical axis' elevation, radians (-1.5708 = straight down).
  mount_pitch_rad: -1.5708
  # body_flu: the image top's angle from the nose, radians counter-clockwise.
  # NavSatFix (which has no attitude): the image top's heading, radians CCW from east.
  mount_yaw_rad: 0.0
