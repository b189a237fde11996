//! USD export (`vsph export RUN.mcap --usd shot.usda`): a recording's surfaces as one USD stage
//! in its text form (USDA 1.0), as Blender, Houdini and usdview open it. The stage holds:
//!
//! - `/World/Fluid`, a `Mesh` whose points, topology (`faceVertexCounts`, `faceVertexIndices`),
//!   normals and extent are time-sampled, one sample a frame of `/mesh/fluid`;
//! - `/World/Solids/<name>`, an `Xform` time-sampled from `/sph/solid/<name>` (translate, then
//!   orient) over one `Mesh` of the same name in the solid's own frame (its first `/mesh/solid/<name>` taken back
//!   through that frame's pose), so that a solid is not re-meshed per frame; a solid that enters
//!   later is `invisible` until its first pose;
//! - `/World/Looks/Video`, with `--usd` beside a recording of the input video: a preview
//!   surface whose colour is the video frame of each time (`<stage>-video/frame_<k>.png`,
//!   written beside the stage; the first frame also as the default for importers that take no
//!   time-sampled texture), bound to the fluid, whose per-vertex `st` places each vertex on
//!   the frame's pixel under it: the water keeps the look of the clip (the paper's colour
//!   remapping, §4.2, as a texture the artist's renderer reads);
//! - `/World/Spray`, `Points` time-sampled over the frames of `/sph/state`: the particles thrown
//!   clear of the water ([`super::spray`]), each as wide as a particle (a constant `widths`);
//! - `/World/Camera`, the render stage's camera ([`crate::render::camera::Shot`]: `[render]`'s
//!   eye, target and vertical field of view for the recording's frame size, or the plate's own
//!   camera under `[video.camera]`) as a USD camera looking down its −z, its aperture the
//!   rendered image's aspect;
//! - `/World/Backplate`, under a plate camera: a card filling the camera's view
//!   [`BACKPLATE_DISTANCE`] focus distances away (beyond the water it looks at), its `st` over
//!   the whole plate, bound to `/World/Looks/Plate`, a preview surface emitting the plate as
//!   filmed (`<stage>-video/plate_<k>.png`, time-sampled): a renderer draws the water and the
//!   solids over the footage, as the render stage does;
//! - `/World/Sun`, a `DistantLight` shining from the light the reconstruction used
//!   (`[sfs] light`, estimated or given: the surface normal (−p, −q, 1) of eq. 1 in image axes is
//!   (−p, q, 1) in the world, whose y runs up the frame, so the light lies along (−P_s, Q_s, 1));
//! - the frame range, `timeCodesPerSecond` and `framesPerSecond` from the recording's frame rate,
//!   `metersPerUnit` from `video.metres_per_pixel` (one unit is a pixel), `upAxis` Z.
//!
//! The text is written attribute by attribute, each reading its topic's messages one at a time
//! (no frame is held past its own sample); the file is written beside its name and moved into
//! place once complete. Measured 2026-12-21: a 30-frame run of the demo (a 205 MB recording)
//! exports in 4.5 s to a 220 MB stage with a 50 MB peak resident set; a 48×40 clip with a box,
//! 50 frames and 500 frames: 17.7 and 18.6 MB peak (1.4 and 13 s, stages of 50 and 490 MB), so
//! memory stays flat in the run's length. Not written: the binary form.
//!
//! The text is written by hand from USDA's documented grammar, which this needs little of; the
//! pure-Rust `openusd` crate (0.8) writes the binary USDC too, but its writer takes the whole
//! layer as one in-memory `sdf::Data`, so a `.usdc` through it would hold every frame at once
//! (this export's memory stays flat); it is not yet weighed against the pinned set. The tests read the result with
//! Pixar's own `pxr` and with Blender where they are installed.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::artifact::{Artifact, RigidTransform, TriMesh};
use crate::log::codec::ChannelKind;
use crate::log::error::LogError;
use crate::log::reader::LogReader;
use crate::log::topics::{MESH_FLUID, MESH_SOLID_PREFIX, SPH_SOLID_PREFIX, SPH_STATE, VIDEO_FRAME, solid_name};
use crate::render::camera::{Camera, Shot};
use crate::scene::Scene;

