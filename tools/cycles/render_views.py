"""Blender (Cycles) side of the path-traced image sets: draws the scenes the project's
`enclose dataset make --scenes-only` wrote, with physical light, and saves each view's
linear radiance as a float32 .npy (rows top first, RGB). Run by make_cycles_set.py:

    blender -b --python-exit-code 1 -P tools/cycles/render_views.py -- JOB.json

The geometry is the project's: camera intrinsics and pose, the cylinders, their tags'
placement, boxes. What Cycles adds is only the light transport (principled BSDF, sky,
sun, shadows, inter-reflection). The camera is an exact pinhole: no lens distortion, no
depth of field (defocus, noise and encoding are applied afterwards on the linear image,
where the truth stays the pinhole's).
"""

import json
import math
import os
import sys

import bpy
import numpy as np

# A cylinder is drawn as a 2048-sided prism: its silhouette differs from the circle's by
# r (1 - cos(pi / 2048)) = 1.2e-6 r, 4e-4 px for the target at 1 m with fx = 320.
CYLINDER_SIDES = 2048
# tag36h11 printed on paper: the project's own reflectances for the cells.
TAG_WHITE = 0.90
TAG_BLACK = 0.04


def clear_scene():
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images, bpy.data.lights,
                       bpy.data.cameras, bpy.data.worlds):
        for block in list(collection):
            collection.remove(block)


def principled(name, colour, roughness, specular=0.5, clearcoat=0.0, clearcoat_roughness=0.05):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular"].default_value = specular
    bsdf.inputs["Clearcoat"].default_value = clearcoat
    bsdf.inputs["Clearcoat Roughness"].default_value = clearcoat_roughness
    return mat, bsdf


