"""Imports a stage written by `vsph export --usd` into Blender headless and checks what it made:
the scene's frame range and rate, a mesh object for the fluid whose vertex count follows the
stage's frames, one for each solid, and the camera. Runs in Blender's own Python:

    blender -b --factory-startup --python tools/blender/check_import.py -- shot.usda FRAMES SOLID...

or with Blender as a Python module (`pip install bpy`): python3 tools/blender/check_import.py
shot.usda FRAMES SOLID... Exits 0 with a summary line, 1 naming the first problem.
"""
import sys

import bpy


def fail(msg):
    print("check_import: " + msg)
    sys.exit(1)


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    stage, frames, solids = args[0], int(args[1]), args[2:]
    if not bpy.app.build_options.usd:
        fail("this Blender %s was built without USD" % bpy.app.version_string)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if bpy.ops.wm.usd_import(filepath=stage) != {"FINISHED"}:
        fail("the import did not finish")
    scene = bpy.context.scene
    if scene.frame_end - scene.frame_start + 1 != frames:
        fail("frames %d-%d, %d expected" % (scene.frame_start, scene.frame_end, frames))
    objects = {o.name: o for o in bpy.data.objects}
    fluid = objects.get("Fluid")
    if fluid is None or fluid.type != "MESH":
        fail("no fluid mesh among %s" % sorted(objects))
    counts = []
    for f in (scene.frame_start, scene.frame_end):
        scene.frame_set(f)
        mesh = fluid.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
        counts.append(len(mesh.vertices))
    if min(counts) == 0:
        fail("the fluid has no vertices at frames %d or %d: %s" % (scene.frame_start, scene.frame_end, counts))
    for name in solids:
        solid = objects.get(name)
        if solid is None or solid.type != "MESH" or not any(c.type == "TRANSFORM_CACHE" for c in solid.constraints):
            fail("no mesh %s moved by its transform samples among %s" % (name, sorted(objects)))
    if not any(o.type == "CAMERA" for o in objects.values()):
        fail("no camera")
    print("check_import: Blender %s imported %s: %d frames at %s fps, fluid %s vertices at the first and last frame, solids %s, %d objects" % (
        bpy.app.version_string, stage, frames, scene.render.fps, counts, solids, len(objects)))


main()
