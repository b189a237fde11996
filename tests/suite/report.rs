//! `vsph report` on the golden pipeline recording (every stage, a floating box, 4 frames of
//! 48×40): the charts its channels allow, the contact sheet's layout, and clear errors.

use std::path::Path;

use crate::common::{assert_clean_error, scratch, vsph};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");

#[test]
fn a_report_of_the_golden_recording_holds_its_charts_and_contact_sheet() {
    let dir = scratch("report");
    let r = vsph::report::write(Path::new(GOLDEN), &dir.join("out")).unwrap();
    let names = ["photometric_error", "prediction_error", "particles", "solid_box_height", "solid_box_forces"];
    assert_eq!(r.charts, names.map(|n| format!("{n}.svg")).to_vec());
    assert_eq!(r.missing.len(), 1, "no timing in the golden: {:?}", r.missing);
    assert_eq!(r.sheet_frames, vec![0, 1, 2, 3]);
    let index = std::fs::read_to_string(r.dir.join("index.html")).unwrap();
    for c in &r.charts {
        assert!(index.contains(&format!("src=\"{c}\"")), "{c} is on the page");
    }
    assert!(index.contains("contact_sheet.png") && index.contains("48×40"));
    // The particle chart: one line of 4 points for the count (no spray in the golden's stats).
    let particles = std::fs::read_to_string(r.dir.join("particles.svg")).unwrap();
    let lines: Vec<&str> = particles.split("points=\"").skip(1).map(|s| s.split('"').next().unwrap()).collect();
    assert!(!lines.is_empty() && lines[0].split(' ').count() == 4, "{lines:?}");
    // The sheet: 4 rows of (video scaled to the render's height, 4 px, render), 4 px apart.
    let sheet = image::open(r.dir.join("contact_sheet.png")).unwrap();
    let scene: vsph::scene::Scene = vsph::scene::Scene::from_toml_str(
        &vsph::log::reader::LogReader::open(Path::new(GOLDEN)).unwrap().run_info().unwrap().scene_toml,
    )
    .unwrap();
    let (rw, rh) = vsph::stages::render::RenderStage::new(&scene).unwrap().image_size((48, 40));
    let vw = (48.0 * f64::from(rh) / 40.0).round() as u32;
    assert_eq!((sheet.width(), sheet.height()), (vw + 4 + rw, 4 * (rh + 4)));
}

#[test]
fn a_report_of_no_recording_is_a_clear_error() {
    let dir = scratch("report-errors");
    assert_clean_error(&vsph(&dir, &["report", "missing.mcap"]), "missing.mcap");
    std::fs::write(dir.join("taken"), b"x").unwrap();
    assert_clean_error(&vsph(&dir, &["report", GOLDEN, "--out", "taken"]), "not a folder");
}