type Result<T, E = LogError> = std::result::Result<T, E>;

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct UsdSummary {
    pub path: PathBuf,
    /// The fluid surface's frames.
    pub frames: usize,
    pub solids: Vec<String>,
    /// The water carries the video's frames as its texture.
    pub textured: bool,
    /// The plate's frames stand behind the water on `/World/Backplate`.
    pub backplate: bool,
    /// The most spray points of a frame (`None`: the recording holds no simulated state).
    pub spray: Option<usize>,
}

/// A name USD takes for a prim: letters, digits and `_`, not starting with a digit.
pub fn prim_name(name: &str) -> String {
    let mut s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// The folder beside a stage `shot.usda` for its video frames: `shot-video`.
pub fn video_folder(stage: &Path) -> PathBuf {
    let stem = stage.file_stem().map_or_else(|| "stage".into(), |s| s.to_string_lossy().into_owned());
    stage.with_file_name(format!("{stem}-video"))
}

/// Writes the stage of the recording `log` to `out` (see the module doc); with `video`, the
/// folder (beside `out`) the input video's frames are written to, and the water's texture.
pub fn export_usda(log: &Path, out: &Path, video: Option<&Path>) -> Result<UsdSummary> {
    let reader = LogReader::open(log)?;
    let info = reader.run_info()?;
    let scene = Scene::from_toml_str(&info.scene_toml).map_err(|e| LogError::RunInfo {
        path: log.to_path_buf(),
        topic: crate::log::topics::RUN_INFO,
        detail: format!("its scene does not read back: {e}"),
    })?;
    let shot = Shot::of(&scene).map_err(|e| LogError::RunInfo {
        path: log.to_path_buf(),
        topic: crate::log::topics::RUN_INFO,
        detail: format!("its scene's camera: {e}"),
    })?;
    let topics: Vec<String> = reader.channels().into_iter().map(|c| c.topic).collect();
    if !topics.iter().any(|t| t == MESH_FLUID) {
        return Err(LogError::Missing { path: log.to_path_buf(), what: "meshes".into(), stage: "mesh" });
    }
    let mut solids: Vec<String> =
        topics.iter().filter_map(|t| solid_name(t, MESH_SOLID_PREFIX)).map(str::to_string).collect();
    // The frame numbers from the messages' headers, without decoding the meshes.
    let frames: Vec<u32> = reader
        .stream(Some(&[MESH_FLUID]), crate::log::reader::ReadOrder::LogTime)?
        .map(|m| m.map(|m| m.frame))
        .collect::<Result<_>>()?;
    let (first, last) = (frames.first().copied().unwrap_or(0), frames.last().copied().unwrap_or(0));
    let partial = out.with_extension("usda.partial");
    let written = std::fs::File::create(&partial).map_err(|source| LogError::Export { path: partial.clone(), source });
    let mut w = std::io::BufWriter::new(written?);
    let io = |source| LogError::Export { path: partial.clone(), source };
    let fps = info.fps;
    write!(
        w,
        "#usda 1.0\n(\n    defaultPrim = \"World\"\n    doc = \"vsph {} export of {}\"\n    startTimeCode = {first}\n    endTimeCode = {last}\n    timeCodesPerSecond = {fps}\n    framesPerSecond = {fps}\n    metersPerUnit = {}\n    upAxis = \"Z\"\n)\n\ndef Xform \"World\"\n{{\n",
        info.vsph_version,
        info.input.replace('\\', "/").replace('"', "'"),
        scene.video.metres_per_pixel
    )
    .map_err(io)?;
    let video_size = (info.width, info.height);
    let image = shot.image_size(scene.render.scale, video_size);
    let camera = shot.camera(video_size, image);
    write_camera(&camera, shot.fov_deg(), image, &mut w).map_err(io)?;
    if let Some(gradient) = scene.sfs.light.gradient() {
        write_sun(gradient, &mut w).map_err(io)?;
    }
    let (texture, backplate) = match video {
        Some(dir) if reader.has_topic(VIDEO_FRAME) => {
            let files = crate::render::animation::export_video_frames(&reader, dir)?;
            let plates = matches!(shot, Shot::Plate(_)).then_some(files.plates).filter(|p| !p.is_empty());
            w.write_all(b"    def Scope \"Looks\"\n    {\n").map_err(io)?;
            write_texture_material(dir, Texture::Colour, &files.frames, &mut w).map_err(io)?;
            if let Some(plates) = &plates {
                write_texture_material(dir, Texture::Emission, plates, &mut w).map_err(io)?;
            }
            w.write_all(b"    }\n").map_err(io)?;
            if plates.is_some() {
                write_backplate(&camera, shot.fov_deg(), image, &mut w).map_err(io)?;
            }
            (Some((info.width as f32, info.height as f32)), plates.is_some())
        }
        _ => (None, false),
    };
    write_fluid(&reader, texture, &mut w, out).map_err(|e| e.at(&partial))?;
    let spray = if reader.has_topic(SPH_STATE) {
        Some(write_spray(&reader, 2.0 * scene.volume.radius as f32, &mut w, out).map_err(|e| e.at(&partial))?)
    } else {
        None
    };
    if !solids.is_empty() {
        w.write_all(b"    def Scope \"Solids\"\n    {\n").map_err(io)?;
        let mut written = Vec::new();
        for name in solids {
            if write_solid(&reader, &name, first, &mut w).map_err(|e| e.at(&partial))? {
                written.push(name);
            }
        }
        solids = written;
        w.write_all(b"    }\n").map_err(io)?;
    }
    w.write_all(b"}\n").map_err(io)?;
    w.flush().map_err(io)?;
    drop(w);
    std::fs::rename(&partial, out).map_err(|source| LogError::Export { path: out.to_path_buf(), source })?;
    Ok(UsdSummary {
        path: out.to_path_buf(),
        frames: frames.len(),
        solids,
        textured: texture.is_some(),
        backplate,
        spray,
    })
}

/// How a texture shows on its material's preview surface.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Texture {
    /// `/World/Looks/Video`: the water's colour, lit by the renderer.
    Colour,
    /// `/World/Looks/Plate`: the plate, emitted as filmed (black under any light).
    Emission,
}

