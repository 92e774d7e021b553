# The paper's Gazebo scenario (Section IV-B) through the cameras, as paper_gazebo_vision.yaml,
# with each pan-tilt camera on the wheel axle (d = 0): G of (3) is singular, so every robot
# runs Remark 6's heading loop (turn towards the desired velocity u_id inside a heading
# funnel, drive at |u_id| / cos(e_theta)).
#
# Three settings differ from the d = 0.2 run, each because the d = 0.2 value loses the
# constraints here (README, "Remark 6"): the desired heading is far more sensitive to the
# measured angles than G^-1's command is (d theta_des / d beta reaches ~100 near a funnel's
# edge), so
#  - the heading loop is closed 30 times per law evaluation on the robot's own heading
#    (simulation.heading_substeps: a wheel controller at 3.6 kHz between frames);
#  - the heading funnel ends at 1 rad, not 0.1: heading precision is not a goal, only
#    |e_theta| < pi/2 is, and the heading errors the camera noise causes must fit;
#  - compass and pan-encoder noise are 10x lower (1e-4 / 5e-5 rad): at 1e-3 rad the
#    heading kicks leave every funnel.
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
  theta: {initial: 1.4, final: 1.0, rate: 0.3}   # |e_theta| < O_theta(t) <= pi/2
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
  heading_substeps: 30     # Remark 6's heading loop closed on the heading between those
  output_rate: 10
measurement:
  source: vision
  edge_method: area
  tag_interval: 10
  hold_frames: 30
  outlier: 0.06
  pan: {gain: 10, max_rate: 3, max_angle: 3.2}
  encoder_noise: {pan: 0.00005, heading: 0.0001}   # 10x below paper_gazebo_vision.yaml
  link: {latency: 0.033, loss: 0.02}
camera: {width: 640, height: 480, hfov: 90 deg, mount_height: 0.35, tilt: 0, antialiasing: analytic}
