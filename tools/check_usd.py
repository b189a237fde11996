#!/usr/bin/env python3
"""Opens a stage written by `vsph export --usd` with Pixar's own USD library (`pip install
usd-core`) and checks it: the stage's frame range, rate and units; the fluid mesh's time
samples (points, topology, normals, extent: indices within the points, the extent the points'
bounds); each solid's transform samples and its mesh; the camera's field of view and aim; with
--textured, the video's material bound to the water, its per-vertex `st` on every frame within
the frame (a pixel's margin) and its texture file, time-sampled, an existing PNG each frame;
with --sun PS QS, the distant light shining from eq. 1's light (P_s, Q_s); with --backplate,
the plate's card filling the camera's view behind all the water, emitting the plate's frames.
Exits 0 and prints a summary line when the stage is sound, 1 naming the first problem.

    python3 tools/check_usd.py shot.usda --frames N --solids NAME [NAME ...] --metres-per-unit M \
        --fov DEG --look-at X Y Z [--textured] [--sun PS QS] [--backplate]
"""
import argparse
import os
import sys

from pxr import Gf, Usd, UsdGeom, UsdLux, UsdShade


def fail(msg):
    print("check_usd: " + msg)
    sys.exit(1)


def check_frames(stage, material, times):
    """The texture of `material` is time-sampled on `times`, each file an existing one."""
    file = UsdShade.Shader.Get(stage, material + "/Texture").GetInput("file")
    if not file or file.GetAttr().GetTimeSamples() != times:
        fail("the texture of %s is not sampled on the water's frames" % material)
    for t in times:
        path = file.Get(t).resolvedPath
        if not path or not os.path.isfile(path):
            fail("frame %s: the texture %s does not resolve to a file" % (t, file.Get(t)))


def bound_surface(prim, material):
    """The preview surface of `material`, which `prim` is bound to."""
    bound, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not bound or bound.GetPath() != material:
        fail("%s is not bound to %s" % (prim.GetPath(), material))
    surface, _, _ = bound.ComputeSurfaceSource()
    if not surface or surface.GetIdAttr().Get() != "UsdPreviewSurface":
        fail("%s has no preview surface" % material)
    return surface


def check_sun(stage, ps, qs):
    sun = UsdLux.DistantLight.Get(stage, "/World/Sun")
    if not sun:
        fail("no /World/Sun distant light")
    # A distant light shines along its −z; eq. 1's light lies along (−P_s, Q_s, 1) in the world.
    shines = UsdGeom.Xformable(sun.GetPrim()).ComputeLocalToWorldTransform(0).TransformDir(Gf.Vec3d(0, 0, -1))
    toward = Gf.Vec3d(-ps, qs, 1).GetNormalized()
    if Gf.Dot(shines.GetNormalized(), -toward) < 1 - 1e-6:
        fail("the sun shines along %s, not from %s" % (shines, toward))


def check_backplate(stage, gf, fluid, times):
    card = UsdGeom.Mesh.Get(stage, "/World/Backplate")
    if not card:
        fail("no /World/Backplate")
    corners = card.GetPointsAttr().Get()
    if len(corners) != 4 or list(card.GetFaceVertexCountsAttr().Get()) != [4]:
        fail("the backplate is not one quad")
    view, projection = gf.frustum.ComputeViewMatrix(), gf.frustum.ComputeProjectionMatrix()
    expected = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    st = list(UsdGeom.PrimvarsAPI(card.GetPrim()).GetPrimvar("st").Get())
    for p, (x, y), uv in zip(corners, expected, st):
        ndc = projection.Transform(view.Transform(Gf.Vec3d(p)))
        if abs(ndc[0] - x) > 1e-4 or abs(ndc[1] - y) > 1e-4:
            fail("the backplate's corner %s is seen at %s, not at the view's corner %s" % (p, ndc, (x, y)))
        if (uv[0], uv[1]) != ((x + 1) / 2, (y + 1) / 2):
            fail("the backplate's corner %s has st %s" % (p, uv))
    # Every point of the water is nearer the camera than the card.
    forward = gf.frustum.ComputeViewDirection()
    eye = gf.frustum.GetPosition()
    card_depth = Gf.Dot(Gf.Vec3d(corners[0]) - eye, forward)
    water_depth = max(Gf.Dot(Gf.Vec3d(p) - eye, forward) for t in times for p in fluid.GetPointsAttr().Get(t))
    if water_depth >= card_depth:
        fail("the water reaches %s along the view, behind the backplate at %s" % (water_depth, card_depth))
    if gf.clippingRange.max <= card_depth:
        fail("the camera clips at %s, before the backplate" % gf.clippingRange.max)
    surface = bound_surface(card.GetPrim(), "/World/Looks/Plate")
    if not surface.GetInput("emissiveColor").HasConnectedSource():
        fail("the backplate's surface does not emit its texture")
    check_frames(stage, "/World/Looks/Plate", times)


