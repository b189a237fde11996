"""Renders a stage written by `vsph export --usd` with Blender's Cycles through the stage's
camera: the water as a clear refracting material (transmission, IOR 1.33) whose colour, absorbed
with depth, is the clip's own (the mean colour of the frame's video texture beside the stage),
or, with `--water-look video`, the water wearing the clip's frame at its `st` (emitted as
filmed under a clear Fresnel coat, as the preview's), each solid in its recorded colour, the spray as foam-white drops, the stage's sun (`/World/Sun`,
the light the reconstruction found) and a sky, and, under a plate camera, the clip's plate on
the stage's backplate card (`/World/Backplate`), seen by the camera and through the water but
casting no shadow, so that the frame composites over the footage. Runs in Blender's Python:

    blender -b --factory-startup --python tools/blender/render.py -- shot.usda OUT_DIR \
        [--frame N] [--size W H] [--samples S] [--water R G B] [--water-look clear|video]
        [--sun-slant DEG --sun-tilt DEG]

or with Blender as a Python module (`pip install bpy`): python3 tools/blender/render.py shot.usda
OUT_DIR … Writes OUT_DIR/cycles_<frame:06>.png.
"""
import argparse
import math
import os
import sys

import bpy


def linear(c):
    """An sRGB-encoded channel in [0, 1] as linear light."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def frame_file(stage, prefix, frame):
    """The stage's video folder's `<prefix>_<frame>.png`, or None."""
    stem = os.path.splitext(os.path.abspath(stage))[0]
    path = "%s-video/%s_%06d.png" % (stem, prefix, frame)
    return path if os.path.isfile(path) else None


def mean_colour(path):
    """The mean linear colour of an image file (its pixels as stored, sRGB-encoded)."""
    image = bpy.data.images.load(path)
    px = image.pixels[:]
    n = len(px) // 4
    mean = [sum(px[k::4]) / n for k in range(3)]
    bpy.data.images.remove(image)
    return [linear(c) for c in mean]


def material(name):
    """A new material with its node tree (always on in Blender 5; switched on before it)."""
    m = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        m.use_nodes = True
    return m


def water_material(colour):
    m = material("Water")
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["IOR"].default_value = 1.33
    bsdf.inputs["Roughness"].default_value = 0.05
    absorb = m.node_tree.nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (*colour, 1.0)
    absorb.inputs["Density"].default_value = 0.05
    m.node_tree.links.new(absorb.outputs["Volume"], m.node_tree.nodes["Material Output"].inputs["Volume"])
    return m


def emitted_image(name, path, uv_map=None):
    """A material (without a surface yet) and its Emission node showing the image file `path`
    as it is (no light changes it), read at the mesh's `uv_map` (default: its first)."""
    m = material(name)
    nodes, links = m.node_tree.nodes, m.node_tree.links
    nodes.remove(nodes["Principled BSDF"])
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = bpy.data.images.load(path)
    texture.extension = "EXTEND"
    if uv_map is not None:
        uv = nodes.new("ShaderNodeUVMap")
        uv.uv_map = uv_map
        links.new(uv.outputs["UV"], texture.inputs["Vector"])
    emit = nodes.new("ShaderNodeEmission")
    links.new(texture.outputs["Color"], emit.inputs["Color"])
    return m, emit


def video_water_material(path):
    """The water wearing the clip (`--water-look video`): the frame's own colours emitted as they
    are, so that the water keeps the clip's look as the preview's does, plus a glossy coat
    weighted by Fresnel's reflectance that sees the sun and the solids only (the clip already
    holds the sky's reflection; `main` hides the sky and the backplate from glossy rays)."""
    m, emit = emitted_image("VideoWater", path, uv_map="st")
    nodes, links = m.node_tree.nodes, m.node_tree.links
    gloss = nodes.new("ShaderNodeBsdfGlossy")
    gloss.inputs["Roughness"].default_value = 0.05
    fresnel = nodes.new("ShaderNodeFresnel")
    fresnel.inputs["IOR"].default_value = 1.33
    black = nodes.new("ShaderNodeEmission")
    black.inputs["Strength"].default_value = 0.0
    coat = nodes.new("ShaderNodeMixShader")
    links.new(fresnel.outputs["Fac"], coat.inputs["Fac"])
    links.new(black.outputs["Emission"], coat.inputs[1])
    links.new(gloss.outputs["BSDF"], coat.inputs[2])
    add = nodes.new("ShaderNodeAddShader")
    links.new(emit.outputs["Emission"], add.inputs[0])
    links.new(coat.outputs["Shader"], add.inputs[1])
    links.new(add.outputs["Shader"], nodes["Material Output"].inputs["Surface"])
    return m


