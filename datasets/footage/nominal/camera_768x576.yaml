# A nominal pinhole for 768x576 footage without a calibration of its own, such as
# opencv-doc's vtest.avi (README: replay speed). 60 deg horizontal field of view, no
# distortion: bearings from it are not a real camera's, the cost of perceiving is.
image_width: 768
image_height: 576
camera_name: nominal_768x576
camera_matrix:
  rows: 3
  cols: 3
  data: [665.1075, 0, 383.5, 0, 665.1075, 287.5, 0, 0, 1]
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
  data: [665.1075, 0, 383.5, 0, 0, 665.1075, 287.5, 0, 0, 0, 1, 0]
