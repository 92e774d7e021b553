# A small image set for the tangent-edge benchmark (enclose edge-bench) and the
# perception tests: 40 grey 640x480 images of the disk target, 90 deg hfov, with
# ground truth. Rebuild with:
#   ./build/enclose dataset make datasets/image_sets/edges_small.yaml --out datasets/image_sets/edges_small
name: edges_small
seed: 7
target_radius: 1.0
sensor_offset: 0.2
color: false
camera: {width: 640, height: 480, hfov: 90 deg, mount_height: 0.35, antialiasing: analytic}
groups:
  - {name: distance, distance: [2.2, 3, 4.5, 7, 11], image_offset: [-0.5, 0, 0.5]}
  - {name: noise_blur, distance: [3.5], noise: [0, 0.02], blur: [0, 1], count: 2}
  - {name: tilt_height, distance: [4], tilt: [-0.1, 0.15], camera_height: [0.35, 1.4]}
  - {name: lighting, distance: [4], lighting: [dim, backlit]}
  - {name: occluded, distance: [3, 5], occluders: [1, 2]}
  - {name: distractors, distance: [4], robots_in_view: [3], count: 2}
  - {name: robots_only, target: false, distance: [4], robots_in_view: [3], count: 3}
  - {name: clutter, distance: [5], clutter: true, count: 2}
