# Imports a BVH with Blender's stock importer and writes where Blender puts every joint at every
# frame, as JSON (metres, Blender's Z-up axes), for the export test of reenact's BVH writer; with
# --render FRAME PNG it also renders that frame (bones as cylinders, joints as spheres, Cycles on
# the CPU: headless Blender has no OpenGL for its viewport renderers).
#
#   blender -b --factory-startup --python scripts/blender/bvh_heads.py -- IN.bvh OUT.json \
#       [--scale 0.01] [--up y|z] [--render 40 frame.png]
#
# --scale: metres per file unit (0.01 for cm); --up: the file's up axis (y: Blender's default
# import, forward -Z up Y; z: forward Y up Z, the file already in Blender's axes).
import builtins
import json
import sys

import bpy
from mathutils import Vector


def parse(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    if len(args) < 2:
        raise SystemExit("usage: blender -b --python bvh_heads.py -- IN.bvh OUT.json [--scale S] [--up y|z] "
                         "[--render FRAME PNG]")
    opts = {"bvh": args[0], "json": args[1], "scale": 1.0, "up": "y", "render": None}
    k = 2
    while k < len(args):
        if args[k] == "--scale":
            opts["scale"] = float(args[k + 1]); k += 2
        elif args[k] == "--up":
            opts["up"] = args[k + 1]; k += 2
        elif args[k] == "--render":
            opts["render"] = (int(args[k + 1]), args[k + 2]); k += 3
        else:
            raise SystemExit("unknown argument " + args[k])
    return opts


def bone_world(arm, frame):
    bpy.context.scene.frame_set(frame)
    return {pb.name: (arm.matrix_world @ pb.head, arm.matrix_world @ pb.tail) for pb in arm.pose.bones}


def render(arm, frame, path):
    scene = bpy.context.scene
    for obj in list(scene.objects):
        if obj is not arm:
            bpy.data.objects.remove(obj, do_unlink=True)
    bones = bone_world(arm, frame)
    mat = bpy.data.materials.new("bone")
    mat.diffuse_color = (0.9, 0.55, 0.2, 1.0)
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.9, 0.55, 0.2, 1.0)
    lo = Vector((1e9, 1e9, 1e9)); hi = -lo
    for head, tail in bones.values():
        for p in (head, tail):
            lo = Vector(map(min, lo, p)); hi = Vector(map(max, hi, p))
    size = max(hi.z - lo.z, 0.5)
    for name, (head, tail) in bones.items():
        d = tail - head
        if d.length > 1e-4:
            bpy.ops.mesh.primitive_cylinder_add(radius=0.012 * size, depth=d.length, location=(head + tail) / 2)
            cyl = bpy.context.object
            cyl.rotation_mode = "QUATERNION"
            cyl.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(d.normalized())
            cyl.data.materials.append(mat)
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.02 * size, location=head)
        bpy.context.object.data.materials.append(mat)
    centre = (lo + hi) / 2
    height = size
    # A camera in front (Blender's front view looks along +Y), framing the body.
    bpy.ops.object.camera_add(location=(centre.x, centre.y - 2.6 * height, centre.z), rotation=(1.5708, 0, 0))
    scene.camera = bpy.context.object
    scene.camera.data.lens = 50
    bpy.ops.object.light_add(type="SUN", location=(0, -5, 5), rotation=(0.8, 0, 0.3))
    bpy.context.object.data.energy = 4.0
    scene.world = bpy.data.worlds.new("w")
    scene.world.color = (0.35, 0.35, 0.35)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False  # Debian builds Cycles without OpenImageDenoise
    scene.render.resolution_x, scene.render.resolution_y = 360, 480
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def python311_open_shim():
    """Debian 12's Blender 3.4.1 runs on Python 3.11, where its BVH importer's open(path, 'rU')
    fails ('U' was removed from Python; Blender 3.5 dropped it). Only that mode is rewritten; the
    importer itself runs unchanged."""
    stock_open = builtins.open

    def open_compat(file, mode="r", *args, **kwargs):
        return stock_open(file, "r" if mode == "rU" else mode, *args, **kwargs)

    builtins.open = open_compat


def main():
    opts = parse(sys.argv)
    python311_open_shim()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    forward, up = ("-Z", "Y") if opts["up"] == "y" else ("Y", "Z")
    bpy.ops.import_anim.bvh(filepath=opts["bvh"], global_scale=opts["scale"], frame_start=1, use_fps_scale=False,
                            update_scene_fps=True, update_scene_duration=True, rotate_mode="NATIVE",
                            axis_forward=forward, axis_up=up)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    first, last = (int(round(f)) for f in arm.animation_data.action.frame_range)
    names = [pb.name for pb in arm.pose.bones]
    frames = []
    for f in range(first, last + 1):
        bones = bone_world(arm, f)
        frames.append([list(bones[n][0]) for n in names])
    # Leaf bones end at their End Site: their tails, for the joints the reader names "<name>_end".
    leaves = [pb.name for pb in arm.pose.bones if not pb.children]
    with open(opts["json"], "w") as out:
        json.dump({"bvh": opts["bvh"], "blender": bpy.app.version_string, "first_frame": first,
                   "fps": bpy.context.scene.render.fps / bpy.context.scene.render.fps_base,
                   "joints": names, "leaves": leaves, "heads": frames}, out)
    if opts["render"]:
        render(arm, opts["render"][0], opts["render"][1])


main()
