//! The scene configuration: one TOML table per stage and `[[solid]]` entries.
//!
//! The annotated default scene (`src/scene_default.toml`, printed by `vsph scene --default`) is
//! the single source of every default: a user's file is laid over it key by key, unknown keys
//! are refused by name, and [`Scene::validate`] names the key, the value and the allowed range
//! of anything out of range ("sph.dt = -1: must be > 0"). Failures are [`SceneError`]s that
//! carry the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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
pub const DEFAULT_SCENE_TOML: &str = include_str!("scene_default.toml");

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
    /// Frames per second when the input carries no rate [Hz].
    pub fps: f64,
    /// Physical size of one pixel [m/px].
    pub metres_per_pixel: f64,
    /// First input frame used.
    pub first_frame: u32,
    /// Frames used after the stride; 0 = all.
    pub frame_count: u32,
    /// Use every stride-th frame.
    pub stride: u32,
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
    /// Initial depth Z⁰ [px].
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
    /// Particle radius R [px].
    pub radius: f64,
    /// Bed depth below the lowest surface point [px].
    pub bed_depth: f64,
    /// Support of the smoothing kernel of eq. 8 [px].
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
    /// `region = "solids"`: columns within this of a solid's footprint are simulated [h].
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
    /// "nudge": the forcing is 0 within this of a solid horizontally, full at twice it [px].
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
    /// Box edge lengths [px].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    /// Sphere radius [px].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// OBJ file of a mesh solid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Density relative to `sph.rest_density`.
    pub relative_density: f64,
    /// Centre [px].
    pub position: [f64; 3],
    /// Roll, pitch, yaw [degrees].
    #[serde(default)]
    pub orientation_deg: [f64; 3],
    /// [px/s].
    #[serde(default)]
    pub velocity: [f64; 3],
    /// [rad/s].
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// Most samples a solid may have at the fluid's spacing (the demo's box: 640).
pub const MAX_SOLID_SAMPLES: f64 = 1e7;

/// Keys whose table value replaces the default whole instead of being merged into it.
const REPLACED_WHOLE: &[&str] = &["sfs.light"];

/// Lays `user` over `base`, refusing keys `base` does not have and values of another type.
/// Keys a scene may give that the defaults leave out (unset: `None`).
const OPTIONAL_KEYS: &[&str] = &["sfs.view_azimuth_deg"];

fn merge(base: &mut toml::Table, user: toml::Table, prefix: &str) -> Result<()> {
    for (key, value) in user {
        let path = if prefix.is_empty() { key.clone() } else { format!("{prefix}.{key}") };
        if prefix.is_empty() && key == "solid" {
            base.insert(key, value);
            continue;
        }
        if !base.contains_key(&key) && OPTIONAL_KEYS.contains(&path.as_str()) {
            base.insert(key, value);
            continue;
        }
        let Some(slot) = base.get_mut(&key) else {
            let optional = OPTIONAL_KEYS.iter().filter_map(|k| k.strip_prefix(&format!("{prefix}.")));
            let known: Vec<&str> = base.keys().map(String::as_str).chain(optional).collect();
            return Err(SceneError::UnknownKey { key: path, known: known.join(", ") });
        };
        match (slot, value) {
            (toml::Value::Table(b), toml::Value::Table(u)) if !REPLACED_WHOLE.contains(&path.as_str()) => {
                merge(b, u, &path)?
            }
            (slot @ toml::Value::Float(_), toml::Value::Integer(i)) => *slot = toml::Value::Float(i as f64),
            // A value replaced whole may be a table or a name (`sfs.light = "estimate"`): the
            // scene's own types check it.
            (slot, value) if REPLACED_WHOLE.contains(&path.as_str()) => *slot = value,
            (slot, value) if slot.same_type(&value) => *slot = value,
            (slot, value) => {
                return Err(SceneError::WrongType { key: path, value: value.to_string(), expected: slot.type_str() });
            }
        }
    }
    Ok(())
}

