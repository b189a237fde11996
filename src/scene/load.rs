//! Reading a scene: the user's TOML laid over the annotated defaults (`default.toml`) key by
//! key, a preset's keys between them (`crate::presets`), unknown keys and duplicate keys refused
//! by name; then [`Scene::validate`].

use std::path::Path;

use super::*;

/// Keys whose table value replaces the default whole instead of being merged into it.
const REPLACED_WHOLE: &[&str] = &["sfs.light"];

/// Lays `user` over `base`, refusing keys `base` does not have and values of another type.
/// Keys a scene may give that the defaults leave out (unset: `None`).
const OPTIONAL_KEYS: &[&str] = &["sfs.view_azimuth_deg", "video.camera"];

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
}
