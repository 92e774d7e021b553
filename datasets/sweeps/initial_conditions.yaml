# 500 random initial conditions of the paper's MATLAB scenario (Section IV-A), ideal
# measurements: five robots drawn around the target's start (robots.generate, ring layout
# with jitter, 2.2-6.5 m, random headings; every draw meets Assumption 1 at t = 0 or is
# rejected), 60 s each. Does every admissible start keep the constraints, as Theorem 1
# says, and how close do the worst ones come?
name: initial_conditions
base: ../scenarios/paper_matlab.yaml
set:
  robots.list: null
  robots.generate: {count: 5, layout: ring, radius: [2.2, 6.5], heading: random}
samples: 500
seed: 2026
