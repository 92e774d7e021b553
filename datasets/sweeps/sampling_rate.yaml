# The Gazebo scenario with exact measurements, sampled: the control (camera) rate from
# 15 to 120 Hz, with a plain hold (1 law evaluation per frame) and with 4 odometry
# prediction substeps per frame. Which frame rates keep the constraints?
name: sampling_rate
base: ../scenarios/paper_gazebo.yaml
set: {simulation.mode: sampled}
grid:
  simulation.control_rate: [15, 20, 30, 45, 60, 90, 120]
  simulation.prediction_substeps: [1, 4]
