<?xml version="1.0"?>
<opencv_storage>
<image_width>800</image_width>
<image_height>600</image_height>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    500.5 0. 401. 0. 499.5 298. 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>5</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    1.0e-01 -2.0e-02 0. 1.0e-03 0.</data></distortion_coefficients>
</opencv_storage>
