name: tiny
base: ../scenarios/paper_matlab.yaml
set: {simulation.duration: 1}
grid:
  simulation.control_rate: [20, 30]
samples: 2
seed: 5
