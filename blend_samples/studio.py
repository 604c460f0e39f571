"""MeshCap sample capture studio.

Builds a small multi-camera capture studio around the Cesium Man (a textured,
skinned, walking character) in Blender and renders a capture folder laid out as
docs/SPEC section 1 (capture folder), 2 (calibration.json) and 4 (ground_truth/).

Run headless:

    blender -b --factory-startup --python-exit-code 1 \
        --python blend_samples/studio.py -- --out OUT_DIR [options]

Everything is deterministic: the same arguments give byte-identical files.
"""

import argparse
import json
import math
import os
import re
import struct
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

# Debian's glTF importer still uses the removed numpy.bool alias.
if not hasattr(np, "bool"):
    np.bool = bool

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_GLB = os.path.join(HERE, "assets", "CesiumMan.glb")

TARGET_HEIGHT = 1.75          # metres, top of the head over the walk cycle
LOOK_AT_HEIGHT = 0.9          # metres, where every camera looks
FRAME_MARGIN = 0.12           # fraction of the half image kept free around the subject
SENSOR_WIDTH = 36.0           # mm, horizontal sensor fit
BACKDROP_RADIUS = 6.5         # metres
BACKDROP_HEIGHT = 4.5         # metres
TEXTURE_NAME = "scan_texture.jpg"


# --------------------------------------------------------------------------- arguments

def parse_args(argv):
    p = argparse.ArgumentParser(prog="studio.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--glb", default=DEFAULT_GLB, help="character glTF binary (default: %(default)s)")
    p.add_argument("--out", required=True, help="capture folder to write")
    p.add_argument("--cameras", type=int, default=8, help="number of cameras on the ring")
    p.add_argument("--radius", type=float, default=3.5, help="ring radius in metres")
    p.add_argument("--height", type=float, default=1.3, help="camera height in metres")
    p.add_argument("--resolution", type=int, nargs="+", default=[320], metavar="N",
                   help="W H, or a single size for square images")
    p.add_argument("--frames", default="0:24",
                   help="animation frames a:b to render (b exclusive); 0 is the first frame of the walk")
    p.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel")
    p.add_argument("--seed", type=int, default=0, help="base random seed")
    p.add_argument("--fps", type=float, default=25.0, help="capture frame rate")
    p.add_argument("--jpeg-quality", type=int, default=92, help="JPEG quality of the camera frames")
    p.add_argument("--save-blend", default=None, metavar="PATH", help="also save the studio as .blend")
    p.add_argument("--action", default=None, metavar="NAME",
                   help="the armature action whose name contains NAME (default: the imported one)")
    p.add_argument("--credit", default="Cesium Man by Cesium, CC BY 4.0",
                   help="attribution written into scan.obj")
    a = p.parse_args(argv)
    if len(a.resolution) == 1:
        a.width = a.height_px = a.resolution[0]
    elif len(a.resolution) == 2:
        a.width, a.height_px = a.resolution
    else:
        p.error("--resolution takes W H or a single size")
    try:
        f0, f1 = (int(x) for x in a.frames.split(":"))
    except ValueError:
        p.error("--frames must look like a:b")
    if f0 < 0 or f1 <= f0:
        p.error("--frames a:b needs 0 <= a < b")
    a.frame_range = range(f0, f1)
    if a.cameras < 1:
        p.error("--cameras must be >= 1")
    return a


def script_argv():
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


# --------------------------------------------------------------------------- scene helpers

def log(msg):
    print("[studio] " + msg, flush=True)