/// A TOML error in one line: where, and what (a duplicate key, a missing quote).
fn syntax_message(e: &toml::de::Error) -> String {
    let text = e.to_string();
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    match (lines.first(), lines.last()) {
        (Some(first), Some(last)) if first != last => format!("{first}: {last}"),
        (Some(first), _) => first.to_string(),
        _ => "invalid TOML".into(),
    }
}

/// The scene of the TOML `text` laid over `base`, validated; a `preset` in `text` is laid over
/// `base` first.
fn laid_over(base: toml::Table, text: &str) -> Result<Scene> {
    laid_over_with(base, text, None)
}

/// [`laid_over`] with `preset` (if any) in place of the text's own `preset` key: its keys under
/// the text's, over `base`.
fn laid_over_with(mut base: toml::Table, text: &str, preset: Option<&str>) -> Result<Scene> {
    let mut user: toml::Table = text.parse().map_err(|e: toml::de::Error| SceneError::Syntax(syntax_message(&e)))?;
    if let Some(name) = preset {
        user.insert("preset".into(), toml::Value::String(name.into()));
    }
    if let Some(name) = user.get("preset").and_then(toml::Value::as_str).filter(|n| *n != "none") {
        let overlay = crate::presets::overlay(name).ok_or_else(|| {
            SceneError::out_of_range(
                "preset",
                name,
                format!("must be one of none, {}", crate::presets::NAMES.join(", ")),
            )
        })?;
        merge(&mut base, overlay, "")?;
    }
    merge(&mut base, user, "")?;
    let scene: Scene = serde_path_to_error::deserialize(toml::Value::Table(base)).map_err(|e| {
        let key = e.path().to_string();
        let message = e.into_inner().message().to_string();
        let message = if message.contains("untagged enum Light") {
            "a light is \"estimate\", { ps = .., qs = .. } or { slant_deg = .., tilt_deg = .. }: one of them, alone"
                .to_string()
        } else {
            message
        };
        SceneError::Unreadable { key, message }
    })?;
    scene.validate()?;
    Ok(scene)
}

impl Default for Scene {
    fn default() -> Self {
        Scene::from_toml_str("").expect("the default scene is valid")
    }
}

impl Scene {
    /// The magnitude of `sph.gravity` in pixels per second squared.
    pub fn gravity_px(&self) -> f64 {
        self.sph.gravity.iter().map(|g| g * g).sum::<f64>().sqrt() / self.video.metres_per_pixel
    }

