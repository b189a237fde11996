//! Every numeric scene key at 0, −1, 1e9 and NaN (arrays at all zeros and all 1e9), each laid
//! over a 24×16 synthetic clip's scene and recorded through every stage for 2 frames: either
//! validation refuses it naming the key, or the run ends, recorded or stopped with a clear error
//! after the frames before it, never with a panic. Found by this probe and mended: speed of
//! sound, viscosity, gravity or dt at extremes that asked millions of substeps a frame (runs
//! that never ended), and kernel support, eq. 8 smoothing radius or mesh cell at 1e9 (panics).

use vsph::pipeline::{self, Input, Output};
use vsph::scene::Scene;
use vsph::synth::{Preset, SynthSpec, scene_light};

/// (table, key, is an array) of every numeric key of the default scene (solids aside).
fn numeric_keys() -> Vec<(String, String, bool)> {
    let table: toml::Table = toml::from_str(&Scene::default().to_toml()).unwrap();
    let mut keys = Vec::new();
    for (name, section) in &table {
        let toml::Value::Table(section) = section else { continue };
        for (key, value) in section {
            let numeric = |v: &toml::Value| matches!(v, toml::Value::Integer(_) | toml::Value::Float(_));
            match value {
                v if numeric(v) => keys.push((name.clone(), key.clone(), false)),
                toml::Value::Array(a) if !a.is_empty() && a.iter().all(numeric) => {
                    keys.push((name.clone(), key.clone(), true))
                }
                _ => {}
            }
        }
    }
    keys
}

#[test]
fn every_numeric_key_at_its_extremes_is_refused_by_name_or_runs_without_panic() {
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height, spec.frames) = (24, 16, 2);
    let light = match scene_light(&spec) {
        vsph::scene::Light::Gradient { ps, qs } => format!("light = {{ ps = {ps}, qs = {qs} }}"),
        other => panic!("{other:?}"),
    };
    let dir = crate::common::scratch("scene-extremes");
    let keys = numeric_keys();
    assert!(keys.len() > 50, "{} numeric keys", keys.len());
    let (mut refused, mut ran, mut stopped) = (0, 0, 0);
    for (table, key, array) in &keys {
        let values: &[&str] = if *array { &["[0.0, 0.0, 0.0]", "[1e9, 1e9, 1e9]"] } else { &["0", "-1", "1e9", "nan"] };
        for value in values {
            let line = format!("{key} = {value}");
            let text = if table == "sfs" {
                format!("[sfs]\n{light}\n{line}\n")
            } else {
                format!("[sfs]\n{light}\n[{table}]\n{line}\n")
            };
            let scene = match Scene::from_toml_str(&text) {
                Ok(s) => s,
                Err(e) => {
                    let e = e.to_string();
                    assert!(e.contains(key.as_str()), "{table}.{line} refused without naming the key: {e}");
                    refused += 1;
                    continue;
                }
            };
            let out = Output { path: dir.join("run.mcap"), ..Default::default() };
            match pipeline::record(&Input::Synth(spec.clone()), &scene, None, &out) {
                Ok(_) => ran += 1,
                Err(e) => {
                    let e = format!("{e:#}");
                    assert!(!e.contains("panic"), "{table}.{line} panicked: {e}");
                    stopped += 1;
                }
            }
            let _ = std::fs::remove_file(dir.join("run.partial.mcap"));
        }
    }
    eprintln!("{} keys: {refused} values refused by name, {ran} ran, {stopped} stopped with an error", keys.len());
    assert!(refused > 0 && ran > 0);
}