def world_vertices(obj):
    """World positions (float64 [V,3]) of obj's evaluated mesh, in mesh vertex order."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    n = len(me.vertices)
    co = np.empty(n * 3, dtype=np.float32)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    m = np.array(ev.matrix_world, dtype=np.float64)
    return co.reshape(n, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def scene_frame(i):
    """Blender scene frame showing animation frame i (the action starts at scene frame 1)."""
    return 1 + i


def merge_parts(meshes, arm):
    """One skinned mesh from a character made of parts (RobotExpressive: rigid parts parented
    to bones, hands skinned): each bone-parented part gets its bone as a vertex group of weight
    1, then all are joined under one Armature modifier, in rest pose, keeping world positions."""
    arm.data.pose_position = "REST"
    bpy.context.view_layer.update()
    for o in meshes:
        world = o.matrix_world.copy()
        bone = o.parent_bone if o.parent_type == "BONE" else ""
        if o.data.shape_keys is not None:
            o.shape_key_clear()
        o.parent = arm
        o.parent_type = "OBJECT"
        o.matrix_world = world
        if bone:
            group = o.vertex_groups.new(name=bone)
            group.add(range(len(o.data.vertices)), 1.0, "REPLACE")
        for m in list(o.modifiers):
            o.modifiers.remove(m)
    bpy.context.view_layer.update()
    # Apply each part's own transform so that the joined mesh's vertices are in the armature's
    # frame, then join into the first part.
    bpy.ops.object.select_all(action="DESELECT")
    for o in meshes:
        o.select_set(True)
    bpy.context.view_layer.objects.active = meshes[0]
    bpy.ops.object.join()
    mesh = meshes[0]
    mesh.name = "Character"
    modifier = mesh.modifiers.new("Armature", "ARMATURE")
    modifier.object = arm
    arm.data.pose_position = "POSE"
    bpy.context.view_layer.update()
    return mesh


def import_character(glb, fps, action_name=None):
    scene = bpy.context.scene
    # The importer converts glTF seconds to frames with the scene rate: set it first
    # so that one rendered frame is exactly 1/fps seconds of the walk.
    scene.render.fps = int(round(fps))
    scene.render.fps_base = scene.render.fps / fps
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=glb)
    new = [o for o in bpy.data.objects if o not in before]
    meshes = [o for o in new if o.type == "MESH"]
    arm = next((o for o in new if o.type == "ARMATURE"), None)
    if arm is None or arm.animation_data is None or arm.animation_data.action is None:
        raise RuntimeError("no animated armature in " + glb)
    if not meshes:
        raise RuntimeError("no mesh in " + glb)
    mesh = meshes[0] if len(meshes) == 1 else merge_parts(meshes, arm)
    new = [o for o in bpy.data.objects if o not in before]  # the join removed the other parts
    if action_name:
        found = [a for a in bpy.data.actions if action_name in a.name and
                 any(fc.data_path.startswith("pose.bones") for fc in a.fcurves)]
        if not found:
            raise RuntimeError("no armature action named like %r in %s: %s" % (
                action_name, glb, [a.name for a in bpy.data.actions]))
        arm.animation_data.action = found[0]
    action = arm.animation_data.action
    # Move the action so that its first key sits on scene frame 1, and let it loop.
    start = min(k.co.x for fc in action.fcurves for k in fc.keyframe_points)
    shift = start - 1.0
    for fc in action.fcurves:
        for k in fc.keyframe_points:
            k.co.x -= shift
            k.handle_left.x -= shift
            k.handle_right.x -= shift
        fc.update()
        if not any(m.type == "CYCLES" for m in fc.modifiers):
            fc.modifiers.new("CYCLES")
    roots = [o for o in new if o.parent is None]
    return mesh, arm, action, roots


def place_character(mesh, roots, action):
    """Scale to TARGET_HEIGHT, feet on z=0, centred on the origin over one walk cycle."""
    scene = bpy.context.scene
    rig = bpy.data.objects.new("Character", None)
    scene.collection.objects.link(rig)
    for r in roots:
        r.parent = rig
        r.matrix_parent_inverse = Matrix.Identity(4)
    f_last = int(math.floor(action.frame_range[1])) - 1
    cycle = list(range(0, max(f_last, 1)))
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    centres = []
    for i in cycle:
        scene.frame_set(scene_frame(i))
        v = world_vertices(mesh)
        lo = np.minimum(lo, v.min(0))
        hi = np.maximum(hi, v.max(0))
        centres.append(0.5 * (v.min(0) + v.max(0)))
    s = TARGET_HEIGHT / (hi[2] - lo[2])
    c = np.mean(centres, axis=0)
    rig.scale = (s, s, s)
    rig.location = (-s * c[0], -s * c[1], -s * lo[2])
    bpy.context.view_layer.update()
    return rig, s, cycle


def opencv_extrinsics(cam):
    """R, t with x_cam = R X + t; OpenCV camera: x right, y down, z forward."""
    m = np.array(cam.matrix_world, dtype=np.float64)
    r_b2w = m[:3, :3]
    # Blender camera axes: +X right, +Y up, looks down -Z. Flip Y and Z.
    R = np.diag([1.0, -1.0, -1.0]) @ r_b2w.T
    t = -R @ m[:3, 3]
    return R, t


def intrinsics(cam, w, h):
    """K for the centre of the top-left pixel at (0, 0): no shift -> c = ((W-1)/2, (H-1)/2)."""
    d = cam.data
    assert d.sensor_fit == "HORIZONTAL" and d.shift_x == 0.0 and d.shift_y == 0.0
    fx = d.lens / d.sensor_width * w
    fy = fx  # square pixels (pixel_aspect 1)
    return np.array([[fx, 0.0, (w - 1) / 2.0], [0.0, fy, (h - 1) / 2.0], [0.0, 0.0, 1.0]])


def make_cameras(args):
    scene = bpy.context.scene
    cams = []
    target = Vector((0.0, 0.0, LOOK_AT_HEIGHT))
    for k in range(args.cameras):
        # cam00 in front of the character (it faces -Y after the import), then
        # counter-clockwise seen from above.
        a = -0.5 * math.pi + 2.0 * math.pi * k / args.cameras
        pos = Vector((args.radius * math.cos(a), args.radius * math.sin(a), args.height))
        data = bpy.data.cameras.new("cam%02d" % k)
        data.sensor_fit = "HORIZONTAL"
        data.sensor_width = SENSOR_WIDTH
        data.clip_start = 0.05
        data.clip_end = 100.0
        cam = bpy.data.objects.new("cam%02d" % k, data)
        scene.collection.objects.link(cam)
        cam.location = pos
        cam.rotation_mode = "QUATERNION"
        cam.rotation_quaternion = (target - pos).to_track_quat("-Z", "Y")
        cams.append(cam)
    bpy.context.view_layer.update()
    return cams


def choose_focal(cams, mesh, frames, w, h):
    """Longest lens (mm, in 0.5 mm steps) that keeps every vertex inside every view with margin."""
    scene = bpy.context.scene
    ext = [opencv_extrinsics(c) for c in cams]
    ax = ay = 0.0
    for i in frames:
        scene.frame_set(scene_frame(i))
        v = world_vertices(mesh)
        for R, t in ext:
            x = v @ R.T + t
            if np.any(x[:, 2] <= 0.1):
                raise RuntimeError("subject behind or too close to a camera")
            ax = max(ax, float(np.max(np.abs(x[:, 0] / x[:, 2]))))
            ay = max(ay, float(np.max(np.abs(x[:, 1] / x[:, 2]))))
    # half image in normalised coordinates: (W/2)/fx = sw/(2f), (H/2)/fx = sw*H/(2 f W)
    f = min(SENSOR_WIDTH / (2.0 * ax), SENSOR_WIDTH * h / (2.0 * w * ay)) / (1.0 + FRAME_MARGIN)
    f = math.floor(f * 2.0) / 2.0
    for c in cams:
        c.data.lens = f
    return f


# --------------------------------------------------------------------------- materials & set

def noise_material(name, col_a, col_b, scale, detail, roughness):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular"].default_value = 0.2
    tc = nt.nodes.new("ShaderNodeTexCoord")
    n1 = nt.nodes.new("ShaderNodeTexNoise")
    n1.inputs["Scale"].default_value = scale
    n1.inputs["Detail"].default_value = detail
    n1.inputs["Roughness"].default_value = 0.55
    n2 = nt.nodes.new("ShaderNodeTexNoise")   # coarse, very low contrast blotches
    n2.inputs["Scale"].default_value = scale * 0.15
    n2.inputs["Detail"].default_value = 1.0
    mix = nt.nodes.new("ShaderNodeMath")
    mix.operation = "MULTIPLY_ADD"
    mix.inputs[1].default_value = 0.6
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position = 0.35
    ramp.color_ramp.elements[0].color = col_a + (1.0,)
    ramp.color_ramp.elements[1].position = 0.75
    ramp.color_ramp.elements[1].color = col_b + (1.0,)
    add = nt.nodes.new("ShaderNodeMath")
    add.operation = "ADD"
    nt.links.new(tc.outputs["Object"], n1.inputs["Vector"])
    nt.links.new(tc.outputs["Object"], n2.inputs["Vector"])
    nt.links.new(n1.outputs["Fac"], mix.inputs[0])
    nt.links.new(n2.outputs["Fac"], add.inputs[0])
    add.inputs[1].default_value = -0.5
    nt.links.new(add.outputs[0], mix.inputs[2])        # fine*0.6 + (coarse - 0.5)
    nt.links.new(mix.outputs[0], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def build_set():
    scene = bpy.context.scene
    objs = []
    # floor: a disc that reaches the backdrop
    bpy.ops.mesh.primitive_circle_add(vertices=96, radius=BACKDROP_RADIUS + 0.05,
                                      fill_type="NGON", location=(0, 0, 0))
    floor = bpy.context.active_object
    floor.name = "Floor"
    floor.data.materials.append(noise_material("FloorMat", (0.15, 0.145, 0.135), (0.21, 0.20, 0.185),
                                               scale=2.5, detail=6.0, roughness=0.75))
    objs.append(floor)
    # backdrop: an open cylinder all around the ring
    bpy.ops.mesh.primitive_cylinder_add(vertices=96, radius=BACKDROP_RADIUS, depth=BACKDROP_HEIGHT,
                                        end_fill_type="NOTHING",
                                        location=(0, 0, BACKDROP_HEIGHT / 2.0))
    wall = bpy.context.active_object
    wall.name = "Backdrop"
    for p in wall.data.polygons:
        p.use_smooth = True
    wall.data.flip_normals()
    wall.data.materials.append(noise_material("BackdropMat", (0.20, 0.24, 0.29), (0.29, 0.33, 0.38),
                                              scale=1.2, detail=4.0, roughness=0.9))
    objs.append(wall)
    # soft lights: two large area lights and a wide overhead one
    lights = []
    for name, loc, size, power in (("KeyLight", (2.0, -1.6, 3.6), 1.6, 420.0),
                                   ("FillLight", (-2.6, 1.4, 3.0), 3.0, 160.0),
                                   ("TopLight", (0.0, 0.0, 4.2), 3.0, 180.0)):
        ld = bpy.data.lights.new(name, "AREA")
        ld.shape = "DISK"
        ld.size = size
        ld.energy = power
        lo = bpy.data.objects.new(name, ld)
        scene.collection.objects.link(lo)
        lo.location = loc
        lo.rotation_mode = "QUATERNION"
        lo.rotation_quaternion = (Vector((0, 0, 0.9)) - Vector(loc)).to_track_quat("-Z", "Y")
        lights.append(lo)
    world = bpy.data.worlds.new("StudioWorld")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (0.55, 0.55, 0.55, 1.0)
    bg.inputs["Strength"].default_value = 0.25
    scene.world = world
    return objs, lights


# --------------------------------------------------------------------------- render setup

def common_render_setup(args):
    scene = bpy.context.scene
    r = scene.render
    r.engine = "CYCLES"
    scene.cycles.device = "CPU"
    r.resolution_x = args.width
    r.resolution_y = args.height_px
    r.resolution_percentage = 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.use_border = False
    r.use_persistent_data = True
    r.use_file_extension = False
    r.dither_intensity = 0.0
    r.use_stamp = False
    for prop in r.bl_rna.properties:          # no date / render time metadata in the files
        if prop.identifier.startswith("use_stamp") and not prop.is_readonly:
            setattr(r, prop.identifier, False)
    c = scene.cycles
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.use_animated_seed = False
    c.caustics_reflective = False
    c.caustics_refractive = False
    c.blur_glossy = 1.0
    c.sample_clamp_indirect = 1.5
    c.max_bounces = 2
    c.diffuse_bounces = 1
    c.glossy_bounces = 1
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 4
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    # compositor graph used only for the mask pass: alpha > 0.5 -> white
    scene.use_nodes = True
    nt = scene.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    rl = nt.nodes.new("CompositorNodeRLayers")
    th = nt.nodes.new("CompositorNodeMath")
    th.operation = "GREATER_THAN"
    th.inputs[1].default_value = 0.5
    comp = nt.nodes.new("CompositorNodeComposite")
    comp.use_alpha = False
    nt.links.new(rl.outputs["Alpha"], th.inputs[0])
    nt.links.new(th.outputs[0], comp.inputs["Image"])


def beauty_mode(args, set_objs, lights, mesh, show_subject=True, samples=None):
    scene = bpy.context.scene
    for o in set_objs + lights:
        o.hide_render = False
    mesh.hide_render = not show_subject
    bpy.context.view_layer.material_override = None
    scene.render.film_transparent = False
    scene.render.use_compositing = False
    scene.render.filter_size = 1.5
    scene.cycles.pixel_filter_type = "BLACKMAN_HARRIS"
    scene.cycles.samples = samples or args.samples
    scene.view_settings.view_transform = "Filmic"


def mask_mode(set_objs, lights, mesh, flat_mat):
    scene = bpy.context.scene
    for o in set_objs + lights:
        o.hide_render = True
    mesh.hide_render = False
    bpy.context.view_layer.material_override = flat_mat
    scene.render.film_transparent = True
    scene.render.use_compositing = True
    # box filter of one pixel: alpha is the covered fraction of the pixel square
    scene.cycles.pixel_filter_type = "BOX"
    scene.render.filter_size = 1.0
    scene.cycles.samples = 64
    scene.view_settings.view_transform = "Standard"


def set_output(fmt, path, **kw):
    s = bpy.context.scene.render.image_settings
    s.file_format = fmt
    if fmt == "JPEG":
        s.color_mode = "RGB"
        s.quality = kw["quality"]
    else:
        s.color_mode = kw.get("color_mode", "RGB")
        s.color_depth = "8"
        s.compression = 90
    bpy.context.scene.render.filepath = path


def strip_metadata(path):
    """Drop the text metadata Blender writes into images (Cycles adds render timings,
    which would make otherwise identical files differ)."""
    with open(path, "rb") as fh:
        data = fh.read()
    out = bytearray()
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        out += data[:8]
        i = 8
        while i < len(data):
            n = struct.unpack(">I", data[i:i + 4])[0]
            chunk = data[i:i + 12 + n]
            if chunk[4:8] not in (b"tEXt", b"zTXt", b"iTXt", b"tIME"):
                out += chunk
            i += 12 + n
    elif data[:2] == b"\xff\xd8":
        out += data[:2]
        i = 2
        while i < len(data):
            if data[i] != 0xFF:
                raise RuntimeError("unexpected JPEG layout in " + path)
            marker = data[i + 1]
            if marker == 0xDA:                  # start of scan: the rest is image data
                out += data[i:]
                break
            n = struct.unpack(">H", data[i + 2:i + 4])[0]
            if marker != 0xFE:                  # COM segments carry the metadata
                out += data[i:i + 2 + n]
            i += 2 + n
    else:
        raise RuntimeError("unknown image format: " + path)
    with open(path, "wb") as fh:
        fh.write(bytes(out))


def render_to(path):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    bpy.context.scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    strip_metadata(path)


# --------------------------------------------------------------------------- scan export

def write_scan(out, mesh, args):
    """scan.obj/.mtl + texture: the evaluated mesh at the first frame, world coordinates."""
    scene = bpy.context.scene
    scene.frame_set(scene_frame(args.frame_range[0]))
    v = world_vertices(mesh)
    me = mesh.data
    uv = me.uv_layers.active
    nl = len(me.loops)
    luv = np.zeros(nl * 2, dtype=np.float32)
    if uv is not None:
        uv.data.foreach_get("uv", luv)
    luv = luv.reshape(nl, 2)
    uniq, loop_vt = np.unique(np.round(luv.astype(np.float64), 6), axis=0, return_inverse=True)
    loop_vt = loop_vt.reshape(-1)
    lv = np.empty(nl, dtype=np.int64)
    me.loops.foreach_get("vertex_index", lv)

    img = None
    mats = [m for m in me.materials if m is not None]
    for m in mats:
        if m.use_nodes:
            for n in m.node_tree.nodes:
                if n.type == "TEX_IMAGE" and n.image is not None:
                    img = n.image
                    break
        if img:
            break
    tex_path = os.path.join(out, TEXTURE_NAME)
    if img is not None:
        if img.packed_file is not None:
            data = bytes(img.packed_file.data)
        else:
            with open(bpy.path.abspath(img.filepath), "rb") as fh:
                data = fh.read()
        with open(tex_path, "wb") as fh:
            fh.write(data)
        # Render from the extracted file, unpacked, so a saved .blend stays small.
        img.filepath = tex_path
        if img.packed_file is not None:
            img.unpack(method="REMOVE")
        img.source = "FILE"
        img.reload()

    lines = ["# MeshCap sample scan: %s at animation frame %d, world coordinates (Z up, metres)"
             % (os.path.basename(args.glb), args.frame_range[0]),
             "# " + args.credit,
             "mtllib scan.mtl", "o scan"]
    lines += ["v %.6f %.6f %.6f" % tuple(p) for p in v]
    lines += ["vt %.6f %.6f" % tuple(t) for t in uniq]
    lines.append("usemtl scan_material")
    lines.append("s 1")
    for p in me.polygons:
        ls = range(p.loop_start, p.loop_start + p.loop_total)
        lines.append("f " + " ".join("%d/%d" % (lv[l] + 1, loop_vt[l] + 1) for l in ls))
    with open(os.path.join(out, "scan.obj"), "w", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
    mtl = ["# MeshCap sample scan material", "newmtl scan_material",
           "Ka 0.000000 0.000000 0.000000", "Kd 1.000000 1.000000 1.000000",
           "Ks 0.000000 0.000000 0.000000", "d 1.000000", "illum 1"]
    if img is not None:
        mtl.append("map_Kd " + TEXTURE_NAME)
    with open(os.path.join(out, "scan.mtl"), "w", newline="\n") as fh:
        fh.write("\n".join(mtl) + "\n")
    return len(v), len(me.polygons), img


# --------------------------------------------------------------------------- main

def main():
    args = parse_args(script_argv())
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    t_start = time.time()

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    mesh, arm, action, roots = import_character(os.path.abspath(args.glb), args.fps, args.action)
    rig, scale, cycle = place_character(mesh, roots, action)
    set_objs, lights = build_set()
    cams = make_cameras(args)
    common_render_setup(args)
    w, h = args.width, args.height_px
    focal = choose_focal(cams, mesh, sorted(set(cycle) | set(args.frame_range)), w, h)
    log("character scale %.5f, lens %.1f mm" % (scale, focal))
    flat = bpy.data.materials.new("MaskFlat")     # cheap shading for the alpha-only mask pass
    flat.use_nodes = True
    flat.node_tree.nodes.remove(flat.node_tree.nodes["Principled BSDF"])
    em = flat.node_tree.nodes.new("ShaderNodeEmission")
    flat.node_tree.links.new(em.outputs[0], flat.node_tree.nodes["Material Output"].inputs[0])

    nv, nf, img = write_scan(out, mesh, args)

    # ground truth vertices + calibration
    frames = list(args.frame_range)
    verts = np.empty((len(frames), nv, 3), dtype=np.float32)
    for j, i in enumerate(frames):
        scene.frame_set(scene_frame(i))
        verts[j] = world_vertices(mesh)
    os.makedirs(os.path.join(out, "ground_truth"), exist_ok=True)
    np.save(os.path.join(out, "ground_truth", "vertices.npy"), verts)
    calib = {"format": "meshcap.calibration.v1", "fps": float(args.fps), "cameras": []}
    for c in cams:
        R, t = opencv_extrinsics(c)
        K = intrinsics(c, w, h)
        calib["cameras"].append({
            "name": c.name, "width": w, "height": h,
            "K": [[float(x) for x in row] for row in K],
            "dist": [0.0, 0.0, 0.0, 0.0, 0.0],
            "R": [[float(x) for x in row] for row in R],
            "t": [float(x) for x in t],
        })
    text = json.dumps(calib, indent=2)
    # one line per matrix row / vector
    text = re.sub(r"\[\s*([-+0-9.eE]+(?:,\s*[-+0-9.eE]+)*)\s*\]",
                  lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]", text)
    with open(os.path.join(out, "calibration.json"), "w", newline="\n") as fh:
        fh.write(text + "\n")
    lo, hi = verts.reshape(-1, 3).min(0), verts.reshape(-1, 3).max(0)
    log("subject over frames %d:%d: min %s max %s" % (frames[0], frames[-1] + 1,
                                                      np.round(lo, 3), np.round(hi, 3)))

    seed0 = (args.seed * 100003) % 2000000000
    # clean plates: empty studio, twice the samples (like an average of plate frames)
    t0, c0 = time.time(), time.process_time()
    beauty_mode(args, set_objs, lights, mesh, show_subject=False, samples=args.samples * 2)
    scene.cycles.seed = seed0
    set_output("PNG", "", color_mode="RGB")
    scene.frame_set(scene_frame(frames[0]))
    for c in cams:
        scene.camera = c
        render_to(os.path.join(out, "backgrounds", c.name + ".png"))
    log("backgrounds: %.1f s (CPU %.1f s)" % (time.time() - t0, time.process_time() - c0))

    # camera frames
    t0, c0 = time.time(), time.process_time()
    beauty_mode(args, set_objs, lights, mesh)
    set_output("JPEG", "", quality=args.jpeg_quality)
    for j, i in enumerate(frames):
        scene.frame_set(scene_frame(i))
        scene.cycles.seed = seed0 + 1 + j    # fresh noise every frame, like a sensor
        for c in cams:
            scene.camera = c
            render_to(os.path.join(out, "cameras", c.name, "%06d.jpg" % j))
        log("frame %d/%d  %.1f s" % (j + 1, len(frames), time.time() - t0))
    log("camera frames: %.1f s (CPU %.1f s)" % (time.time() - t0, time.process_time() - c0))

    # exact silhouettes
    t0, c0 = time.time(), time.process_time()
    mask_mode(set_objs, lights, mesh, flat)
    scene.cycles.seed = seed0
    set_output("PNG", "", color_mode="BW")
    for j, i in enumerate(frames):
        scene.frame_set(scene_frame(i))
        for c in cams:
            scene.camera = c
            render_to(os.path.join(out, "ground_truth", "masks", c.name, "%06d.png" % j))
    log("masks: %.1f s (CPU %.1f s)" % (time.time() - t0, time.process_time() - c0))

    if args.save_blend:
        path = os.path.abspath(args.save_blend)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        beauty_mode(args, set_objs, lights, mesh)
        set_output("JPEG", "", quality=args.jpeg_quality)
        scene.camera = cams[0]
        scene.frame_start = scene_frame(frames[0])
        scene.frame_end = scene_frame(frames[-1])
        scene.frame_set(scene_frame(frames[0]))
        scene.render.filepath = "//render/"
        scene.render.use_file_extension = True
        if img is not None:
            rel = os.path.relpath(os.path.join(out, TEXTURE_NAME), os.path.dirname(path))
            img.filepath = "//" + rel.replace(os.sep, "/")
        bpy.ops.wm.save_as_mainfile(filepath=path, compress=True, relative_remap=False)
        log("saved " + path)
    log("done in %.1f s -> %s" % (time.time() - t_start, out))


if __name__ == "__main__":
    main()