    /// Parses a scene from TOML laid over the defaults, and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        laid_over(DEFAULT_SCENE_TOML.parse().expect("default scene parses"), text)
    }

    /// This scene with the TOML `text` laid over it key by key (as a file is laid over the
    /// defaults), validated.
    pub fn overlaid(&self, text: &str) -> Result<Self> {
        laid_over(self.to_toml().parse().expect("a scene's TOML parses"), text)
    }

    /// As [`Self::from_toml_str`], with `preset` (if any) in place of the text's own `preset`
    /// key: laid over the defaults, under the text's keys (`vsph record --preset` with a scene
    /// file, whose own keys win).
    pub fn from_toml_str_with_preset(text: &str, preset: Option<&str>) -> Result<Self> {
        laid_over_with(DEFAULT_SCENE_TOML.parse().expect("default scene parses"), text, preset)
    }

    /// [`Self::from_file`] with `preset` as [`Self::from_toml_str_with_preset`] lays it.
    pub fn from_file_with_preset(path: &Path, preset: Option<&str>) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|source| SceneError::Read { path: path.to_path_buf(), source })?;
        Self::from_toml_str_with_preset(&text, preset)
            .map_err(|e| SceneError::InFile { path: path.to_path_buf(), source: Box::new(e) })
    }

    /// This scene with `preset`'s keys (if any) laid over it.
    pub fn with_preset(self, preset: Option<&str>) -> Result<Self> {
        match preset {
            Some(name) => self.overlaid(&format!("preset = \"{name}\"")),
            None => Ok(self),
        }
    }

    /// Reads and validates a scene file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|source| SceneError::Read { path: path.to_path_buf(), source })?;
        Self::from_toml_str(&text).map_err(|e| SceneError::InFile { path: path.to_path_buf(), source: Box::new(e) })
    }

    /// The complete scene as TOML (every key, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scenes serialise")
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<()> {
        let mut c = Checks::default();
        let v = &self.video;
        c.positive("video.fps", v.fps);
        c.positive("video.metres_per_pixel", v.metres_per_pixel);
        c.at_least("video.stride", v.stride.into(), 1.0);
        let s = &self.sfs;
        if let Some((ps, qs)) = s.light.gradient() {
            c.finite("sfs.light (P_s)", ps);
            c.finite("sfs.light (Q_s)", qs);
        }
        if let Light::Angles { slant_deg, .. } = s.light {
            c.range("sfs.light.slant_deg", slant_deg, 0.0, 89.999);
        }
        // Loops a scene sets the length of are bounded (each sweep or step costs a frame's solve).
        c.range("sfs.iterations", s.iterations.into(), 1.0, 10_000.0);
        c.range("sfs.global_gauss_newton", s.global_gauss_newton.into(), 0.0, 50.0);
        c.range("sfs.global_tolerance", s.global_tolerance, 1e-12, 0.5);
        c.positive("sfs.s0", s.s0);
        c.at_least("sfs.wn", s.wn, 0.0);
        c.finite("sfs.z0", s.z0);
        c.positive("sfs.global_lambda", s.global_lambda);
        c.range("sfs.mask_saturated", s.mask_saturated.into(), 1.0, 255.0);
        c.positive("sfs.mask_spread", s.mask_spread);
        c.range("sfs.mask_grow", s.mask_grow.into(), 0.0, 8.0);
        if let Some(v) = s.view_azimuth_deg {
            c.finite("sfs.view_azimuth_deg", v);
        }
        let cl = &self.clean;
        c.at_least("clean.k", cl.k.into(), 1.0);
        c.positive("clean.eps_d", cl.eps_d);
        c.odd("clean.fill_window", cl.fill_window);
        c.odd("clean.smooth_window", cl.smooth_window);
        let ve = &self.velocity;
        c.positive("velocity.alpha", ve.alpha);
        c.at_least("velocity.magnitude_weight", ve.magnitude_weight, 0.0);
        c.range("velocity.tolerance", ve.tolerance, 1e-12, 1.0);
        c.range("velocity.max_iterations", ve.max_iterations.into(), 1.0, 100_000.0);
        c.range("velocity.coarsening", ve.coarsening.into(), 0.0, 6.0);
        let vo = &self.volume;
        c.positive("volume.radius", vo.radius);
        c.range("volume.bed_depth", vo.bed_depth, 1e-3, MAX_COLUMN_DEPTH);
        c.range("volume.smoothing_radius", vo.smoothing_radius, 0.0, 1e4);
        let p = &self.sph;
        c.positive("sph.rest_density", p.rest_density);
        c.range("sph.support_factor", p.support_factor, 1e-3, 8.0);
        c.positive("sph.dt", p.dt);
        c.positive("sph.speed_of_sound", p.speed_of_sound);
        c.at_least("sph.gamma", p.gamma, 1.0);
        c.at_least("sph.viscosity", p.viscosity, 0.0);
        for (i, g) in p.gravity.iter().enumerate() {
            c.finite(&format!("sph.gravity[{i}]"), *g);
        }
        c.at_least("sph.wall_stiffness", p.wall_stiffness, 0.0);
        c.at_least("sph.wall_damping", p.wall_damping, 0.0);
        c.positive("sph.max_speed", p.max_speed);
        c.range("sph.contact_beta", p.contact_beta, 0.0, 1.0);
        c.range("sph.contact_distance", p.contact_distance, 0.0, 2.0);
        c.range("sph.region_margin", p.region_margin, 1.0, 1e3);
        if p.region == SphRegion::Solids && self.correct.enabled && self.correct.mode == CorrectMode::Replace {
            c.inconsistent(
                "sph.region",
                "\"solids\" runs with correct.mode = \"nudge\" or correction off (\"replace\" replaces the whole state)",
            );
        }
        self.check_substeps(&mut c);
        self.check_compression(&mut c);
        if self.video.fps.is_finite() && p.dt.is_finite() && p.dt > 1.0 / self.video.fps {
            c.fail(SceneError::out_of_range(
                "sph.dt",
                p.dt,
                format!("must not exceed one frame (1/video.fps = {})", 1.0 / self.video.fps),
            ));
        }
        let co = &self.correct;
        c.range("correct.icp_max_iterations", co.icp_max_iterations.into(), 1.0, 10_000.0);
        c.positive("correct.icp_tolerance", co.icp_tolerance);
        c.at_least("correct.normal_neighbours", co.normal_neighbours.into(), 3.0);
        c.positive("correct.max_correspondence", co.max_correspondence);
        c.range("correct.trim_fraction", co.trim_fraction, 0.0, 0.999);
        c.positive("correct.match_radius", co.match_radius);
        c.positive("correct.splash_threshold", co.splash_threshold);
        c.at_least("correct.solid_margin", co.solid_margin, 0.0);
        c.at_least("correct.height_relaxation", co.height_relaxation, 1.0);
        c.at_least("correct.level_smoothing", co.level_smoothing, 1.0);
        c.at_least("correct.velocity_relaxation", co.velocity_relaxation, 1.0);
        c.at_least("correct.taper", co.taper, 0.0);
        let m = &self.mesh;
        c.range("mesh.cell_size", m.cell_size, 1e-3, 1e4);
        c.range("mesh.iso", m.iso, 1e-6, 1e6);
        c.positive("mesh.smoothing_length", m.smoothing_length);
        let r = &self.render;
        c.range("render.scale", r.scale, 0.01, 16.0);
        c.range("render.fov_deg", r.fov_deg, 1.0, 179.0);
        for (k, values) in [("render.eye", r.eye), ("render.target", r.target)] {
            values.iter().for_each(|&x| c.finite(k, x));
        }
        if r.eye == r.target {
            c.inconsistent("render.eye", "must differ from render.target (the camera looks from eye to target)");
        }
        for (i, solid) in self.solids.iter().enumerate() {
            let key = |k: &str| format!("solid[{i}].{k}");
            if solid.name.is_empty()
                || !solid.name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
            {
                c.fail(SceneError::out_of_range(
                    &key("name"),
                    format!("{:?}", solid.name),
                    "must be a non-empty name of letters, digits, _ or -",
                ));
            }
            c.positive(&key("relative_density"), solid.relative_density);
            match solid.shape {
                SolidShape::Box => match solid.size {
                    Some(size) => size.iter().for_each(|&e| c.positive(&key("size"), e)),
                    None => c.inconsistent(key("size"), "a box needs size = [x, y, z]"),
                },
                SolidShape::Sphere => match solid.radius {
                    Some(radius) => c.positive(&key("radius"), radius),
                    None => c.inconsistent(key("radius"), "a sphere needs radius"),
                },
                SolidShape::Mesh => {
                    if solid.path.is_none() {
                        c.inconsistent(key("path"), "a mesh solid needs path = \"file.obj\"");
                    }
                }
            }
            for (k, values) in [
                ("position", solid.position),
                ("velocity", solid.velocity),
                ("orientation_deg", solid.orientation_deg),
                ("angular_velocity", solid.angular_velocity),
            ] {
                values.iter().for_each(|&x| c.finite(&key(k), x));
            }
        }
        // A solid is sampled at the fluid's spacing: refused before it is, by the samples needed.
        let spacing = 2.0 * self.volume.radius;
        for (i, solid) in self.solids.iter().enumerate() {
            let volume = match (solid.shape, solid.size, solid.radius) {
                (SolidShape::Box, Some(s), _) => s.iter().product::<f64>(),
                (SolidShape::Sphere, _, Some(r)) => 4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
                _ => 0.0,
            };
            let samples = volume / spacing.powi(3);
            if spacing > 0.0 && samples > MAX_SOLID_SAMPLES {
                let key = if solid.shape == SolidShape::Box { "size" } else { "radius" };
                c.fail(SceneError::out_of_range(
                    &format!("solid[{i}].{key}"),
                    solid.size.map_or(solid.radius.unwrap_or(0.0).to_string(), |s| format!("{s:?}")),
                    format!(
                        "needs about {samples:.1e} samples at the fluid's spacing {spacing} px (some {:.0} GB); at most {MAX_SOLID_SAMPLES:.0e}",
                        samples * 100.0 / 1e9
                    ),
                ));
            }
        }
        for (i, a) in self.solids.iter().enumerate() {
            if self.solids[..i].iter().any(|b| b.name == a.name) {
                c.fail(SceneError::out_of_range(
                    &format!("solid[{i}].name"),
                    format!("{:?}", a.name),
                    "two solids have this name",
                ));
            }
        }
        c.finish()
    }
}

