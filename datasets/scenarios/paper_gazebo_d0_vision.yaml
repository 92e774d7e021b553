# The paper's Gazebo scenario (Section IV-B) through the cameras, as paper_gazebo_vision.yaml,
# with each pan-tilt camera on the wheel axle (d = 0): G of (3) is singular, so every robot
# runs Remark 6's heading loop (turn towards the desired velocity u_id inside a heading
# funnel, drive at |u_id| / cos(e_theta)). Everything else is unchanged, so the two runs
# compare the camera's placement alone.
#
# Measured (README, "Remark 6"): this loop does NOT keep the constraints. Remark 6 is a
# continuous-time design whose heading gains grow without bound as an error nears its
# funnel's edge (where the Gazebo funnels put the followers); sampled at the camera's 30 Hz
# (4 odometry substeps) the heading loop cannot follow. The same scenario with exact
# measurements keeps every constraint in continuous time and at >= 3 kHz, not at 1 kHz.
name: paper_gazebo_d0_vision
description: "Lu, Dai, Jin, Section IV-B, through the cameras, camera on the axle (Remark 6)"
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
  theta: {initial: 1.4, final: 0.1, rate: 0.3}   # |e_theta| < O_theta(t) <= pi/2
robots:
  sensor_offset: 0        # camera on the axle: Remark 6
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
