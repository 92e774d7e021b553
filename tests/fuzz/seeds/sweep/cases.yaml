name: cases
base: ../scenarios/paper_matlab.yaml
set: {duration: 1}
cases:
  - {name: ideal_continuous, set: {simulation.mode: continuous, measurement: {source: ideal}}}
  - {name: wide, set: {controller.wbar: 0.5, controller.eps: 0.02}}
  - {name: plain}
grid:
  robots.defaults.gains.k2: [4, 6]
seeds: [7, 9]
