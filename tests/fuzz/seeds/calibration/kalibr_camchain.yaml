cam0:
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999972, -0.0023062, -0.0001903, -0.1100741]
  - [0.0023018, 0.9998378, -0.0179593, 0.0003994]
  - [0.0002317, 0.0179588, 0.9998387, -0.0008539]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [-0.0048, 0.0179, -0.0197, 0.0099]
  distortion_model: equidistant
  intrinsics: [457.587, 456.134, 379.999, 255.238]
  resolution: [752, 480]
  rostopic: /cam1/image_raw
cam2:
  camera_model: omni
  distortion_coeffs: [-0.02, 0.01, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [1.5, 700.0, 699.0, 376.0, 240.0]
  resolution: [752, 480]