def plate_material(path):
    """The plate as it was filmed."""
    m, emit = emitted_image("Plate", path)
    m.node_tree.links.new(emit.outputs["Emission"], m.node_tree.nodes["Material Output"].inputs["Surface"])
    return m


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(prog="render.py")
    ap.add_argument("stage")
    ap.add_argument("out")
    ap.add_argument("--frame", type=int, default=None, help="default: the stage's last frame")
    ap.add_argument("--size", type=int, nargs=2, default=[352, 288])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--sun-slant", type=float, default=None,
                    help="in place of the stage's sun: the sun's angle from straight down [deg]")
    ap.add_argument("--sun-tilt", type=float, default=250.0, help="with --sun-slant: its azimuth in the x-y plane [deg]")
    ap.add_argument("--water", type=float, nargs=3, default=None,
                    help="the water's colour (linear RGB); default the clip's mean colour at the frame")
    ap.add_argument("--water-look", choices=["clear", "video"], default="clear",
                    help="clear refracting water, or the water wearing the clip's frame (as the preview's)")
    a = ap.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if bpy.ops.wm.usd_import(filepath=os.path.abspath(a.stage)) != {"FINISHED"}:
        sys.exit("render.py: the stage did not import")
    scene = bpy.context.scene
    scene.frame_set(scene.frame_end if a.frame is None else a.frame)
    frame = scene.frame_current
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
    # The colours as given (Blender's default view transform greys a sky blue and the plate).
    scene.view_settings.view_transform = "Standard"

    video = frame_file(a.stage, "frame", frame)
    colour = a.water or (mean_colour(video) if video else [0.55, 0.75, 0.78])
    if a.water_look == "video":
        if video is None:
            sys.exit("render.py: --water-look video needs the stage's video frames beside it (%s)" % a.stage)
        water = video_water_material(video)
    else:
        water = water_material(colour)
    plate = frame_file(a.stage, "plate", frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for o in list(bpy.data.objects):
        if o.type == "POINTCLOUD":
            # Cycles 5.0 fails allocating for a point cloud without points: a frame without
            # spray leaves it out.
            if len(o.evaluated_get(depsgraph).data.points) == 0:
                bpy.data.objects.remove(o)
                continue
            foam = material("Spray")
            foam.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.9, 0.93, 0.95, 1.0)
            foam.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.4
            o.data.materials.clear()
            o.data.materials.append(foam)
        if o.type != "MESH":
            continue
        if o.name == "Fluid":
            o.data.materials.clear()
            o.data.materials.append(water)
        elif o.name == "Backplate":
            o.data.materials.clear()
            if plate is None:
                bpy.data.objects.remove(o)
                continue
            o.data.materials.append(plate_material(plate))
            # Seen by the camera, through the water and (clear water) in its reflections; no
            # shadow on it.
            o.visible_shadow = False
            o.visible_diffuse = False
            o.visible_glossy = a.water_look == "clear"
        else:
            # A solid: its recorded display colour.
            colour_attr = o.data.attributes.get("displayColor")
            solid = material(o.name + "_solid")
            rgb = (0.6, 0.45, 0.3)
            if colour_attr is not None and len(colour_attr.data):
                rgb = tuple(colour_attr.data[0].color[:3])
            solid.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*rgb, 1.0)
            o.data.materials.clear()
            o.data.materials.append(solid)

    # A sky, and the stage's sun (the light the reconstruction used) or the one asked for.
    world = bpy.data.worlds.new("Sky")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.55, 0.7, 0.9, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world = world
    if a.water_look == "video":
        world.cycles_visibility.glossy = False
    suns = [o for o in bpy.data.objects if o.type == "LIGHT" and o.data.type == "SUN"]
    if a.sun_slant is not None or not suns:
        for o in suns:
            bpy.data.objects.remove(o)
        sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", type="SUN"))
        slant, tilt = math.radians(40.0 if a.sun_slant is None else a.sun_slant), math.radians(a.sun_tilt)
        # A sun light shines along its −z: rotate −z onto the direction from the sun.
        sun.rotation_euler = (slant, 0.0, tilt + math.pi / 2)
        scene.collection.objects.link(sun)
        suns = [sun]
    suns[0].data.energy = 3.0

    os.makedirs(a.out, exist_ok=True)
    scene.render.filepath = os.path.join(os.path.abspath(a.out), "cycles_%06d.png" % frame)
    bpy.ops.render.render(write_still=True)
    print("render.py: wrote %s (frame %d, water %s, %s)" % (
        scene.render.filepath, frame, ", ".join("%.3f" % c for c in colour),
        "over the plate" if plate else "no plate"))


main()
