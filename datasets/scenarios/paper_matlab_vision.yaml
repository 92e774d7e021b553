# The paper's MATLAB scenario (Section IV-A) closed through the cameras (see
# paper_gazebo_vision.yaml for the camera loop). Its funnels end at the Gazebo bands
# (0.03 / 0.05 rad): the MATLAB bands (0.005 / 0.012) are tighter than what 30 Hz
# measurements with 1e-3 rad compass noise hold; summary.json reports how close it comes.
name: paper_matlab_vision
description: "Lu, Dai, Jin, Section IV-A, through the cameras; funnels end at the Gazebo bands"
duration: 60
direction: -1
target:
  radius: 1.0
  motion: {type: sine_drift, start: [0, 0], velocity: [0.2, 0.0], amplitude: 0.1, omega: 0.1}
controller:
  law: bearing
  precision: true
  eps: 0.01
  wbar: 0.5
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
    alpha: {min: pi/6, desired: 2*pi/5, max: 11*pi/24}
    gains: {k1: 2, k2: 5, gamma: 15, sigma: 0.01}
    vhat0: 0
  list:
    - {pose: [6, -1, -pi], gains: {sigma: 0.1}}
    - {pose: [2, 3, 0]}
    - {pose: [-1.2, 4.8, pi/12]}
    - {pose: [-2.3, 1, pi/3]}
    - {pose: [-2.2, -3, 2*pi/3]}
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