/// A material of `Looks` (see [`Texture`]) whose texture is time-sampled over the frame files
/// (paths relative to the stage), read at the mesh's `st`.
fn write_texture_material(
    dir: &Path,
    role: Texture,
    files: &[(u32, PathBuf)],
    w: &mut impl Write,
) -> std::io::Result<()> {
    let folder = dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().replace('\\', "/"));
    let (name, surface) = match role {
        Texture::Colour => (
            "Video",
            "color3f inputs:diffuseColor.connect = </World/Looks/Video/Texture.outputs:rgb>\n                float inputs:roughness = 0.1",
        ),
        Texture::Emission => (
            "Plate",
            "color3f inputs:emissiveColor.connect = </World/Looks/Plate/Texture.outputs:rgb>\n                color3f inputs:diffuseColor = (0, 0, 0)\n                float inputs:specular = 0\n                float inputs:roughness = 1",
        ),
    };
    writeln!(
        w,
        "        def Material \"{name}\"\n        {{\n            token outputs:surface.connect = </World/Looks/{name}/Surface.outputs:surface>\n            def Shader \"Surface\"\n            {{\n                uniform token info:id = \"UsdPreviewSurface\"\n                {surface}\n                token outputs:surface\n            }}\n            def Shader \"Texture\"\n            {{\n                uniform token info:id = \"UsdUVTexture\""
    )?;
    // The first frame as the default, for readers that take no time-sampled texture (Blender's
    // importer: without it the water shows its missing-texture magenta).
    let entry = |path: &PathBuf| path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    if let Some((_, first)) = files.first() {
        writeln!(w, "                asset inputs:file = @./{folder}/{}@", entry(first))?;
    }
    w.write_all(b"                asset inputs:file.timeSamples = {\n")?;
    for (frame, path) in files {
        writeln!(w, "                    {frame}: @./{folder}/{}@,", entry(path))?;
    }
    writeln!(
        w,
        "                }}\n                float2 inputs:st.connect = </World/Looks/{name}/St.outputs:result>\n                token inputs:wrapS = \"clamp\"\n                token inputs:wrapT = \"clamp\"\n                float3 outputs:rgb\n            }}\n            def Shader \"St\"\n            {{\n                uniform token info:id = \"UsdPrimvarReader_float2\"\n                string inputs:varname = \"st\"\n                float2 outputs:result\n            }}\n        }}"
    )
}