def tag_texture(cyl, tag_bits, name):
    """The side's tags as a texture over (azimuth, height): R the cell reflectance, G 1
    inside a tag. Placement and turns as render/src/shaders.cpp draws them."""
    tags = cyl["tags"]
    ids = tags["ids"]
    r, h = cyl["radius"], cyl["height"]
    total = tags["size"] * tags["cells"] / tags["black_cells"]
    cells = tags["cells"]
    texel = total / cells / 24.0  # 24 texels per cell
    width = min(16384, max(256, int(math.ceil(2 * math.pi * r / texel))))
    rows = min(8192, max(64, int(math.ceil(h / texel))))
    az = (np.arange(width) + 0.5) / width * 2 * math.pi
    z = (np.arange(rows) + 0.5) / rows * h  # row 0 at the bottom (Blender's image order)
    refl = np.zeros((rows, width), np.float32)
    mask = np.zeros((rows, width), np.float32)
    step = 2 * math.pi / len(ids)
    v = (tags["center_height"] - z) / total + 0.5  # 0 at the tag's top
    for k, tag_id in enumerate(ids):
        bits = np.array(tag_bits[str(tag_id)], np.float32).reshape(cells, cells)  # [row, col], row 0 on top
        for _ in range(tags["quarter_turns"][k] % 4):
            # Turned cell (x, y) shows the upright cell (9 - y, x): counter-clockwise seen from outside.
            bits = np.array([[bits[x, cells - 1 - y] for x in range(cells)] for y in range(cells)], np.float32)
        centre = tags["phase"] + k * step
        local = np.angle(np.exp(1j * (az - centre)))
        u = local * r / total + 0.5
        cols = np.where((u >= 0) & (u < 1))[0]
        rws = np.where((v >= 0) & (v < 1))[0]
        if len(cols) == 0 or len(rws) == 0:
            continue
        cx = np.minimum((u[cols] * cells).astype(int), cells - 1)
        cy = np.minimum((v[rws] * cells).astype(int), cells - 1)
        refl[np.ix_(rws, cols)] = np.where(bits[np.ix_(cy, cx)] > 0.5, TAG_WHITE, TAG_BLACK)
        mask[np.ix_(rws, cols)] = 1.0
    img = bpy.data.images.new(name, width, rows, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    rgba = np.stack([refl, mask, np.zeros_like(refl), np.ones_like(refl)], axis=-1)
    img.pixels.foreach_set(rgba.ravel())
    img.pack()
    return img


def side_material(cyl, look, tag_bits, name):
    mat, bsdf = principled(name, look["color"], look["roughness"], look.get("specular", 0.5), look.get("clearcoat", 0.0),
                           look.get("clearcoat_roughness", 0.05))
    if not cyl["tags"]["ids"]:
        return mat
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = tag_texture(cyl, tag_bits, name + "_tags")
    tex.interpolation = "Closest"
    tex.extension = "REPEAT"
    uv = nodes.new("ShaderNodeUVMap")
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    sep = nodes.new("ShaderNodeSeparateColor")
    links.new(tex.outputs["Color"], sep.inputs["Color"])
    mix = nodes.new("ShaderNodeMixRGB")  # side colour outside the tags, the cells' grey inside
    mix.inputs["Color1"].default_value = (*look["color"], 1.0)
    links.new(sep.outputs["Red"], mix.inputs["Color2"])
    links.new(sep.outputs["Green"], mix.inputs["Fac"])
    links.new(mix.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def add_cylinder(cyl, side_mat, top_mat, name):
    n = CYLINDER_SIDES
    r, h = cyl["radius"], cyl["height"]
    verts = []
    for j in range(n):
        a = 2 * math.pi * j / n
        verts += [(r * math.cos(a), r * math.sin(a), 0.0), (r * math.cos(a), r * math.sin(a), h)]
    faces = [(2 * j, 2 * ((j + 1) % n), 2 * ((j + 1) % n) + 1, 2 * j + 1) for j in range(n)]
    faces.append(tuple(2 * j + 1 for j in range(n)))  # top cap
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(side_mat)
    mesh.materials.append(top_mat)
    uv = mesh.uv_layers.new(name="UVMap")
    for f, poly in enumerate(mesh.polygons):
        if f < n:
            poly.use_smooth = True
            poly.material_index = 0
            u0, u1 = f / n, (f + 1) / n
            for loop, (u, v) in zip(poly.loop_indices, [(u0, 0), (u1, 0), (u1, 1), (u0, 1)]):
                uv.data[loop].uv = (u, v)
        else:
            poly.material_index = 1
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    obj.location = (cyl["center_W"][0], cyl["center_W"][1], 0.0)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_box(box, mat, name):
    sx, sy, sz = (0.5 * s for s in box["size"])
    verts = [(x, y, z) for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = box["center_W"]
    obj.rotation_euler = (0, 0, box["yaw"])
    bpy.context.scene.collection.objects.link(obj)


def ground_material(ground):
    mat, bsdf = principled("ground", ground["color"], ground.get("roughness", 0.9), 0.3)
    kind = ground["kind"]
    if kind == "plain":
        return mat
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    coords = nodes.new("ShaderNodeTexCoord")
    if kind == "checker":
        tex = nodes.new("ShaderNodeTexChecker")
        tex.inputs["Color1"].default_value = (*ground["color"], 1)
        tex.inputs["Color2"].default_value = (*ground["color_b"], 1)
        # Blender's checker alternates every 1 / (2 scale) in object space (plane of size 1 scaled).
        tex.inputs["Scale"].default_value = 1.0 / ground["tile_size"] / 2.0
        links.new(coords.outputs["Object"], tex.inputs["Vector"])
        links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    else:  # "noise": asphalt or gravel
        tex = nodes.new("ShaderNodeTexNoise")
        tex.inputs["Scale"].default_value = ground.get("scale", 6.0)
        tex.inputs["Detail"].default_value = 10.0
        ramp = nodes.new("ShaderNodeValToRGB")
        ramp.color_ramp.elements[0].color = (*ground["color"], 1)
        ramp.color_ramp.elements[1].color = (*ground["color_b"], 1)
        links.new(coords.outputs["Object"], tex.inputs["Vector"])
        links.new(tex.outputs["Fac"], ramp.inputs["Fac"])
        links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def add_ground(ground):
    size = 600.0
    mesh = bpy.data.meshes.new("ground")
    s = 0.5 * size
    mesh.from_pydata([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [], [(0, 1, 2, 3)])
    mesh.materials.append(ground_material(ground))
    obj = bpy.data.objects.new("ground", mesh)
    bpy.context.scene.collection.objects.link(obj)


def add_backdrop(backdrop):
    """A photograph on a wall (diffuse, lit by the scene) behind the target."""
    img = bpy.data.images.load(backdrop["image"])
    w_m = backdrop["width"]
    h_m = w_m * img.size[1] / img.size[0]
    cx, cy = backdrop["center_W"]
    yaw = backdrop["yaw"]  # the wall's normal azimuth (faces the camera)
    t = (-math.sin(yaw), math.cos(yaw))
    base = backdrop.get("bottom", 0.0)
    corners = [(cx - 0.5 * w_m * t[0], cy - 0.5 * w_m * t[1], base), (cx + 0.5 * w_m * t[0], cy + 0.5 * w_m * t[1], base),
               (cx + 0.5 * w_m * t[0], cy + 0.5 * w_m * t[1], base + h_m),
               (cx - 0.5 * w_m * t[0], cy - 0.5 * w_m * t[1], base + h_m)]
    mesh = bpy.data.meshes.new("backdrop")
    mesh.from_pydata(corners, [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    # Seen from the camera (facing the normal), the photo's left edge is corner 1.
    for loop, coord in zip(mesh.polygons[0].loop_indices, [(1, 0), (0, 0), (0, 1), (1, 1)]):
        uv.data[loop].uv = coord
    mat, bsdf = principled("backdrop", (0.5, 0.5, 0.5), 0.8, 0.2)
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    mesh.materials.append(mat)
    obj = bpy.data.objects.new("backdrop", mesh)
    bpy.context.scene.collection.objects.link(obj)


def set_light(light, sun_dir):
    """Sky and sun. `sun_dir` points towards the sun (world, z up)."""
    scene = bpy.context.scene
    world = bpy.data.worlds.new("world")
    scene.world = world
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    bg = nodes["Background"]
    elevation = math.asin(max(-1.0, min(1.0, sun_dir[2])))
    azimuth = math.atan2(sun_dir[1], sun_dir[0])
    if light["sky"] == "overcast":
        # An overcast sky: no sun; brighter towards the zenith (CIE overcast: (1 + 2 sin h) / 3).
        coords = nodes.new("ShaderNodeTexCoord")
        sep = nodes.new("ShaderNodeSeparateXYZ")
        links.new(coords.outputs["Generated"], sep.inputs["Vector"])
        ramp = nodes.new("ShaderNodeMapRange")
        ramp.inputs["From Min"].default_value = 0.0
        ramp.inputs["From Max"].default_value = 1.0
        ramp.inputs["To Min"].default_value = 1.0 / 3.0
        ramp.inputs["To Max"].default_value = 1.0
        links.new(sep.outputs["Z"], ramp.inputs["Value"])
        links.new(ramp.outputs["Result"], bg.inputs["Strength"])
        bg.inputs["Color"].default_value = (*light.get("sky_color", (0.8, 0.82, 0.85)), 1)
        return
    sky = nodes.new("ShaderNodeTexSky")
    sky.sky_type = "NISHITA"
    sky.sun_disc = False  # the sun is the lamp below, sampled directly
    sky.sun_elevation = max(elevation, 0.0)
    # Nishita's sun rotation is measured from -y towards +x: azimuth a from +x is pi/2 - ... below.
    sky.sun_rotation = (math.pi / 2 - azimuth) % (2 * math.pi)
    sky.air_density = light.get("air", 1.0)
    sky.dust_density = light.get("dust", 1.0)
    links.new(sky.outputs["Color"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = light.get("sky_strength", 0.25)
    lamp = bpy.data.lights.new("sun", "SUN")
    lamp.energy = light.get("sun_strength", 4.0)
    lamp.angle = math.radians(0.53)
    lamp.color = light.get("sun_color", (1.0, 0.96, 0.9))
    obj = bpy.data.objects.new("sun", lamp)
    # A sun lamp shines along its local -z.
    obj.rotation_mode = "QUATERNION"
    from mathutils import Vector
    obj.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(Vector(sun_dir).normalized())
    scene.collection.objects.link(obj)


def set_camera(cam_rec):
    from mathutils import Matrix
    scene = bpy.context.scene
    w, h = cam_rec["width"], cam_rec["height"]
    fx, fy, cx, cy = cam_rec["fx"], cam_rec["fy"], cam_rec["cx"], cam_rec["cy"]
    if abs(fx - fy) > 1e-9 * fx:
        raise SystemExit("render_views.py: fx != fy: Cycles' camera has square pixels")
    cam = bpy.data.cameras.new("camera")
    cam.sensor_fit = "HORIZONTAL" if w >= h else "VERTICAL"
    cam.sensor_width = 36.0
    cam.sensor_height = 36.0
    longest = max(w, h)
    cam.lens = fx * cam.sensor_width / longest
    # Pixel centres at integers in the project's images, at +0.5 in Blender's.
    cam.shift_x = ((w - 1) / 2.0 - cx) / longest
    cam.shift_y = (cy - (h - 1) / 2.0) / longest
    cam.clip_start = cam_rec.get("near", 0.02)
    cam.clip_end = cam_rec.get("far", 300.0)
    obj = bpy.data.objects.new("camera", cam)
    T = Matrix(cam_rec["T_WC"])
    # Optical frame (x right, y down, z forward) to Blender's camera (x right, y up, looks along -z).
    obj.matrix_world = T @ Matrix(((1, 0, 0, 0), (0, -1, 0, 0), (0, 0, -1, 0), (0, 0, 0, 1)))
    scene.collection.objects.link(obj)
    scene.camera = obj
    scene.render.resolution_x = w
    scene.render.resolution_y = h
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0


def build_view(view, job, tag_bits):
    """The view's scene, its sampling and its EXR output, ready to render."""
    clear_scene()
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = job["samples"]
    scene.cycles.use_adaptive_sampling = job.get("adaptive_threshold", 0) > 0
    scene.cycles.adaptive_threshold = job.get("adaptive_threshold", 0.01)
    scene.cycles.use_denoising = False  # a denoiser moves edges
    scene.cycles.seed = view["seed"]
    scene.cycles.max_bounces = 6
    scene.cycles.filter_type = "BLACKMAN_HARRIS"
    scene.cycles.filter_width = job.get("filter_width_px", 1.5)
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.render.film_transparent = False
    s = view["scene"]
    set_camera(s["camera"])
    set_light(view["light"], s["lighting"]["sun_direction_W"])
    add_ground(view["ground"])
    for i, cyl in enumerate(s["cylinders"]):
        look = view["target_look"] if cyl["object_id"] == -1 else view["other_look"]
        if cyl["kind"] == "post":
            look = {"color": cyl["side_color"], "roughness": 0.8}
        side = side_material(cyl, look, tag_bits, f"side{i}")
        top, _ = principled(f"top{i}", [0.7 * c for c in look["color"]], look["roughness"])
        add_cylinder(cyl, side, top, f"cyl{i}")
    for i, box in enumerate(s["boxes"]):
        mat, _ = principled(f"box{i}", box["color"], 0.7)
        add_box(box, mat, f"box{i}")
    if view.get("backdrop"):
        add_backdrop(view["backdrop"])
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "ZIP"


def exr_to_npy(exr_path, npy_path):
    img = bpy.data.images.load(exr_path)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    rgb = px.reshape(h, w, 4)[::-1, :, :3]  # Blender's rows run bottom-up
    np.save(npy_path, np.ascontiguousarray(rgb))
    bpy.data.images.remove(img)


def render_strip(strip, exr_path):
    """Re-renders the scene built last inside one rectangle (pixels [x0, x1) x [y0, y1),
    rows top first) with the strip's own sample count and no adaptive stop: a silhouette
    edge's band, where the path tracer's sampling noise would move the edge."""
    scene = bpy.context.scene
    w, h = scene.render.resolution_x, scene.render.resolution_y
    x0, y0, x1, y1 = strip["rect"]
    scene.render.use_border = True
    scene.render.use_crop_to_border = False
    scene.render.border_min_x, scene.render.border_max_x = x0 / w, x1 / w
    scene.render.border_min_y, scene.render.border_max_y = 1.0 - y1 / h, 1.0 - y0 / h  # Blender's y runs up
    scene.cycles.samples = strip["samples"]
    scene.cycles.use_adaptive_sampling = False
    scene.render.filepath = exr_path
    bpy.ops.render.render(write_still=True)
    scene.render.use_border = False


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 1:
        raise SystemExit("usage: blender -b -P render_views.py -- JOB.json")
    with open(argv[0]) as f:
        job = json.load(f)
    for i, view in enumerate(job["views"]):
        strips = [s for s in view.get("strips", []) if not os.path.exists(s["out"])]
        if os.path.exists(view["out"]) and not strips:
            continue  # resumable: an interrupted run goes on from the first missing render
        exr = view["out"] + ".exr"
        build_view(view, job, job["tag_bits"])
        if not os.path.exists(view["out"]):
            bpy.context.scene.render.filepath = exr
            bpy.ops.render.render(write_still=True)
            exr_to_npy(exr, view["out"] + ".tmp.npy")
            os.replace(view["out"] + ".tmp.npy", view["out"])
            os.remove(exr)
        for strip in strips:
            render_strip(strip, exr)
            exr_to_npy(exr, strip["out"] + ".tmp.npy")
            os.replace(strip["out"] + ".tmp.npy", strip["out"])
            os.remove(exr)
        print(f"render_views: {i + 1}/{len(job['views'])} {view['out']}", flush=True)


main()
