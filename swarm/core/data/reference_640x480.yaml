# The source paper camera (2592x1944, 2.8 mm lens, 1.4 um pixels: fx = fy = 2000 px)
# binned 4x to 640x480, mounted straight up at h_cam = 0.07 m. The default for the simulator.
image_width: 640
image_height: 480
camera_name: reference_640x480
camera_matrix:
  rows: 3
  cols: 3
  data:
  - 493.82716049382714
  - 0.0
  - 319.5
  - 0.0
  - 493.82716049382714
  - 239.5
  - 0.0
  - 0.0
  - 1.0
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
rectification_matrix:
  rows: 3
  cols: 3
  data:
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
projection_matrix:
  rows: 3
  cols: 4
  data:
  - 493.82716049382714
  - 0.0
  - 319.5
  - 0.0
  - 0.0
  - 493.82716049382714
  - 239.5
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
h_cam: 0.07
