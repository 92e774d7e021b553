# The paper's Gazebo scenario (Section IV-B) closed through the cameras: every robot's
# 640x480 pan-tilt camera (90 deg hfov: 2 beta_max = 60 deg fits with room for the pan
# servo) is rendered at 30 Hz, perception measures phi and beta, the laws act on them.
# Pan-encoder and compass noise, a 33 ms neighbour link losing 2% of its messages.
name: paper_gazebo_vision
description: "Lu, Dai, Jin, Section IV-B, through the cameras (render, perception, control)"
duration: 200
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
  max_speed: 4.0        # actuator limits: commands beyond are scaled down, (v, w) together
  max_turn_rate: 7.0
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
  mode: sampled
  control_rate: 30         # camera frames per second
  prediction_substeps: 4   # the law re-evaluated on odometry between frames
  output_rate: 10
measurement:
  source: vision
  edge_method: area
  tag_interval: 10
  hold_frames: 30
  outlier: 0.06
  pan: {gain: 10, max_rate: 3, max_angle: 3.2}
  encoder_noise: {pan: 0.0005, heading: 0.001}
  link: {latency: 0.033, loss: 0.02}
camera: {width: 640, height: 480, hfov: 90 deg, mount_height: 0.35, tilt: 0, antialiasing: analytic}
