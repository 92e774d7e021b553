# fuzz seed: generated robots, sampled mode
# The paper's MATLAB simulation (Section IV-A): five robots enclose a target
# drifting with v0 = [0.2, 0.1 sin(0.1 t)] m/s, evenly spread (alpha_des = 2 pi/5),
# with precision funnels. Robots are listed counter-clockwise, hence s = -1.
name: paper_matlab
description: Lu, Dai, Jin, Section IV-A, with precision constraints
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
  beta: {final: 0.005, rate: 0.3}
  alpha: {final: 0.012, rate: 0.3}
robots:
  sensor_offset: 0.2
  safety_radius: 0.5
  defaults:
    beta: {min: 7 deg, desired: pi/9, max: pi/6}
    alpha: {min: pi/6, desired: 2*pi/5, max: 11*pi/24}
    gains: {k1: 2, k2: 5, gamma: 15, sigma: 0.01}
    vhat0: 0
  generate: {count: 5, layout: ring, radius: [2.2, 6.5], heading: random}
simulation:
  mode: sampled
  rtol: 1.0e-7
  atol: 1.0e-10
  max_step: 0.5
  control_rate: 30
  output_rate: 20
measurement:
  source: ideal
