//! The presets: `preset = "preview" | "balanced" | "film"` in a scene (or `vsph record
//! --preset`), each a point on the speed–accuracy front that `vsph bench sweep` measures
//! (docs/trade.md). A preset's scene keys (`src/scene/presets.toml`; every
//! preset sets the same keys) are laid over the defaults before a file's own keys when the file
//! names it, so the file can still set any key; `--preset` on the command line lays them over
//! the scene, so the flag wins.
//!
//! `vsph record --budget-ms N` picks the most accurate preset whose predicted time per frame
//! fits: the preset's measured milliseconds per frame (from a sweep of this machine given with
//! `--front`, else the figures measured when the presets were chosen, in the same file) scaled
//! by the clip's pixels over the measured clip's (the particles, and with them every stage
//! after the reconstruction, grow with the pixels).

use std::path::Path;

/// The presets' keys and measured times.
pub const PRESETS_TOML: &str = include_str!("scene/presets.toml");

/// The presets, the most accurate last.
pub const NAMES: [&str; 3] = ["preview", "balanced", "film"];

fn table() -> toml::Table {
    PRESETS_TOML.parse().expect("the presets file parses")
}

/// The scene keys of preset `name` (`None`: no such preset).
pub fn overlay(name: &str) -> Option<toml::Table> {
    table().get(name)?.get("scene")?.as_table().cloned()
}

/// A preset's time per frame as measured: milliseconds at `size`, with `source` saying where.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub name: &'static str,
    pub ms_per_frame: f64,
    pub size: (u32, u32),
    pub source: String,
}

/// The times the presets were chosen by (`src/scene/presets.toml`).
pub fn built_in() -> Vec<Measured> {
    let t = table();
    NAMES
        .iter()
        .map(|&name| {
            let p = &t[name];
            let size = p["measured_size"].as_array().expect("a size");
            Measured {
                name,
                ms_per_frame: p["ms_per_frame"].as_float().expect("a time"),
                size: (size[0].as_integer().expect("w") as u32, size[1].as_integer().expect("h") as u32),
                source: format!(
                    "measured on {} cores ({})",
                    p["measured_cores"],
                    p["measured_on"].as_str().unwrap_or("")
                ),
            }
        })
        .collect()
}

/// A sweep's CSV that cannot serve as the front.
#[derive(Debug, thiserror::Error)]
pub enum FrontError {
    #[error("cannot read the sweep's CSV {}", path.display())]
    Read {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("the sweep's CSV {}: {what}", path.display())]
    Malformed { path: std::path::PathBuf, what: String },
}

/// The columns of a sweep's CSV that the presets' budget reads: `vsph bench sweep` writes its
/// header with these names (`bench::sweep::csv`) and [`from_front`] finds its figures by them.
pub mod sweep_columns {
    /// The knob a row moves (`preset` for the presets' rows).
    pub const KNOB: &str = "knob";
    /// The knob's value (a preset's name).
    pub const VALUE: &str = "value";
    /// The frame size the row was measured at \[px\].
    pub const WIDTH: &str = "width";
    pub const HEIGHT: &str = "height";
    /// The whole pipeline's median time per frame \[ms\].
    pub const TOTAL_MS: &str = "total_ms";
}

/// The presets' times from a `vsph bench sweep` CSV: the rows of knob `preset`.
pub fn from_front(path: &Path) -> Result<Vec<Measured>, FrontError> {
    let malformed = |what: String| FrontError::Malformed { path: path.to_path_buf(), what };
    let text = std::fs::read_to_string(path).map_err(|source| FrontError::Read { path: path.to_path_buf(), source })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| malformed(format!("no `{name}` column (not a sweep.csv)")))
    };
    use sweep_columns::{HEIGHT, KNOB, TOTAL_MS, VALUE, WIDTH};
    let (knob, value, total) = (col(KNOB)?, col(VALUE)?, col(TOTAL_MS)?);
    let (width, height) = (col(WIDTH)?, col(HEIGHT)?);
    let mut out = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let Some(&name) = NAMES.iter().find(|n| f.get(knob) == Some(&"preset") && f.get(value) == Some(*n)) else {
            continue;
        };
        let num = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok());
        let (Some(ms), Some(w), Some(h)) = (num(total), num(width), num(height)) else { continue };
        // A time that is no time, or a frame of no pixels, would pick any preset.
        let frame = 1.0..=16_384.0;
        let usable = ms.is_finite() && ms > 0.0 && frame.contains(&w) && frame.contains(&h);
        if !usable {
            return Err(malformed(format!(
                "the {name} row has total_ms {ms} at {w}x{h}: a time per frame is a positive number, a frame 1 to 16384 px a side"
            )));
        }
        out.push(Measured {
            name,
            ms_per_frame: ms,
            size: (w as u32, h as u32),
            source: format!("{}", path.display()),
        });
    }
    if out.is_empty() {
        return Err(malformed("holds no preset rows (run `vsph bench sweep --knobs preset`)".into()));
    }
    Ok(out)
}