/// The most SPH substeps a video frame may take: more is a run that would not end (at
/// `sph.speed_of_sound = 1e9` the acoustic bound asks 16.7 million a frame).
pub const MAX_SUBSTEPS: f64 = 20_000.0;

impl Scene {
    /// Refuses settings whose time-step bounds at rest ask more than [`MAX_SUBSTEPS`] substeps a
    /// frame, naming the key that sets the tightest bound: the acoustic 0.4·h/c_s, the viscous
    /// 0.125·h²/ν and the force 0.25·√(h/|g|) (references.md), h the kernel support.
    fn check_substeps(&self, c: &mut Checks) {
        let p = &self.sph;
        let h = p.support_factor * 2.0 * self.volume.radius;
        let g = p.gravity.iter().map(|g| g * g).sum::<f64>().sqrt() / self.video.metres_per_pixel;
        let bounds = [
            ("sph.dt", p.dt),
            ("sph.speed_of_sound", 0.4 * h / p.speed_of_sound),
            ("sph.viscosity", if p.viscosity > 0.0 { 0.125 * h * h / p.viscosity } else { f64::INFINITY }),
            ("sph.gravity", if g > 0.0 { 0.25 * (h / g).sqrt() } else { f64::INFINITY }),
        ];
        let Some(&(key, step)) = bounds.iter().filter(|b| b.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)) else {
            return;
        };
        let substeps = 1.0 / (self.video.fps * step);
        if substeps.is_finite() && substeps > MAX_SUBSTEPS && step > 0.0 {
            c.inconsistent(
                key,
                format!(
                    "asks {substeps:.0} substeps a frame (a time step of {step:.3e} s at {} fps); at most {MAX_SUBSTEPS}",
                    self.video.fps
                ),
            );
        }
    }
}

