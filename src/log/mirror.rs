//! The Rerun mirror: every logged artifact also goes to a Rerun recording (an `.rrd` file, a
//! viewer reached over gRPC, or a spawned viewer) under the entity path equal to its MCAP topic,
//! on a `frame` sequence timeline and a `video_time` duration timeline. What it becomes follows
//! the channel's declaration in `topics` (its kind and cadence), not the artifact alone: images
//! images and fields colour-mapped scalar images (one per plane), particle clouds points with velocity arrows,
//! transforms transforms, meshes meshes, `vsph.FrameStats` and `vsph.Timing` records scalars,
//! and a once-per-recording channel (`/run/info`: the scene as text) static data. The recording
//! is named after its input and carries a blueprint, so that the viewer opens on the shot
//! rather than on every entity in one 3D view: the video frame (the plate, under a declared
//! camera) above the rendered frame, a 3D
//! view of the fluid mesh and the solids (of the SPH state when the run makes no meshes; the
//! other point clouds are left out, and the images, which a 3D view cannot place without a
//! camera), the height field, and each stage's statistics as plots. Built only
//! with the cargo feature `rerun`; without it, asking for a mirror is a clear error. An `.rrd`
//! file is written as `<stem>.partial.rrd` and renamed to its path only when the recording is
//! complete, as the MCAP file is: a failed or stopped run leaves an earlier `.rrd` as it was.

use std::path::PathBuf;

use anyhow::Result;

use crate::artifact::Artifact;
use crate::log::topics::Channel;

/// Where the mirror sends its recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MirrorTarget {
    /// Write an `.rrd` file.
    Save(PathBuf),
    /// Stream to a running viewer over gRPC (`None`: the default local address).
    Connect(Option<String>),
    /// Start a viewer (`rerun` on PATH) and stream to it.
    Spawn,
}

#[cfg(feature = "rerun")]
pub use imp::Mirror;

#[cfg(not(feature = "rerun"))]
pub struct Mirror;

#[cfg(not(feature = "rerun"))]
impl Mirror {
    pub fn open(target: &MirrorTarget, _layout: &Layout) -> Result<Self> {
        anyhow::bail!(
            "cannot mirror to Rerun ({target:?}): this vsph was built without the `rerun` feature \
             (rebuild with default features)"
        )
    }
    pub fn log(&self, _topic: &str, _channel: &Channel, _frame: u32, _fps: f64, _artifact: &Artifact) -> Result<()> {
        Ok(())
    }
    pub fn finish(self, _complete: bool) -> Result<()> {
        Ok(())
    }
}

/// What the viewer is shown of a run: its name and whether it makes meshes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// The recording's name in the viewer (the input's description).
    pub name: String,
    /// The run writes meshes: the 3D view shows the fluid's and the solids', else the SPH
    /// state's particles.
    pub meshes: bool,
    /// The run films through a declared plate camera: the video view shows the plate (the
    /// footage as filmed, which the rendered frame composites over), not the rectified frame.
    pub plate: bool,
}

/// Where an `.rrd` for `path` is written until its recording is complete.
pub fn partial_rrd(path: &std::path::Path) -> PathBuf {
    path.with_extension("partial.rrd")
}

#[cfg(feature = "rerun")]
mod imp {
    use super::*;
    use crate::artifact::{Field, ParticleKind, ParticleSet, TriMesh};
    use crate::log::codec::ChannelKind;
    use crate::log::records::{FrameStats, Timing};
    use crate::log::topics::{Cadence, FRAME_STATS_SCHEMA, RUN_INFO_SCHEMA, TIMING_SCHEMA};
    use anyhow::Context;

    /// Most velocity arrows drawn for one particle set.
    const MAX_ARROWS: usize = 5000;

    /// Where `rerun` listens by default.
    const DEFAULT_VIEWER_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

    /// Checks that something listens at the viewer's address before the run starts: the gRPC
    /// client connects lazily and would report a missing viewer only when the recording ends.
    fn probe_viewer(url: &str) -> Result<()> {
        use std::net::{TcpStream, ToSocketAddrs};
        let authority = url.split_once("://").map_or(url, |(_, rest)| rest).split('/').next().unwrap_or("");
        let Ok(addrs) = authority.to_socket_addrs() else {
            return Ok(()); // no explicit port to try: leave it to the client
        };
        let timeout = std::time::Duration::from_secs(2);
        if addrs.into_iter().any(|a| TcpStream::connect_timeout(&a, timeout).is_ok()) {
            return Ok(());
        }
        anyhow::bail!(
            "no Rerun viewer is listening at {url} (start one with `rerun`, or save a file with --rerun FILE.rrd)"
        )
    }

    /// A Rerun recording stream that mirrors the MCAP log.
    pub struct Mirror {
        rec: rerun::RecordingStream,
        /// A saved `.rrd`: where it is written, and where it goes when complete.
        saved: Option<(PathBuf, PathBuf)>,
    }

