image_width: 640
image_height: 480
camera_name: sample_clip_robot1
camera_matrix:
  rows: 3
  cols: 3
  data: [330, 0, 321.30000000000001, 0, 330, 238.19999999999999, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.12, 0.02, 0.0011999999999999999, -0.00080000000000000004, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [330, 0, 321.30000000000001, 0, 0, 330, 238.19999999999999, 0, 0, 0, 1, 0]