/// The deepest water column [px] a run may hold: deeper than any video frame's height field
/// over its bed; the volume stage refuses a deeper one by name.
pub const MAX_COLUMN_DEPTH: f64 = 1024.0;

/// The largest density excess the Tait equation may ask at [`MAX_COLUMN_DEPTH`]: the
/// hydrostatic layering stacks a column's layers closer by about that fraction, and at about
/// 100 % they touch (a table of layers that never reaches the bed).
const MAX_COMPRESSION: f64 = 0.5;

impl Scene {
    /// Refuses a gravity (in px/s², through `video.metres_per_pixel`) and speed of sound under
    /// which the Tait equation compresses water at [`MAX_COLUMN_DEPTH`] by more than
    /// [`MAX_COMPRESSION`]: ρ/ρ₀ = (1 + γ·g·d/c_s²)^(1/γ) (hydrostatic pressure ρ₀gd, B = ρ₀c_s²/γ).
    /// 1.4 % at 60 px and 16 % at 1024 px at the defaults; 52 % at `video.metres_per_pixel =
    /// 0.001` (refused); `1e-7` asked 460 % and a layering whose gaps never reached the bed.
    fn check_compression(&self, c: &mut Checks) {
        let p = &self.sph;
        let g = p.gravity.iter().map(|g| g * g).sum::<f64>().sqrt() / self.video.metres_per_pixel;
        let excess =
            (1.0 + p.gamma * g * MAX_COLUMN_DEPTH / (p.speed_of_sound * p.speed_of_sound)).powf(1.0 / p.gamma) - 1.0;
        if excess.is_finite() && excess > MAX_COMPRESSION {
            c.inconsistent(
                "video.metres_per_pixel",
                format!(
                    "gravity of {g:.3e} px/s² with sph.speed_of_sound = {} px/s compresses water by {:.0} % at {MAX_COLUMN_DEPTH} px depth (at most {:.0} %): give a larger video.metres_per_pixel or sph.speed_of_sound",
                    p.speed_of_sound,
                    100.0 * excess,
                    100.0 * MAX_COMPRESSION
                ),
            );
        }
    }
}

