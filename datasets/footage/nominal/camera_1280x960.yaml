# A nominal pinhole for 1280x960 footage without a calibration of its own (README:
# replay speed). 60 deg horizontal field of view, no
# distortion: bearings from it are not a real camera's, the cost of perceiving is.
image_width: 1280
image_height: 960
camera_name: nominal_1280x960
camera_matrix:
  rows: 3
  cols: 3
  data: [1108.5125, 0, 639.5, 0, 1108.5125, 479.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1108.5125, 0, 639.5, 0, 0, 1108.5125, 479.5, 0, 0, 0, 1, 0]