/// How far the backplate stands, in the camera's focus distances (the distance to the point it
/// aims at): the plate camera's rectangle of water lies within 3 of them (its far edge at most
/// twice as far ahead of the camera's foot as that point, `video::plate`).
pub const BACKPLATE_DISTANCE: f64 = 10.0;

/// The far end of the camera's clipping range: beyond the backplate.
fn clipping_far(camera: &Camera) -> f64 {
    (2.0 * BACKPLATE_DISTANCE * camera.focus_distance).max(1e5)
}

/// `/World/Backplate` (module doc): a card filling the view of `camera` (vertical field of view
/// `fov_deg`, an image of `image` size), facing it, its corners' `st` the plate's corners.
fn write_backplate(camera: &Camera, fov_deg: f64, image: (u32, u32), w: &mut impl Write) -> std::io::Result<()> {
    let [right, up, forward] = camera.axes();
    let distance = BACKPLATE_DISTANCE * camera.focus_distance;
    let half_height = distance * (fov_deg.to_radians() / 2.0).tan();
    let half_width = half_height * f64::from(image.0) / f64::from(image.1);
    let centre = camera.eye + distance * forward;
    // Counter-clockwise as the camera sees them, from the bottom left (st (0, 0)).
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(sx, sy)| centre + sx * half_width * right + sy * half_height * up);
    let points: Vec<String> = corners.iter().map(|p| format!("({}, {}, {})", p.x, p.y, p.z)).collect();
    let (lo, hi) = corners.iter().fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    });
    writeln!(
        w,
        "    def Mesh \"Backplate\" (\n        prepend apiSchemas = [\"MaterialBindingAPI\"]\n    )\n    {{\n        rel material:binding = </World/Looks/Plate>\n        uniform token subdivisionScheme = \"none\"\n        uniform bool doubleSided = 1\n        point3f[] points = [{}]\n        int[] faceVertexCounts = [4]\n        int[] faceVertexIndices = [0, 1, 2, 3]\n        float3[] extent = [({}, {}, {}), ({}, {}, {})]\n        texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1)] (\n            interpolation = \"vertex\"\n        )\n    }}",
        points.join(", "),
        lo[0],
        lo[1],
        lo[2],
        hi[0],
        hi[1],
        hi[2]
    )
}

/// `/World/Sun` (module doc): a distant light shining along −(−P_s, Q_s, 1), its −z.
fn write_sun(light: (f64, f64), w: &mut impl Write) -> std::io::Result<()> {
    let toward = nalgebra::Vector3::new(-light.0, light.1, 1.0).normalize();
    let right = nalgebra::Vector3::z().cross(&toward).try_normalize(1e-9).unwrap_or_else(nalgebra::Vector3::x);
    let up = toward.cross(&right);
    writeln!(
        w,
        "    def DistantLight \"Sun\"\n    {{\n        float inputs:angle = 0.53\n        float inputs:intensity = 1\n        matrix4d xformOp:transform = ( ({}, {}, {}, 0), ({}, {}, {}, 0), ({}, {}, {}, 0), (0, 0, 0, 1) )\n        uniform token[] xformOpOrder = [\"xformOp:transform\"]\n    }}",
        right.x, right.y, right.z, up.x, up.y, up.z, toward.x, toward.y, toward.z
    )
}

