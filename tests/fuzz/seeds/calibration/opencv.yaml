%YAML:1.0
---
image_width: 800
image_height: 600
distortion_model: plumb_bob
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500.5, 0., 401., 0., 499.5, 298., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 1.0000000000000001e-01, -2.0000000000000000e-02, 0., 1.0000000000000000e-03, 0. ]
