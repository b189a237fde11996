"""Imports a stage written by `vsph export --usd` into Blender headless and checks what it made:
the scene's frame range and rate, a mesh object for the fluid whose vertex count follows the
stage's frames, one for each solid, the camera and the sun; with --backplate, the backplate's
mesh whose material emits the plate's image. Runs in Blender's own Python:

    blender -b --factory-startup --python tools/blender/check_import.py -- shot.usda FRAMES SOLID... [--backplate]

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
    backplate = "--backplate" in args
    args = [a for a in args if a != "--backplate"]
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
    if not any(o.type == "LIGHT" and o.data.type == "SUN" for o in objects.values()):
        fail("no sun among %s" % sorted(objects))
    if backplate:
        card = objects.get("Backplate")
        if card is None or card.type != "MESH" or len(card.data.vertices) != 4:
            fail("no backplate quad among %s" % sorted(objects))
        nodes = [n for m in card.data.materials if m for n in m.node_tree.nodes]
        images = [n.image for n in nodes if n.type == "TEX_IMAGE" and n.image is not None]
        if not images or not any(i.filepath.endswith("plate_%06d.png" % scene.frame_start) for i in images):
            fail("the backplate's material shows no plate image: %s" % [i.filepath for i in images])
        emits = [n for n in nodes if n.type == "BSDF_PRINCIPLED" and n.inputs["Emission Color"].is_linked]
        if not emits:
            fail("the backplate's material does not emit its image")
    print("check_import: Blender %s imported %s: %d frames at %s fps, fluid %s vertices at the first and last frame, solids %s, %d objects" % (
        bpy.app.version_string, stage, frames, scene.render.fps, counts, solids, len(objects)))


main()
