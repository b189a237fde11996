//! The scene configuration: one TOML table per stage and `[[solid]]` entries.
//!
//! The annotated default scene (`src/scene/default.toml`, printed by `vsph scene --default`) is
//! the single source of every default: a user's file is laid over it key by key, unknown keys
//! are refused by name, and [`Scene::validate`] names the key, the value and the allowed range
//! of anything out of range ("sph.dt = -1: must be > 0"). Failures are [`SceneError`]s that
//! carry the key.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

mod load;
mod step;
#[cfg(test)]
mod tests;
mod validate;

pub use step::{Bound, StepBounds};
pub use validate::{MAX_COLUMN_DEPTH, MAX_SUBSTEPS};

pub type Result<T, E = SceneError> = std::result::Result<T, E>;

/// Why a scene was refused; every variant but `Read` and `Syntax` names the key.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read scene {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An error in a scene file, with the file it was read from.
    #[error("scene {}", path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<SceneError>,
    },
    #[error("{0}")]
    Syntax(String),
    #[error("unknown key `{key}` (known here: {known})")]
    UnknownKey { key: String, known: String },
    #[error("{key} = {value}: expected a {expected}")]
    WrongType { key: String, value: String, expected: &'static str },
    /// A value the scene's types cannot hold (an unknown variant, a missing field).
    #[error("{key}: {message}")]
    Unreadable { key: String, message: String },
    #[error("{key} = {value}: {rule}")]
    OutOfRange { key: String, value: String, rule: String },
    /// A key that the others make necessary is missing, or two keys conflict.
    #[error("{key}: {rule}")]
    Inconsistent { key: String, rule: String },
}

impl SceneError {
    fn out_of_range(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Self {
        Self::OutOfRange { key: key.to_string(), value: value.to_string(), rule: rule.into() }
    }

    /// The key the error is about, if it is about one.
    pub fn key(&self) -> Option<&str> {
        match self {
            Self::InFile { source, .. } => source.key(),
            Self::UnknownKey { key, .. }
            | Self::WrongType { key, .. }
            | Self::Unreadable { key, .. }
            | Self::OutOfRange { key, .. }
            | Self::Inconsistent { key, .. } => Some(key),
            Self::Read { .. } | Self::Syntax(_) => None,
        }
    }
}

/// The annotated default scene.
pub const DEFAULT_SCENE_TOML: &str = include_str!("default.toml");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The preset laid over the defaults before the file's keys ([`crate::presets`]).
    pub preset: PresetName,
    pub video: Video,
    pub sfs: Sfs,
    pub clean: Clean,
    pub remap: Remap,
    pub velocity: Velocity,
    pub volume: Volume,
    pub sph: Sph,
    pub correct: Correct,
    pub mesh: Mesh,
    pub render: Render,
    #[serde(default, rename = "solid", skip_serializing_if = "Vec::is_empty")]
    pub solids: Vec<Solid>,
}

/// `[video]`: frame rate, scale and frame range of the input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Video {
    /// Frames per second when the input carries no rate \[Hz\].
    pub fps: f64,
    /// Physical size of one pixel [m/px].
    pub metres_per_pixel: f64,
    /// First input frame used.
    pub first_frame: u32,
    /// Frames used after the stride; 0 = all.
    pub frame_count: u32,
    /// Use every stride-th frame.
    pub stride: u32,
    /// The plate's camera (`[video.camera]`); absent, the clip looks straight down, a pixel a
    /// column (`crate::video::plate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<PlateCamera>,
}

/// How the clip was filmed (`[video.camera]`): a pinhole camera pitched `tilt_deg` below the
/// horizon, or with the horizon at `horizon_row`, and a vertical field of view `fov_deg`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateCamera {
    /// The view's angle below the horizon \[deg\] (90: straight down).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_deg: Option<f64>,
    /// The horizon's row from the frame's top edge \[px\], in place of `tilt_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon_row: Option<f64>,
    /// Vertical field of view \[deg\].
    pub fov_deg: f64,
    /// The plate's size (width, height) \[px\]: recorded from the clip's frames by `vsph record`
    /// for the stages that draw through the plate's camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate_size: Option<[u32; 2]>,
}

/// Shape-from-shading method of `[sfs]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SfsMethod {
    /// Tsai & Shah's linear SFS (the paper's).
    TsaiShah,
    /// Least-squares height field over the whole frame.
    Global,
}

/// Light direction: gradients (P_s, Q_s), slant and tilt in degrees, or `"estimate"`: found from
/// the clip's frames by `vsph record` ([`crate::recon::light`]), which records the scene with the
/// estimate in its place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Light {
    Gradient { ps: f64, qs: f64 },
    Angles { slant_deg: f64, tilt_deg: f64 },
    Named(LightName),
}

