# The conditions edges_small does not reach (issue 14): far targets down to ~21 px wide,
# cameras above the target's top, a sky as bright as the target's lit side, a glossy
# (Fresnel) target whose rim takes the sky's brightness, sRGB-encoded images,
# heavy blur, tags mounted turned or upside down, long soft shadows on the ground beside
# the silhouette (a low sun), a post's shadow across the target's side a pixel or two
# inside one edge (also sRGB-encoded with 2% noise); plus views without the target.
# Colour images, so that edges grey cannot see can be found in a colour channel.
# Rebuild with:
#   ./build/enclose dataset make datasets/image_sets/edges_conditions.yaml --out datasets/image_sets/edges_conditions
name: edges_conditions
seed: 14
target_radius: 1.0
sensor_offset: 0.2
color: true
camera: {width: 640, height: 480, hfov: 90 deg, mount_height: 0.35, antialiasing: analytic}
groups:
  - {name: far, distance: [14, 20, 26, 30], image_offset: [-0.4, 0.4]}
  - {name: above, distance: [4, 8], camera_height: [1.7, 2.5], tilt: [0.25]}
  - {name: flat_sky, distance: [4, 9], lighting: [flat_sky], image_offset: [-0.3, 0.3]}
  - {name: glossy, distance: [3, 6, 11], shading: [glossy], encoding: [linear, srgb]}
  - {name: srgb, distance: [3, 8], encoding: [srgb]}
  - {name: noise_blur, distance: [3.5, 7], noise: [0, 0.02], blur: [0, 1]}
  - {name: heavy_blur, distance: [5], noise: [0, 0.02], blur: [2, 3]}
  - {name: tags_turned, distance: [4, 9], tag_turns: [1, 2, 3]}
  - {name: robots_only, target: false, distance: [4], robots_in_view: [3], count: 2}
  - {name: clutter_only, target: false, distance: [5], clutter: true, robots_in_view: [1]}
  - {name: shadows, distance: [4, 8], lighting: [low_sun], image_offset: [-0.3, 0.3]}
  - {name: shadow_on_target, distance: [4, 8], lighting: [shadow_across], image_offset: [-0.3, 0.3]}
  - {name: shadow_on_target_srgb_noise, distance: [4, 8], lighting: [shadow_across], image_offset: [-0.3, 0.3], encoding: [srgb], noise: [0.02]}
