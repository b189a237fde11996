"""Renders a stage written by `vsph export --usd` with Blender's Cycles: the water as a clear
refracting material (transmission, IOR 1.33, its colour absorbed with depth), each solid in its
recorded colour, a sky and a sun, through the stage's camera. Runs in Blender's Python:

    blender -b --factory-startup --python tools/blender/render.py -- shot.usda OUT_DIR \
        [--frame N] [--size W H] [--samples S] [--sun-slant DEG] [--sun-tilt DEG]

or with Blender as a Python module (`pip install bpy`): python3 tools/blender/render.py shot.usda
OUT_DIR … Writes OUT_DIR/cycles_<frame:06>.png.
"""
import argparse
import math
import os
import sys

import bpy


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(prog="render.py")
    ap.add_argument("stage")
    ap.add_argument("out")
    ap.add_argument("--frame", type=int, default=None, help="default: the stage's last frame")
    ap.add_argument("--size", type=int, nargs=2, default=[352, 288])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--sun-slant", type=float, default=40.0, help="the sun's angle from straight down [deg]")
    ap.add_argument("--sun-tilt", type=float, default=250.0, help="the sun's azimuth in the stage's x-y plane [deg]")
    ap.add_argument("--water", type=float, nargs=3, default=[0.55, 0.75, 0.78], help="the water's colour (linear RGB)")
    a = ap.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if bpy.ops.wm.usd_import(filepath=os.path.abspath(a.stage)) != {"FINISHED"}:
        sys.exit("render.py: the stage did not import")
    scene = bpy.context.scene
    scene.frame_set(scene.frame_end if a.frame is None else a.frame)
    cameras = [o for o in bpy.data.objects if o.type == "CAMERA"]
    if not cameras:
        sys.exit("render.py: the stage has no camera")
    scene.camera = cameras[0]
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = a.samples
    scene.render.resolution_x, scene.render.resolution_y = a.size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    # The colours as given (Blender's default Filmic view greys a sky blue).
    scene.view_settings.view_transform = "Standard"

    # The water: clear, refracting, its colour by volume absorption.
    water = bpy.data.materials.new("Water")
    water.use_nodes = True
    bsdf = water.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*a.water, 1.0)
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = 1.33
    bsdf.inputs["Roughness"].default_value = 0.05
    absorb = water.node_tree.nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (*a.water, 1.0)
    absorb.inputs["Density"].default_value = 0.05
    out = water.node_tree.nodes["Material Output"]
    water.node_tree.links.new(absorb.outputs["Volume"], out.inputs["Volume"])
    for o in bpy.data.objects:
        if o.type != "MESH":
            continue
        if o.name == "Fluid":
            o.data.materials.clear()
            o.data.materials.append(water)
        else:
            # A solid: its recorded display colour.
            colour = o.data.attributes.get("displayColor")
            solid = bpy.data.materials.new(o.name + "_solid")
            solid.use_nodes = True
            rgb = (0.6, 0.45, 0.3)
            if colour is not None and len(colour.data):
                rgb = tuple(colour.data[0].color[:3])
            solid.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*rgb, 1.0)
            o.data.materials.clear()
            o.data.materials.append(solid)

    # A sky and a sun.
    world = bpy.data.worlds.new("Sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.55, 0.7, 0.9, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world = world
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", type="SUN"))
    sun.data.energy = 3.0
    slant, tilt = math.radians(a.sun_slant), math.radians(a.sun_tilt)
    # A sun light shines along its −z: rotate −z onto the direction from the sun.
    sun.rotation_euler = (slant, 0.0, tilt + math.pi / 2)
    scene.collection.objects.link(sun)

    os.makedirs(a.out, exist_ok=True)
    scene.render.filepath = os.path.join(os.path.abspath(a.out), "cycles_%06d.png" % scene.frame_current)
    bpy.ops.render.render(write_still=True)
    print("render.py: wrote", scene.render.filepath)


main()
