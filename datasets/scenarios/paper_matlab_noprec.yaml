# The paper's MATLAB simulation (Section IV-A): five robots enclose a target
# drifting with v0 = [0.2, 0.1 sin(0.1 t)] m/s, evenly spread (alpha_des = 2 pi/5),
# without precision funnels (Remark 8: the safety bounds are the constraints),
# and sigma_1 = 0.01 as in the paper's comparison. Robots are listed CCW, hence s = -1.
name: paper_matlab_noprec
description: Lu, Dai, Jin, Section IV-A comparison run, Remark 8 (no precision constraints), sigma_1 = 0.01
duration: 60
direction: -1
target:
  radius: 1.0
  motion: {type: sine_drift, start: [0, 0], velocity: [0.2, 0.0], amplitude: 0.1, omega: 0.1}
controller:
  law: bearing
  precision: false
  eps: 0.01
  wbar: 0.5
robots:
  sensor_offset: 0.2
  safety_radius: 0.5
  defaults:
    beta: {min: 7 deg, desired: pi/9, max: pi/6}
    alpha: {min: pi/6, desired: 2*pi/5, max: 11*pi/24}
    gains: {k1: 2, k2: 5, gamma: 15, sigma: 0.01}
    vhat0: 0
  list:
    - {pose: [6, -1, -pi]}
    - {pose: [2, 3, 0]}
    - {pose: [-1.2, 4.8, pi/12]}
    - {pose: [-2.3, 1, pi/3]}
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