/// The render camera (of an image of `image` size, vertical field of view `fov_deg`) as a USD
/// camera: its transform takes the camera's −z to the viewing direction and +y to the image's
/// up, at the eye; focal length 50 and the vertical aperture that gives the field of view, the
/// horizontal one the rendered image's aspect.
fn write_camera(camera: &Camera, fov_deg: f64, image: (u32, u32), w: &mut impl Write) -> std::io::Result<()> {
    let [right, up, forward] = camera.axes();
    let (e, b) = (camera.eye, -forward);
    let focal = 50.0;
    let vertical = 2.0 * focal * (fov_deg.to_radians() / 2.0).tan();
    let horizontal = vertical * f64::from(image.0) / f64::from(image.1);
    writeln!(
        w,
        "    def Camera \"Camera\"\n    {{\n        matrix4d xformOp:transform = ( ({}, {}, {}, 0), ({}, {}, {}, 0), ({}, {}, {}, 0), ({}, {}, {}, 1) )\n        uniform token[] xformOpOrder = [\"xformOp:transform\"]\n        float focalLength = {focal}\n        float verticalAperture = {vertical}\n        float horizontalAperture = {horizontal}\n        float2 clippingRange = (0.1, {})\n        float focusDistance = {}\n    }}",
        right.x,
        right.y,
        right.z,
        up.x,
        up.y,
        up.z,
        b.x,
        b.y,
        b.z,
        e.x,
        e.y,
        e.z,
        clipping_far(camera),
        camera.focus_distance
    )
}

/// A failure while writing: a read of the recording, or the write itself (named at the end).
enum WriteError {
    Log(LogError),
    Io(std::io::Error),
}

impl WriteError {
    fn at(self, path: &Path) -> LogError {
        match self {
            Self::Log(e) => e,
            Self::Io(source) => LogError::Export { path: path.to_path_buf(), source },
        }
    }
}

impl From<LogError> for WriteError {
    fn from(e: LogError) -> Self {
        Self::Log(e)
    }
}

impl From<std::io::Error> for WriteError {
    fn from(e: std::io::Error) -> Self {
        Self::Io(e)
    }
}

/// One attribute of a mesh, as USDA text of one value.
#[derive(Clone, Copy)]
enum MeshAttribute {
    Points,
    Counts,
    Indices,
    Normals,
    Extent,
    /// Texture coordinates of the video frame `size` px wide and high over the ground plane.
    St {
        size: (f32, f32),
    },
}

impl MeshAttribute {
    const ALL: [Self; 5] = [Self::Points, Self::Counts, Self::Indices, Self::Normals, Self::Extent];

    fn declaration(self) -> &'static str {
        match self {
            Self::Points => "point3f[] points",
            Self::Counts => "int[] faceVertexCounts",
            Self::Indices => "int[] faceVertexIndices",
            Self::Normals => "normal3f[] normals",
            Self::Extent => "float3[] extent",
            Self::St { .. } => "texCoord2f[] primvars:st",
        }
    }

    /// The value of this attribute for `m`.
    fn value(self, m: &TriMesh) -> String {
        let mut s = String::from("[");
        let mut sep = "";
        let mut vec3 = |s: &mut String, v: [f32; 3]| {
            let _ = write!(s, "{sep}({}, {}, {})", v[0], v[1], v[2]);
            sep = ", ";
        };
        match self {
            Self::Points => m.vertices.iter().for_each(|&v| vec3(&mut s, v)),
            Self::Normals => m.vertex_normals().into_iter().for_each(|v| vec3(&mut s, v)),
            Self::Extent => {
                let (lo, hi) = crate::sim::grid::bounds(&m.vertices);
                vec3(&mut s, lo);
                vec3(&mut s, hi);
            }
            // Pixel (c, r) lies at x = c, y = height − 1 − r (recon::volume): its centre at
            // s = (x + ½)/width, t = (y + ½)/height, t up as USD's is.
            Self::St { size: (width, height) } => {
                let mut sep = "";
                for v in &m.vertices {
                    let _ = write!(s, "{sep}({}, {})", (v[0] + 0.5) / width, (v[1] + 0.5) / height);
                    sep = ", ";
                }
            }
            Self::Counts => s.push_str(&vec!["3"; m.triangles.len()].join(", ")),
            Self::Indices => {
                let all: Vec<String> = m.triangles.iter().flatten().map(u32::to_string).collect();
                s.push_str(&all.join(", "));
            }
        }
        s.push(']');
        s
    }
}