def check_texture(stage, fluid, times):
    bound_surface(fluid.GetPrim(), "/World/Looks/Video")
    st = UsdGeom.PrimvarsAPI(fluid.GetPrim()).GetPrimvar("st")
    if not st or st.GetInterpolation() != UsdGeom.Tokens.vertex or st.GetAttr().GetTimeSamples() != times:
        fail("the water's st is not per vertex on every frame")
    for t in times:
        uv = st.Get(t)
        if len(uv) != len(fluid.GetPointsAttr().Get(t)):
            fail("frame %s: %d st for %d points" % (t, len(uv), len(fluid.GetPointsAttr().Get(t))))
        if any(c < -0.1 or c > 1.1 for v in uv for c in v):
            fail("frame %s: st beyond the video frame" % t)
    check_frames(stage, "/World/Looks/Video", times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("stage")
    ap.add_argument("--frames", type=int, required=True)
    ap.add_argument("--solids", nargs="*", default=[])
    ap.add_argument("--metres-per-unit", type=float, required=True)
    ap.add_argument("--fps", type=float, default=25.0)
    ap.add_argument("--fov", type=float, required=True, help="the render camera's vertical field of view [deg]")
    ap.add_argument("--look-at", type=float, nargs=3, required=True, help="the point the camera looks at")
    ap.add_argument("--textured", action="store_true", help="the water carries the video's frames")
    ap.add_argument("--sun", type=float, nargs=2, metavar=("PS", "QS"), help="the light of eq. 1 the sun shines from")
    ap.add_argument("--backplate", action="store_true", help="the plate's frames stand behind the water")
    a = ap.parse_args()
    stage = Usd.Stage.Open(a.stage)
    if stage is None:
        fail("the stage does not open")
    if UsdGeom.GetStageUpAxis(stage) != UsdGeom.Tokens.z:
        fail("up axis %s" % UsdGeom.GetStageUpAxis(stage))
    if abs(UsdGeom.GetStageMetersPerUnit(stage) - a.metres_per_unit) > 1e-12:
        fail("metres per unit %s" % UsdGeom.GetStageMetersPerUnit(stage))
    if stage.GetTimeCodesPerSecond() != a.fps or stage.GetFramesPerSecond() != a.fps:
        fail("rate %s / %s" % (stage.GetTimeCodesPerSecond(), stage.GetFramesPerSecond()))
    camera = UsdGeom.Camera.Get(stage, "/World/Camera")
    if not camera:
        fail("no /World/Camera")
    gf = camera.GetCamera(Usd.TimeCode.Default())
    if abs(gf.GetFieldOfView(Gf.Camera.FOVVertical) - a.fov) > 1e-3:
        fail("the camera's vertical field of view is %s" % gf.GetFieldOfView(Gf.Camera.FOVVertical))
    eye = gf.frustum.GetPosition()
    to_target = (Gf.Vec3d(*a.look_at) - eye).GetNormalized()
    if Gf.Dot(gf.frustum.ComputeViewDirection(), to_target) < 1 - 1e-6:
        fail("the camera at %s looks along %s, not at %s" % (eye, gf.frustum.ComputeViewDirection(), a.look_at))
    fluid = UsdGeom.Mesh.Get(stage, "/World/Fluid")
    if not fluid:
        fail("no /World/Fluid mesh")
    times = fluid.GetPointsAttr().GetTimeSamples()
    if len(times) != a.frames:
        fail("%d time samples of the fluid's points, %d frames expected" % (len(times), a.frames))
    if stage.GetStartTimeCode() != times[0] or stage.GetEndTimeCode() != times[-1]:
        fail("the frame range %s-%s against samples %s-%s" % (stage.GetStartTimeCode(), stage.GetEndTimeCode(), times[0], times[-1]))
    for attr in (fluid.GetFaceVertexCountsAttr(), fluid.GetFaceVertexIndicesAttr(), fluid.GetNormalsAttr(), fluid.GetExtentAttr()):
        if attr.GetTimeSamples() != times:
            fail("%s is not sampled on the points' frames" % attr.GetName())
    vertices = 0
    for t in times:
        pts = fluid.GetPointsAttr().Get(t)
        counts = fluid.GetFaceVertexCountsAttr().Get(t)
        idx = fluid.GetFaceVertexIndicesAttr().Get(t)
        normals = fluid.GetNormalsAttr().Get(t)
        lo, hi = fluid.GetExtentAttr().Get(t)
        if len(pts) == 0 or len(normals) != len(pts):
            fail("frame %s: %d points, %d normals" % (t, len(pts), len(normals)))
        if sum(counts) != len(idx) or any(c != 3 for c in counts) or max(idx) >= len(pts) or min(idx) < 0:
            fail("frame %s: the topology does not index its %d points" % (t, len(pts)))
        bounds = UsdGeom.PointBased.ComputeExtent(pts)
        if any(abs(bounds[0][k] - lo[k]) > 1e-4 or abs(bounds[1][k] - hi[k]) > 1e-4 for k in range(3)):
            fail("frame %s: extent %s %s, points within %s %s" % (t, lo, hi, bounds[0], bounds[1]))
        vertices += len(pts)
    if a.textured:
        check_texture(stage, fluid, times)
    if a.sun:
        check_sun(stage, *a.sun)
    if a.backplate:
        check_backplate(stage, gf, fluid, times)
    spray = UsdGeom.Points.Get(stage, "/World/Spray")
    if not spray:
        fail("no /World/Spray points")
    if spray.GetPointsAttr().GetTimeSamples() != times:
        fail("the spray is sampled at %s, not on the fluid's frames" % spray.GetPointsAttr().GetTimeSamples())
    if spray.GetWidthsInterpolation() != UsdGeom.Tokens.constant or len(spray.GetWidthsAttr().Get()) != 1:
        fail("the spray's widths are not one constant width")
    drops = sum(len(spray.GetPointsAttr().Get(t)) for t in times)
    for name in a.solids:
        xf = UsdGeom.Xform.Get(stage, "/World/Solids/" + name)
        mesh = UsdGeom.Mesh.Get(stage, "/World/Solids/%s/%s" % (name, name))
        if not xf or not mesh:
            fail("no solid %s" % name)
        ops = [op.GetOpName() for op in xf.GetOrderedXformOps()]
        if ops != ["xformOp:translate", "xformOp:orient"]:
            fail("%s: transform operations %s" % (name, ops))
        samples = xf.GetOrderedXformOps()[0].GetAttr().GetTimeSamples()
        if not samples:
            fail("%s: no transform samples" % name)
        # The mesh in the world at each sample is centred near the solid's translate.
        for t in samples:
            world = xf.ComputeLocalToWorldTransform(t)
            pts = mesh.GetPointsAttr().Get()
            centre = sum((world.Transform(Gf.Vec3d(p)) for p in pts), Gf.Vec3d(0, 0, 0)) / len(pts)
            translate = xf.GetOrderedXformOps()[0].Get(t)
            if (centre - translate).GetLength() > 0.5 * (Gf.Vec3d(*mesh.GetExtentAttr().Get()[1]) - Gf.Vec3d(*mesh.GetExtentAttr().Get()[0])).GetLength():
                fail("%s at %s: the mesh's centre %s is far from the translate %s" % (name, t, centre, translate))
    print("check_usd: %s opens in pxr %s: %d frames (%d fluid vertices, %d spray points in all), solids %s" % (
        a.stage, ".".join(map(str, Usd.GetVersion())), len(times), vertices, drops, a.solids))


if __name__ == "__main__":
    main()