/// A light given by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightName {
    /// Estimated from the frames before the run.
    Estimate,
}

impl Light {
    /// (P_s, Q_s) = (cos τ tan σ, sin τ tan σ) for slant σ and tilt τ (paper eq. 1); `None` for a
    /// light still to be estimated.
    pub fn gradient(&self) -> Option<(f64, f64)> {
        match *self {
            Light::Gradient { ps, qs } => Some((ps, qs)),
            Light::Angles { slant_deg, tilt_deg } => {
                let (s, t) = (slant_deg.to_radians(), tilt_deg.to_radians());
                Some((t.cos() * s.tan(), t.sin() * s.tan()))
            }
            Light::Named(LightName::Estimate) => None,
        }
    }
}

/// `[sfs]`: paper §4.1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sfs {
    pub method: SfsMethod,
    pub light: Light,
    /// Jacobi sweeps of the Tsai–Shah update.
    pub iterations: u32,
    /// Initial variance S⁰.
    pub s0: f64,
    /// Process noise W_n.
    pub wn: f64,
    /// Initial depth Z⁰ \[px\].
    pub z0: f64,
    /// Subtract the frame mean.
    pub remove_drift: bool,
    /// Smoothness weight λ of the global method.
    pub global_lambda: f64,
    /// Gauss–Newton refinements of the global method.
    pub global_gauss_newton: u32,
    /// Relative residual at which each of the global method's conjugate-gradient solves stops.
    pub global_tolerance: f64,
    /// Leave pixels shading cannot explain out of the solve (`recon::unexplained`).
    pub mask: bool,
    /// A channel at or above this value is clipped.
    pub mask_saturated: u32,
    /// Robust standard deviations from the frame's median grey beyond which a pixel is left out.
    pub mask_spread: f64,
    /// Pixels the mask is grown by.
    pub mask_grow: u32,
    /// The direction the camera looks [deg, image axes], where it is known: the estimated
    /// light's axis is then the view's (`recon::light::estimate_viewed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_azimuth_deg: Option<f64>,
}

/// Neighbour search of `[clean]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NeighbourSearch {
    Grid,
    Kdtree,
}

/// `[clean]`: paper §4.2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clean {
    pub k: u32,
    pub eps_d: f64,
    pub search: NeighbourSearch,
    pub fill_window: u32,
    pub smooth_window: u32,
    pub normalise_mean: bool,
}

/// `[remap]`: paper §4.2, eq. 2–3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Remap {
    pub enabled: bool,
}

/// `[velocity]`: paper §4.3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Velocity {
    pub alpha: f64,
    /// Weight γ of a γ²|w|² term added to eq. 7 (0 = the paper's).
    pub magnitude_weight: f64,
    pub tolerance: f64,
    pub max_iterations: u32,
    /// Pyramid levels above the image grid at which the flow is solved (0 = the image grid).
    pub coarsening: u32,
}

/// `[volume]`: paper §4.4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Volume {
    /// Particle radius R \[px\].
    pub radius: f64,
    /// Bed depth below the lowest surface point \[px\].
    pub bed_depth: f64,
    /// Support of the smoothing kernel of eq. 8 \[px\].
    pub smoothing_radius: f64,
    pub layers: Layers,
}

/// How `[volume]` stacks a column's particles between the bed and the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layers {
    /// At the bed + 2R·m, with the top particle on the surface (the paper's): the gap under the
    /// top is anywhere in [R, 3R).
    Lattice,
    /// round(depth/2R) + 1 particles evenly from the bed to the surface: no close pair under the
    /// top, so the start is nearer SPH equilibrium (spacing 2R·(1 ± 1/(2·layers))).
    Even,
    /// As `Even`, with the layers pre-compressed to the hydrostatic density of `[sph]`'s
    /// equation of state at their depth.
    Hydrostatic,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    Spring,
    Particles,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OnCflViolation {
    Substep,
    Error,
}

/// `[sph]`: paper §5.1–5.2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sph {
    pub rest_density: f64,
    pub support_factor: f64,
    pub dt: f64,
    pub speed_of_sound: f64,
    pub gamma: f64,
    pub viscosity: f64,
    pub gravity: [f64; 3],
    pub boundary: Boundary,
    pub wall_stiffness: f64,
    pub wall_damping: f64,
    /// β of the contact impulses (eq. 17).
    pub contact_beta: f64,
    /// Contact distance of the impulses, in particle radii R (the paper's: 2).
    pub contact_distance: f64,
    pub on_cfl_violation: OnCflViolation,
    pub max_speed: f64,
    /// Which water SPH simulates: all of it, or only the water near the solids.
    pub region: SphRegion,
    /// `region = "solids"`: columns within this of a solid's footprint are simulated \[h\].
    pub region_margin: f64,
}