fn display_color(m: &TriMesh) -> String {
    format!("color3f[] primvars:displayColor = [({}, {}, {})]", m.color[0], m.color[1], m.color[2])
}

/// The fluid's mesh prim, each attribute time-sampled over the frames of `/mesh/fluid`; with
/// `texture` (the video's size), its `st` over the video frame and the video's material bound.
fn write_fluid(
    reader: &LogReader,
    texture: Option<(f32, f32)>,
    w: &mut impl Write,
    out: &Path,
) -> Result<(), WriteError> {
    let attributes = MeshAttribute::ALL.into_iter().chain(texture.map(|size| MeshAttribute::St { size }));
    if texture.is_some() {
        w.write_all(
            b"    def Mesh \"Fluid\" (\n        prepend apiSchemas = [\"MaterialBindingAPI\"]\n    )\n    {\n        rel material:binding = </World/Looks/Video>\n        texCoord2f[] primvars:st (\n            interpolation = \"vertex\"\n        )\n",
        )?;
    } else {
        w.write_all(b"    def Mesh \"Fluid\"\n    {\n")?;
    }
    w.write_all(b"        uniform token subdivisionScheme = \"none\"\n")?;
    let mut colour = None;
    for attribute in attributes {
        writeln!(w, "        {}.timeSamples = {{", attribute.declaration())?;
        for (frame, artifact) in reader.stream_decoded(MESH_FLUID, &ChannelKind::Mesh)? {
            if crate::stop::requested() {
                return Err(LogError::Interrupted { path: out.to_path_buf(), written: 0 }.into());
            }
            let Artifact::Mesh(m) = artifact? else { unreachable!("the mesh codec yields meshes") };
            colour.get_or_insert_with(|| display_color(&m));
            writeln!(w, "            {frame}: {},", attribute.value(&m))?;
        }
        w.write_all(b"        }\n")?;
    }
    if let Some(c) = colour {
        writeln!(w, "        {c}")?;
    }
    w.write_all(b"    }\n")?;
    Ok(())
}

/// `/World/Spray`: the spray of each frame's `/sph/state` ([`super::spray::spray_of`]) as
/// `Points`, time-sampled, each as wide as a particle (`spacing`); the most points of a frame.
fn write_spray(reader: &LogReader, spacing: f32, w: &mut impl Write, out: &Path) -> Result<usize, WriteError> {
    w.write_all(b"    def Points \"Spray\"\n    {\n        point3f[] points.timeSamples = {\n")?;
    let mut most = 0;
    for (frame, artifact) in reader.stream_decoded(SPH_STATE, &ChannelKind::Particles)? {
        if crate::stop::requested() {
            return Err(LogError::Interrupted { path: out.to_path_buf(), written: 0 }.into());
        }
        let Artifact::Particles(p) = artifact? else { unreachable!("the particle codec yields particles") };
        let spray = super::spray::spray_of(&p, spacing);
        most = most.max(spray.len());
        let points: Vec<String> = spray.iter().map(|v| format!("({}, {}, {})", v[0], v[1], v[2])).collect();
        writeln!(w, "            {frame}: [{}],", points.join(", "))?;
    }
    writeln!(
        w,
        "        }}\n        float[] widths = [{spacing}] (\n            interpolation = \"constant\"\n        )\n    }}"
    )?;
    Ok(most)
}

