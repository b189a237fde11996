//! Speed against accuracy: `vsph bench sweep` writes the table and the Pareto charts with the
//! errors each knob moves; the presets are scenes laid under a file's keys; `--budget-ms`
//! picks the most accurate preset that fits and says so; a run builds only what its scene asks
//! for.

use crate::common::{self, assert_clean_error, scratch, stderr, vsph};

use vsph::log::reader::LogReader;
use vsph::scene::{Scene, SphRegion};

#[test]
fn the_sweep_writes_its_table_and_charts_with_each_points_errors() {
    let dir = scratch("sweep");
    let args = [
        "bench",
        "sweep",
        "--size",
        "48x40",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--knobs",
        "base,correct,preset",
        "--out",
        "s",
    ];
    let o = vsph(&dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("s/sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    eprintln!("{csv}");
    assert!(rows.iter().all(|r| r.len() == header.len()), "ragged rows");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let value = |row: &[&str], name: &str| row[col(name)].parse::<f64>().unwrap_or(f64::NAN);
    let labels: Vec<String> = rows.iter().map(|r| format!("{} {}", r[0], r[1])).collect();
    assert_eq!(labels, ["base defaults", "correct off", "preset preview", "preset balanced", "preset film"]);
    for (r, l) in rows.iter().zip(&labels) {
        assert_eq!((value(r, "width"), value(r, "height")), (48.0, 40.0), "{l}");
        for c in [
            "sph_ms",
            "total_ms",
            "height_error",
            "velocity_error",
            "level_px",
            "solid_px",
            "mesh_px",
            "bytes_per_frame",
        ] {
            assert!(value(r, c).is_finite(), "{l}: {c} = {}", r[col(c)]);
        }
    }
    // Without correction the solid is on its uncorrected path, and no prediction is made.
    assert_eq!(value(&rows[1], "solid_px"), 0.0);
    assert!(value(&rows[1], "prediction_px").is_nan() && value(&rows[0], "prediction_px").is_finite());
    // The presets' meshes differ from the fine mesh, the finest least.
    let mesh: Vec<f64> = rows[2..].iter().map(|r| value(r, "mesh_px")).collect();
    assert!(mesh[2] < mesh[0], "film's mesh {} px from the fine one, preview's {}", mesh[2], mesh[0]);
    for chart in
        ["sfs", "velocity", "sph", "correct", "mesh", "pipeline-level", "pipeline-prediction", "pipeline-height"]
    {
        let svg = std::fs::read_to_string(dir.join(format!("s/{chart}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<polyline") && svg.matches("<circle").count() >= 5, "{chart}");
    }
    assert_clean_error(&vsph(&dir, &["bench", "sweep", "--knobs", "warp"]), "no such knob");
}

/// Only what the scene requires: with the render off no meshes are built, unless asked for.
#[test]
fn with_the_render_off_the_meshes_are_built_only_when_asked_for() {
    let dir = scratch("render_off");
    std::fs::write(dir.join("s.toml"), "[render]\nenabled = false\n").unwrap();
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["record", "--scene", "s.toml", "--count", "2", "--out", out];
        args.extend_from_slice(extra);
        let o = vsph(&dir, &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let log = LogReader::open(&dir.join(out)).unwrap();
        let topics: Vec<String> = log.channels().into_iter().map(|c| c.topic).collect();
        (log.run_info().unwrap().stages, topics)
    };
    let (stages, topics) = run("a.mcap", &[]);
    assert_eq!(stages.last().map(String::as_str), Some("correct"), "{stages:?}");
    assert!(!topics.iter().any(|t| t.starts_with("/mesh/") || t.starts_with("/render/")), "{topics:?}");
    let (stages, topics) = run("b.mcap", &["--until", "mesh"]);
    assert_eq!(stages.last().map(String::as_str), Some("mesh"));
    assert!(topics.iter().any(|t| t == "/mesh/fluid"), "{topics:?}");
}

#[test]
fn a_preset_lies_under_the_files_own_keys() {
    let scene = Scene::from_toml_str("preset = \"preview\"\n[volume]\nradius = 1.7").unwrap();
    assert_eq!((scene.volume.radius, scene.sph.region, scene.mesh.cell_size), (1.7, SphRegion::Solids, 3.0));
    let film = Scene::from_toml_str_with_preset("preset = \"preview\"", Some("film")).unwrap();
    assert_eq!((film.sph.dt, film.sph.region), (0.0005, SphRegion::All));
    // The complete scene of a preset reads back as itself.
    assert_eq!(Scene::from_toml_str(&scene.to_toml()).unwrap(), scene);
    let e = Scene::from_toml_str("preset = \"cinema\"").unwrap_err();
    assert_eq!(e.key(), Some("preset"));
}

#[test]
fn the_budget_picks_a_preset_and_says_which() {
    let dir = scratch("budget");
    let record = |budget: &str, out: &str| {
        let o = vsph(&dir, &["record", "--count", "1", "--until", "frames", "--budget-ms", budget, "--out", out]);
        assert!(o.status.success(), "{}", stderr(&o));
        let scene =
            Scene::from_toml_str(&LogReader::open(&dir.join(out)).unwrap().run_info().unwrap().scene_toml).unwrap();
        (stderr(&o), scene.preset)
    };
    let (said, preset) = record("1e9", "a.mcap");
    assert!(said.contains("preset film, predicted"), "{said}");
    assert_eq!(preset, vsph::scene::PresetName::Film);
    let (said, preset) = record("1", "b.mcap");
    assert!(said.contains("no preset fits") && said.contains("preview"), "{said}");
    assert_eq!(preset, vsph::scene::PresetName::Preview);
    std::fs::write(dir.join("front.csv"), "knob,value\nbase,defaults\n").unwrap();
    assert_clean_error(&vsph(&dir, &["record", "--budget-ms", "100", "--front", "front.csv"]), "no `total_ms` column");
    let o = vsph(&dir, &["record", "--preset", "film", "--budget-ms", "100"]);
    assert!(!o.status.success() && common::stderr(&o).contains("cannot be used with"));
}