/// Collects range violations; the first one becomes the error.
#[derive(Default)]
struct Checks {
    errors: Vec<SceneError>,
}

impl Checks {
    fn fail(&mut self, e: SceneError) {
        self.errors.push(e);
    }
    fn inconsistent(&mut self, key: impl Into<String>, rule: impl Into<String>) {
        self.fail(SceneError::Inconsistent { key: key.into(), rule: rule.into() });
    }
    fn finite(&mut self, key: &str, v: f64) {
        if !v.is_finite() {
            self.fail(SceneError::out_of_range(key, v, "must be a finite number"));
        }
    }
    fn positive(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.fail(SceneError::out_of_range(key, v, "must be > 0"));
        }
    }
    fn at_least(&mut self, key: &str, v: f64, min: f64) {
        if !(v.is_finite() && v >= min) {
            self.fail(SceneError::out_of_range(key, v, format!("must be >= {min}")));
        }
    }
    fn range(&mut self, key: &str, v: f64, lo: f64, hi: f64) {
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(SceneError::out_of_range(key, v, format!("must be in [{lo}, {hi}]")));
        }
    }
    fn odd(&mut self, key: &str, v: u32) {
        if v.is_multiple_of(2) {
            self.fail(SceneError::out_of_range(key, v, "must be an odd number >= 1"));
        }
    }
    fn finish(self) -> Result<()> {
        match self.errors.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cameras_view_is_an_optional_key_that_reads_back() {
        let s = Scene::from_toml_str("[sfs]\nview_azimuth_deg = 270.0\n").unwrap();
        assert_eq!(s.sfs.view_azimuth_deg, Some(270.0));
        assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
        assert_eq!(Scene::default().sfs.view_azimuth_deg, None);
        let e = Scene::from_toml_str("[sfs]\nview_azimuth = 270.0\n").unwrap_err().to_string();
        assert!(e.contains("view_azimuth_deg"), "{e}");
        assert!(Scene::from_toml_str("[sfs]\nview_azimuth_deg = nan\n").is_err());
    }

    #[test]
    fn default_scene_is_complete_and_valid() {
        let s = Scene::default();
        assert_eq!(s.sph.dt, 0.001);
        assert_eq!(s.sfs.light, Light::Named(LightName::Estimate));
        assert_eq!(s.clean.k, 30);
        // The printed complete scene reads back to the same scene.
        assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn user_keys_override_and_integers_widen() {
        let s = Scene::from_toml_str("[sph]\ndt = 1\n[video]\nfps = 0.5\n").unwrap();
        assert_eq!(s.sph.dt, 1.0);
        let s = Scene::from_toml_str("[sfs]\nlight = { slant_deg = 45.0, tilt_deg = 0.0 }\n").unwrap();
        let (ps, qs) = s.sfs.light.gradient().unwrap();
        assert!((ps - 1.0).abs() < 1e-12 && qs.abs() < 1e-12);
        let s = Scene::from_toml_str("[sfs]\nlight = \"estimate\"\n").unwrap();
        assert_eq!((s.sfs.light, s.sfs.light.gradient()), (Light::Named(LightName::Estimate), None));
        assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
        assert!(Scene::from_toml_str("[sfs]\nlight = \"guess\"\n").is_err());
    }

    #[test]
    fn errors_name_the_key_value_and_range() {
        let e = Scene::from_toml_str("[sph]\ndt = -1.0\n").unwrap_err().to_string();
        assert_eq!(e, "sph.dt = -1: must be > 0");
        let e = Scene::from_toml_str("[sph]\nbogus = 3\n").unwrap_err().to_string();
        assert!(e.starts_with("unknown key `sph.bogus`"), "{e}");
        let e = Scene::from_toml_str("[sfs]\nmethod = \"magic\"\n").unwrap_err().to_string();
        assert!(e.starts_with("sfs.method: unknown variant `magic`"), "{e}");
        let e = Scene::from_toml_str("[clean]\nk = \"many\"\n").unwrap_err().to_string();
        assert!(e.starts_with("clean.k = \"many\": expected a integer"), "{e}");
        let e = Scene::from_toml_str(
            "[[solid]]\nname = \"b\"\nshape = \"box\"\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("solid[0].size"), "{e}");
        let e = Scene::from_toml_str("[[solid]]\nname = \"b\"\nshape = \"sphere\"\nradius = 2.0\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\ncolour = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `colour`"), "{e}");
    }

    /// Time-step bounds that would ask more substeps a frame than a run can take are refused
    /// naming the key (at 1e9 each of these ran for effectively ever: found by a probe of every
    /// key at 0, −1, 1e9 and NaN), and the defaults' 40 substeps pass.
    #[test]
    fn settings_asking_endless_substeps_are_refused_by_name() {
        for (toml, key) in [
            ("[sph]\nspeed_of_sound = 1e9\n", "sph.speed_of_sound"),
            ("[sph]\nviscosity = 1e9\n", "sph.viscosity"),
            ("[sph]\ngravity = [1e9, 1e9, 1e9]\n", "sph.gravity"),
            ("[sph]\ndt = 1e-9\n", "sph.dt"),
        ] {
            let e = Scene::from_toml_str(toml).unwrap_err().to_string();
            assert!(e.starts_with(key) && e.contains("substeps a frame"), "{toml}: {e}");
        }
        for (toml, key) in [
            ("[sph]\nsupport_factor = 1e9\n", "sph.support_factor"),
            ("[volume]\nsmoothing_radius = 1e9\n", "volume.smoothing_radius"),
            ("[mesh]\ncell_size = 1e9\n", "mesh.cell_size"),
        ] {
            assert!(Scene::from_toml_str(toml).unwrap_err().to_string().starts_with(key), "{toml}");
        }
        assert!(Scene::from_toml_str("[sph]\nspeed_of_sound = 20000.0\n").is_ok(), "400 substeps a frame are fine");
    }

    /// Scenes a hostile run got past validation: a NaN eye, an eye on the target (every frame
    /// sky), a NaN orientation (later a misleading "NaN in particle attribute x").
    #[test]
    fn validation_names_the_camera_and_orientation_keys() {
        let key = |toml: &str| Scene::from_toml_str(toml).unwrap_err().key().map(str::to_string);
        assert_eq!(key("[render]\neye = [nan, 0.0, 1.0]\n").as_deref(), Some("render.eye"));
        assert_eq!(key("[render]\neye = [1.0, 2.0, 3.0]\ntarget = [1.0, 2.0, 3.0]\n").as_deref(), Some("render.eye"));
        let solid = "[[solid]]\nname = \"b\"\nshape = \"sphere\"\nradius = 2.0\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\n";
        let e = Scene::from_toml_str(&format!("{solid}orientation_deg = [0.0, nan, 0.0]\n")).unwrap_err();
        assert_eq!(e.to_string(), "solid[0].orientation_deg = NaN: must be a finite number");
        assert_eq!(key("[sph]\ndt = 0.5\n").as_deref(), Some("sph.dt"));
    }
}