/// A solid's prim: its poses as time-sampled transform operations over its mesh in its own
/// frame (from its first mesh and that frame's pose); false (nothing written) for a solid with
/// no mesh at a posed frame.
fn write_solid(reader: &LogReader, name: &str, start: u32, w: &mut impl Write) -> Result<bool, WriteError> {
    let poses: Vec<(u32, RigidTransform)> = reader
        .stream_decoded(&format!("{SPH_SOLID_PREFIX}{name}"), &ChannelKind::Transform)?
        .map(|(f, a)| match a {
            Ok(Artifact::Transform(t)) => Ok((f, t)),
            Ok(_) => unreachable!("the transform codec yields transforms"),
            Err(e) => Err(e),
        })
        .collect::<Result<_>>()?;
    let first_mesh = reader.stream_decoded(&format!("{MESH_SOLID_PREFIX}{name}"), &ChannelKind::Mesh)?.next();
    let (Some((frame, mesh)), Some(&(entry, _))) = (first_mesh, poses.first()) else {
        return Ok(false);
    };
    let Artifact::Mesh(mut m) = mesh? else { unreachable!("the mesh codec yields meshes") };
    let Some((_, pose)) = poses.iter().find(|(f, _)| *f == frame) else { return Ok(false) };
    let [qx, qy, qz, qw] = pose.rotation;
    let back = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz)).inverse();
    let t = nalgebra::Vector3::from(pose.translation);
    for v in &mut m.vertices {
        let local = back * (nalgebra::Vector3::from(v.map(f64::from)) - t);
        *v = local.map(|c| c as f32).into();
    }
    writeln!(w, "        def Xform \"{}\"\n        {{", prim_name(name))?;
    if entry > start {
        writeln!(
            w,
            "            token visibility.timeSamples = {{\n                {start}: \"invisible\",\n                {entry}: \"inherited\",\n            }}"
        )?;
    }
    w.write_all(b"            double3 xformOp:translate.timeSamples = {\n")?;
    for (f, p) in &poses {
        let [x, y, z] = p.translation;
        writeln!(w, "                {f}: ({x}, {y}, {z}),")?;
    }
    w.write_all(b"            }\n            quatd xformOp:orient.timeSamples = {\n")?;
    for (f, p) in &poses {
        let [x, y, z, qw] = p.rotation;
        writeln!(w, "                {f}: ({qw}, {x}, {y}, {z}),")?;
    }
    w.write_all(
        b"            }\n            uniform token[] xformOpOrder = [\"xformOp:translate\", \"xformOp:orient\"]\n",
    )?;
    // The mesh is named as its solid: Blender merges an Xform with its one mesh into one object
    // named after the mesh.
    let prim = prim_name(name);
    writeln!(
        w,
        "            def Mesh \"{prim}\"\n            {{\n                uniform token subdivisionScheme = \"none\""
    )?;
    for attribute in MeshAttribute::ALL {
        writeln!(w, "                {} = {}", attribute.declaration(), attribute.value(&m))?;
    }
    writeln!(w, "                {}\n            }}\n        }}", display_color(&m))?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prim_names_are_identifiers() {
        assert_eq!(prim_name("box"), "box");
        assert_eq!(prim_name("crate-left 2"), "crate_left_2");
        assert_eq!(prim_name("2nd"), "_2nd");
        assert_eq!(prim_name(""), "_");
    }

    #[test]
    fn a_mesh_s_attributes_read_as_usda_values() {
        let m = TriMesh {
            name: "t".into(),
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]],
            triangles: vec![[0, 1, 2]],
            color: [0.1, 0.2, 0.3, 1.0],
        };
        assert_eq!(MeshAttribute::Points.value(&m), "[(0, 0, 0), (1, 0, 0), (0, 2, 0.5)]");
        assert_eq!(MeshAttribute::Counts.value(&m), "[3]");
        assert_eq!(MeshAttribute::Indices.value(&m), "[0, 1, 2]");
        assert_eq!(MeshAttribute::Extent.value(&m), "[(0, 0, 0), (1, 2, 0.5)]");
        assert!(MeshAttribute::Normals.value(&m).starts_with("[("));
    }
}
