image_width: 640
image_height: 480
camera_name: old_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [410.5, 0, 320.25, 0, 411.25, 238.5, 0, 0, 1]
camera_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.3, 0.1, 0.0012, -0.0004, -0.02]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [410.5, 0, 320.25, 0, 0, 411.25, 238.5, 0, 0, 0, 1, 0]
