name: every_key
seed: 3
target_radius: 0.8
sensor_offset: 0.1
color: true
camera: {width: 320, height: 240, hfov: 70 deg, mount_height: 0.5}
groups:
  - {name: a, distance: [2, 5], image_offset: [0, 0.4], tilt: [0, 0.1], camera_height: [0.3], noise: [0.01], blur: [0.5], motion_blur: [1], lighting: [dim, backlit], occluders: [1], robots_in_view: [2], count: 2}
  - {name: b, target: false, distance: [4], clutter: true}
