# A path-traced image set (Blender 3.4 Cycles): the project's geometry and truth, physical
# light. Principled materials (roughness 0.2-0.9, specular, clear coat), sun and sky,
# hazy sun, overcast, low sun, backlit, a shadow across the side, plain, coloured and
# textured grounds, photographs behind the target, linear and sRGB, shot and read noise,
# defocus, JPEG q80-95. Not rendered in CI; rebuild (about 100 minutes on 2 cores: an hour for
# the views at 128 samples, half an hour for the silhouette bands at 2048, `edge_samples`) with:
#   /usr/bin/python3 tools/cycles/make_cycles_set.py datasets/image_sets/cycles_physical.yaml \
#       --out datasets/image_sets/cycles_physical
# Each group's `geometry` is an image-set spec group (datasets/README.md); the other lists
# are drawn from per image, seeded (tools/cycles/make_cycles_set.py names the choices).
name: cycles_physical
seed: 31
geometry:
  target_radius: 1.0
  sensor_offset: 0.2
  camera: {width: 640, height: 480, hfov: 90 deg, mount_height: 0.35}
render: {samples: 128, adaptive_threshold: 0.003, filter_width_px: 1.5, edge_samples: 2048, edge_strip_half_width_px: 16}
groups:
  - name: range_sun
    geometry: {distance: [1.6, 3, 6.5, 12, 20, 30], image_offset: [-0.45, 0.05, 0.4]}
    material: [grey_matte, grey_satin, orange_matte, orange_gloss, blue_coat, red_coat, green_satin]
    ground: [plain_grey, sand, grass, asphalt, checker, blue_floor]
    sky: [sun_and_sky, hazy_sun]
    encoding: [linear, srgb]
  - name: range_low_sun
    geometry: {distance: [2.2, 4.5, 9, 16, 25], image_offset: [-0.3, 0.3], lighting: [low_sun]}
    material: [grey_matte, orange_matte, orange_gloss, blue_coat, white_plastic]
    ground: [plain_grey, sand, grass, asphalt]
    encoding: [linear, srgb]
  - name: range_backlit
    geometry: {distance: [2.2, 4.5, 9, 16, 25], image_offset: [0.0, -0.35], lighting: [backlit]}
    material: [grey_matte, grey_satin, orange_gloss, red_coat, dark_rubber]
    ground: [plain_grey, grass, asphalt, checker]
    encoding: [linear, srgb]
  - name: range_overcast
    geometry: {distance: [1.8, 4, 8, 14, 28], image_offset: [0.2, -0.2], lighting: [flat_sky]}
    material: [grey_matte, grey_satin, orange_matte, blue_coat, white_plastic]
    ground: [plain_grey, sand, grass, checker]
    encoding: [linear, srgb]
  - name: low_camera
    geometry: {distance: [2.5, 7, 15], camera_height: [0.2]}
    material: [grey_matte, orange_gloss, blue_coat]
    ground: [grass, asphalt]
    encoding: [linear, srgb]
  - name: raised_camera
    geometry: {distance: [4, 9], camera_height: [1.5], tilt: [0.12]}
    material: [grey_satin, orange_matte, red_coat]
    ground: [plain_grey, checker, sand]
    encoding: [linear, srgb]
  - name: high_camera_near
    geometry: {distance: [3.5, 6], camera_height: [3.0], tilt: [0.45]}
    material: [grey_matte, blue_coat, orange_gloss]
    ground: [grass, asphalt, checker]
    encoding: [linear, srgb]
  - name: high_camera_far
    geometry: {distance: [10, 18], camera_height: [3.0], tilt: [0.2]}
    material: [grey_satin, orange_matte]
    ground: [grass, sand]
    encoding: [linear, srgb]
  - name: tilted_up
    geometry: {distance: [3, 8], camera_height: [0.6], tilt: [-0.1]}
    material: [orange_matte, green_satin]
    ground: [plain_grey, asphalt]
    encoding: [linear, srgb]
  - name: shadow_across
    geometry: {distance: [3, 5, 8], image_offset: [-0.2, 0.25], lighting: [shadow_across]}
    material: [grey_matte, orange_matte, white_plastic, blue_coat]
    ground: [plain_grey, sand, grass]
    encoding: [linear, srgb]
  - name: sensor
    geometry: {distance: [2.5, 5, 10, 20], image_offset: [-0.2, 0.3]}
    material: [grey_matte, orange_matte, blue_coat, grey_satin]
    ground: [plain_grey, grass, asphalt]
    sky: [sun_and_sky, hazy_sun, overcast]
    sensor: [daylight, low_light]
    defocus_px: [0, 0.8, 1.5]
    encoding: [linear, srgb]
    color: false
  - name: jpeg
    geometry: {distance: [3, 6, 12, 24], image_offset: [0.1, -0.3]}
    material: [grey_matte, orange_gloss, red_coat, green_satin]
    ground: [plain_grey, sand, grass, checker]
    sky: [sun_and_sky, hazy_sun, overcast]
    sensor: [ideal, daylight]
    jpeg_quality: [80, 85, 90, 95]
    encoding: [srgb]
  - name: photo_backdrop
    geometry: {distance: [2.5, 5, 9], image_offset: [-0.3, 0.3]}
    material: [grey_matte, orange_matte, blue_coat, grey_satin]
    ground: [plain_grey, grass, asphalt]
    backdrop: [building.jpg, home.jpg, board.jpg, fruits.jpg, aero3.jpg, leuvenA.jpg]
    encoding: [linear, srgb]
  - name: occluded
    geometry: {distance: [3, 6], occluders: [1, 2]}
    material: [grey_matte, orange_matte, blue_coat]
    ground: [plain_grey, grass]
    encoding: [linear, srgb]
  - name: robots_clutter
    geometry: {distance: [4, 8], robots_in_view: [3], clutter: true}
    material: [grey_satin, orange_gloss]
    ground: [plain_grey, checker]
    encoding: [linear, srgb]
  - name: robots_only
    geometry: {target: false, distance: [4], robots_in_view: [3], count: 3}
    ground: [plain_grey, grass, checker]
    encoding: [linear, srgb]