    /// Colour of a particle by kind: fluid blue, solid orange, splash white.
    fn kind_color(k: ParticleKind) -> rerun::Color {
        match k {
            ParticleKind::Fluid => rerun::Color::from_rgb(40, 120, 230),
            ParticleKind::Solid => rerun::Color::from_rgb(240, 140, 40),
            ParticleKind::Splash => rerun::Color::from_rgb(235, 240, 250),
            ParticleKind::Video => rerun::Color::from_rgb(110, 150, 190),
        }
    }

    /// The viewer's layout for a run ([`Layout`]; the module doc says what it holds).
    fn blueprint(layout: &Layout) -> rerun::blueprint::Blueprint {
        use crate::log::topics::{RECON_HEIGHT, RENDER_FRAME, RUN_TIMING, SPH_STATE, VIDEO_FRAME, VIDEO_PLATE};
        use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, Spatial3DView, Tabs, TimeSeriesView, Vertical};
        let image = |name: &str, topic: &str| Spatial2DView::new(name).with_origin(topic).into();
        // The fluid mesh and the solids' meshes (posed in the world), or the state's particles.
        let shown = if layout.meshes { "/mesh/**" } else { SPH_STATE };
        let scene = Spatial3DView::new("water and solids").with_origin("/").with_contents([shown]);
        let plots = Tabs::new(
            [("recon", "/recon"), ("sph", "/sph"), ("correct", "/correct"), ("mesh", "/mesh"), ("timing", RUN_TIMING)]
                .map(|(name, origin)| TimeSeriesView::new(name).with_origin(origin).into()),
        );
        Blueprint::new(Horizontal::new([
            Vertical::new([
                if layout.plate { image("plate", VIDEO_PLATE) } else { image("video", VIDEO_FRAME) },
                image("rendered", RENDER_FRAME),
            ])
            .into(),
            scene.into(),
            // The cleaned heights, not the mask of the ones cleaning replaced (`removed`).
            Vertical::new([image("height field", &format!("{RECON_HEIGHT}/h")), plots.into()]).into(),
        ]))
        .with_auto_views(false)
    }

    impl Mirror {
        pub fn open(target: &MirrorTarget, layout: &Layout) -> Result<Self> {
            let builder = rerun::RecordingStreamBuilder::new("vsph").recording_id("vsph").send_properties(false);
            let mut saved = None;
            let rec = match target {
                MirrorTarget::Save(path) => {
                    let partial = super::partial_rrd(path);
                    saved = Some((partial.clone(), path.clone()));
                    builder.save(&partial).with_context(|| format!("cannot create Rerun file {}", partial.display()))?
                }
                MirrorTarget::Connect(url) => {
                    let url = url.clone().unwrap_or_else(|| DEFAULT_VIEWER_URL.to_string());
                    let rec = builder
                        .connect_grpc_opts(url.clone())
                        .with_context(|| format!("cannot connect to a Rerun viewer at {url}"))?;
                    probe_viewer(&url)?;
                    rec
                }
                MirrorTarget::Spawn => builder
                    .spawn()
                    .context("cannot spawn the Rerun viewer (is `rerun` on PATH? `pip install rerun-sdk==0.35.0`)")?,
            };
            rec.set_log_time_enabled(false);
            rec.send_recording_name(&layout.name)?;
            blueprint(layout).send(&rec, rerun::blueprint::BlueprintActivation::default())?;
            rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
            Ok(Self { rec, saved })
        }

        /// Mirrors one artifact of `topic`, declared as `channel`, at video frame `frame`.
        pub fn log(&self, topic: &str, channel: &Channel, frame: u32, fps: f64, artifact: &Artifact) -> Result<()> {
            let rec = &self.rec;
            rec.set_time_sequence("frame", i64::from(frame));
            rec.set_duration_secs("video_time", f64::from(frame) / fps);
            match (channel.kind, artifact) {
                (ChannelKind::Image, Artifact::Image(img)) => {
                    rec.log(topic, &rerun::Image::from_rgb24(img.data.clone(), [img.width, img.height]))?
                }
                (ChannelKind::Field, Artifact::Field(f)) => self.log_field(topic, f)?,
                (ChannelKind::Particles, Artifact::Particles(p)) => self.log_particles(topic, p, fps)?,
                (ChannelKind::Transform, Artifact::Transform(t)) => {
                    let [x, y, z] = t.translation.map(|v| v as f32);
                    let [qx, qy, qz, qw] = t.rotation.map(|v| v as f32);
                    rec.log(
                        topic,
                        &rerun::Transform3D::from_translation_rotation(
                            [x, y, z],
                            rerun::Quaternion::from_xyzw([qx, qy, qz, qw]),
                        ),
                    )?
                }
                (ChannelKind::Mesh, Artifact::Mesh(m)) => self.log_mesh(topic, m)?,
                (ChannelKind::Json(schema), Artifact::Json(v)) => {
                    self.log_json(topic, schema.name, channel.cadence, v)?
                }
                // The recorder encodes before it mirrors, and the codec refuses a mismatch.
                _ => anyhow::bail!("{topic}: the artifact does not fit its {:?} channel", channel.kind),
            }
            Ok(())
        }

        /// Each plane as a colour-mapped scalar image (viridis over the plane's own range; a
        /// plain grey image of floats shows a height field of a few pixels as black).
        fn log_field(&self, topic: &str, f: &Field) -> Result<()> {
            for (name, plane) in f.names.iter().zip(&f.planes) {
                let (lo, hi) =
                    plane.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
                let bytes: Vec<u8> = plane.iter().flat_map(|v| v.to_le_bytes()).collect();
                let image = rerun::DepthImage::from_data_type_and_bytes(
                    bytes,
                    [f.width, f.height],
                    rerun::datatypes::ChannelDatatype::F32,
                )
                .with_colormap(rerun::components::Colormap::Viridis);
                let image = if lo < hi { image.with_depth_range([f64::from(lo), f64::from(hi)]) } else { image };
                self.rec.log(format!("{topic}/{name}"), &image)?;
            }
            Ok(())
        }

        fn log_particles(&self, topic: &str, p: &ParticleSet, fps: f64) -> Result<()> {
            let colors: Vec<rerun::Color> = match &p.kind {
                Some(k) => k.iter().map(|&k| kind_color(k)).collect(),
                None => vec![kind_color(ParticleKind::Fluid); p.len()],
            };
            self.rec.log(
                topic,
                &rerun::Points3D::new(p.position.iter().copied()).with_colors(colors).with_radii([1.5f32]),
            )?;
            // Velocity arrows (one video frame's travel) for at most ~5000 particles.
            let stride = p.len().div_ceil(MAX_ARROWS).max(1);
            self.rec.log(
                format!("{topic}/velocity"),
                &rerun::Arrows3D::from_vectors(p.velocity.iter().step_by(stride).map(|v| v.map(|c| c / fps as f32)))
                    .with_origins(p.position.iter().step_by(stride).copied()),
            )?;
            Ok(())
        }

        fn log_mesh(&self, topic: &str, m: &TriMesh) -> Result<()> {
            let [r, g, b, a] = m.color.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            self.rec.log(
                topic,
                &rerun::Mesh3D::new(m.vertices.iter().copied())
                    .with_triangle_indices(m.triangles.iter().copied())
                    .with_vertex_normals(m.vertex_normals())
                    .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(r, g, b, a)),
            )?;
            Ok(())
        }

        /// By the channel's schema: statistics records become Scalars (`topic/<name>`), timings
        /// Scalars per stage (`topic/<stage>`), the run info a static text document with the
        /// scene.
        fn log_json(&self, topic: &str, schema: &str, cadence: Cadence, v: &serde_json::Value) -> Result<()> {
            let text = |key: &str| v.get(key).and_then(|s| s.as_str());
            if schema == FRAME_STATS_SCHEMA.name {
                for (name, x) in FrameStats::from_json(v).map(|s| s.values).unwrap_or_default() {
                    if x.is_finite() {
                        self.rec.log(format!("{topic}/{name}"), &rerun::Scalars::single(x))?;
                    }
                }
            } else if schema == TIMING_SCHEMA.name {
                if let Some(t) = Timing::from_json(v) {
                    self.rec.log(format!("{topic}/{}", t.stage), &rerun::Scalars::single(t.milliseconds))?;
                }
            } else if schema == RUN_INFO_SCHEMA.name {
                let doc = rerun::TextDocument::new(text("scene_toml").unwrap_or_default().to_string());
                match cadence {
                    Cadence::Once => self.rec.log_static(topic, &doc)?,
                    _ => self.rec.log(topic, &doc)?,
                }
            }
            Ok(())
        }

        /// Flushes the recording; a complete one's `.rrd` is moved to its path.
        pub fn finish(self, complete: bool) -> Result<()> {
            self.rec.flush_blocking().context("cannot flush the Rerun recording")?;
            let Self { rec, saved } = self;
            drop(rec);
            if let (true, Some((partial, path))) = (complete, saved) {
                std::fs::rename(&partial, &path)
                    .with_context(|| format!("cannot move {} to {}", partial.display(), path.display()))?;
            }
            Ok(())
        }
    }
}

#[cfg(all(test, not(feature = "rerun")))]
mod tests {
    use super::*;

    #[test]
    fn without_the_rerun_feature_a_mirror_is_refused_by_name() {
        let layout = Layout { name: "demo".into(), meshes: true, plate: false };
        let err = Mirror::open(&MirrorTarget::Save("x.rrd".into()), &layout).err().expect("refused");
        assert!(err.to_string().contains("without the `rerun` feature"), "{err}");
    }
}
