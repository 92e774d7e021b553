# The Gazebo scenario through the cameras (paper_gazebo_vision.yaml, 200 s) over compass
# noise x neighbour-link latency, 5 seeds each (the seed drives the encoder noise, the
# link's losses and the camera images' noise): where does the vision loop stop keeping
# its constraints?
name: vision_noise_latency
base: ../scenarios/paper_gazebo_vision.yaml
grid:
  measurement.encoder_noise.heading: [0.001, 0.003]
  measurement.link.latency: [0.033, 0.1, 0.2]
seeds: 5