/// `preset`: a point on the measured speed–accuracy front ([`crate::presets`]), or none.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PresetName {
    None,
    Preview,
    Balanced,
    Film,
}

/// `sph.region`: the water the SPH simulates ([`crate::sim::region`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SphRegion {
    All,
    Solids,
}

/// `[correct]`: paper §5.3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Correct {
    pub enabled: bool,
    pub mode: CorrectMode,
    /// "nudge": frames over which a height error is drifted away (≥ 1).
    pub height_relaxation: f64,
    /// "nudge": frames over which the depth-averaged flow is relaxed toward the video's (≥ 1).
    pub velocity_relaxation: f64,
    /// Knot spacing of the levels' horizontal B-spline, in column spacings (≥ 1).
    pub level_smoothing: f64,
    /// "nudge": the forcing is 0 within this of a solid horizontally, full at twice it \[px\].
    pub taper: f64,
    pub icp_points: IcpPoints,
    pub icp_max_iterations: u32,
    pub icp_tolerance: f64,
    pub normal_neighbours: u32,
    pub max_correspondence: f64,
    pub trim_fraction: f64,
    pub match_radius: f64,
    pub splash_threshold: f64,
    pub merged_velocity: MergedVelocity,
    pub solid_margin: f64,
}

/// The velocity a matched pair of `"replace"`'s merge takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MergedVelocity {
    /// The mean of the simulated and the video particle's (the paper's).
    Mean,
    /// The video particle's.
    Video,
}

/// How `[correct]` couples the video to the simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CorrectMode {
    /// A drift restores the video's surface and forces relax the flow toward the video's; no
    /// particle is replaced.
    Nudge,
    /// The paper's Algorithm 1: ICP and the merge replace the state by the video's particles.
    Replace,
}

/// Which particles `[correct]` aligns by ICP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IcpPoints {
    /// The highest particle of each 2R column of both clouds.
    Surface,
    /// Every particle of both clouds.
    All,
}

/// `[mesh]`: paper §5.4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    pub enabled: bool,
    pub particles: MeshParticles,
    pub cell_size: f64,
    pub iso: f64,
    pub smoothing_length: f64,
}

/// Which particles `[mesh]` turns into the fluid surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshParticles {
    /// Every fluid and splash particle: a closed surface around all the water.
    All,
    /// The band under each column's top, the splashes and the side walls.
    Band,
}

/// `[render]`: paper §5.4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Render {
    pub enabled: bool,
    pub scale: f64,
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub fov_deg: f64,
    pub mp4: bool,
    pub water: RenderWater,
}

/// How `[render]` colours the water.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RenderWater {
    /// The video frame projected straight down onto it (`render::raster::Projection`).
    Video,
    /// One water blue.
    Flat,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolidShape {
    Box,
    Sphere,
    Mesh,
}

/// One `[[solid]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    pub name: String,
    pub shape: SolidShape,
    /// Box edge lengths \[px\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    /// Sphere radius \[px\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// OBJ file of a mesh solid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Density relative to `sph.rest_density`.
    pub relative_density: f64,
    /// Centre \[px\].
    pub position: [f64; 3],
    /// Roll, pitch, yaw \[degrees\].
    #[serde(default)]
    pub orientation_deg: [f64; 3],
    /// [px/s].
    #[serde(default)]
    pub velocity: [f64; 3],
    /// [rad/s].
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Moved by the water and gravity, or on a path ([`crate::sim::script`]); written only when
    /// scripted.
    #[serde(default, skip_serializing_if = "SolidMotion::is_dynamic")]
    pub motion: SolidMotion,
    /// \[s\] from the clip's start: the solid enters at the first frame boundary at or after
    /// this time (0: from the first frame); written only when later.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub enter_time: f64,
    /// `motion = "scripted"`: the path's keys, in increasing time (none: the solid moves on from
    /// `position` at `velocity` and `angular_velocity`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keyframes: Vec<PathKey>,
}

/// How a solid moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolidMotion {
    /// By the water's forces and gravity.
    #[default]
    Dynamic,
    /// On its path; the water feels it, it feels nothing back.
    Scripted,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl SolidMotion {
    fn is_dynamic(&self) -> bool {
        *self == SolidMotion::Dynamic
    }
}

/// One key of a scripted solid's path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathKey {
    /// \[s\] from the clip's start.
    pub time: f64,
    /// Centre \[px\].
    pub position: [f64; 3],
    /// Roll, pitch, yaw \[degrees\].
    #[serde(default)]
    pub orientation_deg: [f64; 3],
}

/// Most samples a solid may have at the fluid's spacing (the demo's box: 640): as many as its
/// particle ids can name ([`crate::ids::SAMPLES_PER_SOLID`], 2²⁰).
pub const MAX_SOLID_SAMPLES: f64 = crate::ids::SAMPLES_PER_SOLID as f64;
