# The scenario behind the shipped sample clip (datasets/footage/sample/): robot 1 of the
# paper's Gazebo formation, its camera with plumb_bob lens distortion, sensor noise and
# motion blur, written as MPEG-4 video by
#   ./build/enclose footage make datasets/footage/sample_clip.yaml --robot 1 --duration 10 --out datasets/footage/sample
name: sample_clip
description: "Footage of robot 1 of the Gazebo formation through a distorted, noisy, blurred camera"
duration: 10
direction: -1
target:
  radius: 1.0
  motion: {type: circle, center: [0, -10], radius: 10, omega: -0.02, phase: pi/2}
controller:
  law: bearing
  precision: true
  eps: 0.008
  wbar: 0.3
funnels:
  beta: {final: 0.03, rate: 0.3}
  alpha: {final: 0.05, rate: 0.3}
robots:
  sensor_offset: 0.2
  safety_radius: 0.5
  defaults:
    beta: {min: 7 deg, desired: pi/9, max: pi/6}
    alpha: {min: pi/6, desired: 4*pi/9, max: 88 deg}
    gains: {k1: 0.5, k2: 5, gamma: 0.01, sigma: 0.01}
    vhat0: 0
  list:
    - {pose: [3.2, -1.4, -5*pi/9], alpha: {desired: pi/3, max: 66 deg}}
    - {pose: [2.4, 1.2, -pi/6], beta: {desired: pi/11}}
    - {pose: [0.8, 4, -pi/12]}
    - {pose: [-2.5, 3, pi/3]}
    - {pose: [-2.8, -1, 2*pi/3], beta: {desired: pi/11}}
simulation:
  mode: continuous
  rtol: 1.0e-7
  atol: 1.0e-10
  max_step: 0.5
  control_rate: 30
  output_rate: 10
measurement:
  source: ideal
camera:
  width: 640
  height: 480
  fx: 330
  fy: 330
  cx: 321.3
  cy: 238.2
  distortion: [-0.12, 0.02, 0.0012, -0.0008, 0.0]
  mount_height: 0.35
scene:
  degradations: {gaussian_noise: 0.01, motion_blur_px: 2.0, motion_blur_angle: 0.0}