/// What `--budget-ms` picked.
#[derive(Clone, Debug, PartialEq)]
pub struct Pick {
    pub name: &'static str,
    pub predicted_ms: f64,
    /// Whether the prediction fits the budget (else the fastest preset was taken).
    pub fits: bool,
    pub source: String,
}

/// The most accurate preset of `measured` whose time scaled to a `size` clip fits `budget_ms`;
/// the fastest if none does.
pub fn pick(budget_ms: f64, size: (u32, u32), measured: &[Measured]) -> Pick {
    let predicted = |m: &Measured| {
        let scale = f64::from(size.0) * f64::from(size.1) / (f64::from(m.size.0) * f64::from(m.size.1));
        m.ms_per_frame * scale
    };
    let ranked = |m: &Measured| NAMES.iter().position(|n| *n == m.name).unwrap_or(0);
    let mut by_accuracy: Vec<&Measured> = measured.iter().collect();
    by_accuracy.sort_by_key(|m| std::cmp::Reverse(ranked(m)));
    let chosen = by_accuracy.iter().find(|m| predicted(m) <= budget_ms).map(|m| (m, true));
    let (m, fits) = chosen.unwrap_or_else(|| {
        let fastest = measured.iter().min_by(|a, b| predicted(a).total_cmp(&predicted(b))).expect("some preset");
        (by_accuracy.iter().find(|m| m.name == fastest.name).expect("listed"), false)
    });
    Pick { name: m.name, predicted_ms: predicted(m), fits, source: m.source.clone() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_a_valid_scene_and_has_a_measured_time() {
        for name in NAMES {
            assert!(overlay(name).is_some(), "{name}");
            let scene = crate::scene::Scene::from_toml_str(&format!("preset = \"{name}\"")).unwrap();
            assert_ne!(scene, crate::scene::Scene::default(), "{name} changes nothing");
        }
        // Every preset sets the same keys, so that one laid over another is that one.
        let keys = |name: &str| {
            let t = overlay(name).unwrap();
            let mut k: Vec<String> = t
                .iter()
                .flat_map(|(table, v)| v.as_table().unwrap().keys().map(move |key| format!("{table}.{key}")))
                .collect();
            k.sort();
            k
        };
        assert!(NAMES.iter().all(|n| keys(n) == keys("film")), "{:?}", NAMES.map(keys));
        let times = built_in();
        assert_eq!(times.len(), 3);
        assert!(
            times.windows(2).all(|w| w[0].ms_per_frame < w[1].ms_per_frame),
            "slower presets are more accurate: {times:?}"
        );
    }

    #[test]
    fn the_budget_takes_the_most_accurate_preset_that_fits() {
        let m = |name, ms| Measured { name, ms_per_frame: ms, size: (100, 100), source: String::new() };
        let front = [m("preview", 100.0), m("balanced", 300.0), m("film", 900.0)];
        assert_eq!(pick(1000.0, (100, 100), &front).name, "film");
        assert_eq!(pick(500.0, (100, 100), &front).name, "balanced");
        // A clip of twice the pixels takes twice the time.
        let p = pick(500.0, (200, 100), &front);
        assert_eq!((p.name, p.predicted_ms, p.fits), ("preview", 200.0, true));
        let none = pick(10.0, (100, 100), &front);
        assert_eq!((none.name, none.fits), ("preview", false));
    }
}
