# The paper's MATLAB simulation (Section IV-A) with the camera on the wheel axle (d = 0):
# G of (3) is singular, so every robot runs Remark 6's heading loop. u of (18)/(19) is the
# desired velocity u_id; the robot turns towards it inside a heading funnel and drives
# at |u_id| / cos(e_theta). The same target, bounds, funnels and gains as paper_matlab.yaml.
#
# One change to the initial poses: Remark 6 needs each heading error e_theta = theta -
# theta_des inside its funnel at t = 0 (Assumption 1 for the heading). Robot 4's heading
# pi/3 is 3.05 rad from its theta_des(0) = -2.0016 rad; it starts at -2.0 rad instead.
# The other four start as in the paper (their e_theta(0) is inside 1.4 rad).
name: paper_matlab_d0
description: Lu, Dai, Jin, Section IV-A, camera on the axle (Remark 6 heading loop)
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
  heading_loop: true      # implied by sensor_offset: 0; written for the reader
funnels:
  beta: {final: 0.005, rate: 0.3}
  alpha: {final: 0.012, rate: 0.3}
  theta: {initial: 1.4, final: 0.1, rate: 0.3}   # |e_theta| < O_theta(t) <= pi/2
robots:
  sensor_offset: 0
  safety_radius: 0.5
  defaults:
    beta: {min: 7 deg, desired: pi/9, max: pi/6}
    alpha: {min: pi/6, desired: 2*pi/5, max: 11*pi/24}
    gains: {k1: 2, k2: 5, gamma: 15, sigma: 0.01, k3: 1}
    vhat0: 0
  list:
    - {pose: [6, -1, -pi], gains: {sigma: 0.1}}
    - {pose: [2, 3, 0]}
    - {pose: [-1.2, 4.8, pi/12]}
    - {pose: [-2.3, 1, -2.0]}
    - {pose: [-2.2, -3, 2*pi/3]}
simulation:
  mode: continuous
  rtol: 1.0e-7
  atol: 1.0e-10
  max_step: 0.5
  control_rate: 30
  output_rate: 20
measurement:
  source: ideal
