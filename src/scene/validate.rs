//! A scene's values checked against their allowed ranges and against each other before any
//! work starts: every key's own range, loops bounded, and the settings whose cost or physics a
//! run could not survive (the time-step bounds' substeps, the Tait compression at the deepest
//! column) refused by the key that sets them.

use super::*;

impl Scene {
    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<()> {
        let mut c = Checks::default();
        let v = &self.video;
        c.positive("video.fps", v.fps);
        c.positive("video.metres_per_pixel", v.metres_per_pixel);
        c.at_least("video.stride", v.stride.into(), 1.0);
        if let Some(cam) = &v.camera {
            c.range("video.camera.fov_deg", cam.fov_deg, 1.0, 170.0);
            match (cam.tilt_deg, cam.horizon_row) {
                (Some(tilt), None) => c.range("video.camera.tilt_deg", tilt, 1.0, 90.0),
                (None, Some(row)) => c.finite("video.camera.horizon_row", row),
                _ => c.inconsistent("video.camera", "give one of tilt_deg and horizon_row"),
            }
            if let Some(size) = cam.plate_size {
                c.at_least("video.camera.plate_size", f64::from(size[0].min(size[1])), 1.0);
            }
        }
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
            c.range(&key("enter_time"), solid.enter_time, 0.0, 1e6);
            if solid.motion == SolidMotion::Dynamic && !solid.keyframes.is_empty() {
                c.inconsistent(key("keyframes"), "only a solid with motion = \"scripted\" follows keyframes");
            }
            if solid.keyframes.len() == 1 {
                c.inconsistent(
                    key("keyframes"),
                    "a path needs two keyframes or more (none: the solid moves on at its velocity)",
                );
            }
            for (k, frame) in solid.keyframes.iter().enumerate() {
                let at = |f: &str| key(&format!("keyframes[{k}].{f}"));
                c.finite(&at("time"), frame.time);
                frame.position.iter().for_each(|&x| c.finite(&at("position"), x));
                frame.orientation_deg.iter().for_each(|&x| c.finite(&at("orientation_deg"), x));
                if k > 0 && frame.time.partial_cmp(&solid.keyframes[k - 1].time) != Some(std::cmp::Ordering::Greater) {
                    c.inconsistent(at("time"), "keyframe times must increase");
                }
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
        if self.solids.len() > crate::ids::MAX_SOLIDS as usize {
            c.inconsistent(
                "solid",
                format!(
                    "{} solids: at most {} (as many as particle ids can name)",
                    self.solids.len(),
                    crate::ids::MAX_SOLIDS
                ),
            );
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
    /// Refuses settings whose time-step bounds at rest ([`StepBounds`], h the kernel support)
    /// ask more than [`MAX_SUBSTEPS`] substeps a frame, naming the key that sets the tightest:
    /// `sph.dt` itself, or the key of the tightest bound.
    fn check_substeps(&self, c: &mut Checks) {
        let p = &self.sph;
        let h = p.support_factor * 2.0 * self.volume.radius;
        let bounds = StepBounds::new(h, p.speed_of_sound, 0.0, p.viscosity, self.gravity_px());
        let (key, step) = match bounds.tightest() {
            Some((bound, step)) if step < p.dt => (bound.key(), step),
            _ => ("sph.dt", p.dt),
        };
        if !step.is_finite() {
            return;
        }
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

/// The deepest water column \[px\] a run may hold: deeper than any video frame's height field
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
        let g = self.gravity_px();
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
