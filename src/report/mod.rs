//! `vsph report RUN.mcap`: a folder a person looks at, made from a recording alone: per-frame
//! charts (SVG, [`svg`]) of the stage times (`/run/timing`, when recorded with `--timing`), the
//! SFS's photometric error, the simulated frame's prediction error against the video and its
//! spray, the particle count, and each solid's height and forces; a height sheet (PNG) of input
//! frames beside their height fields and masks of unexplained pixels; a contact sheet (PNG) of
//! input frames beside rendered frames; and `index.html` showing them with the run's description and
//! the light estimate when there is one. A chart whose channel the recording lacks is left out
//! and the page says which.

pub mod svg;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::imageops::FilterType;

use crate::artifact::{Artifact, RgbImage};
use crate::log::inspect::frame_stats;
use crate::log::reader::LogReader;
use crate::log::records::Timing;
use crate::log::topics::{
    self, RECON_HEIGHT, RECON_LIGHT, RECON_MASK, RENDER_FRAME, RUN_TIMING, SPH_SOLID_PREFIX, VIDEO_FRAME,
};
use svg::{Series, line_chart};

/// Rows of the contact sheet at most (frames evenly spread over the recording).
pub const SHEET_ROWS: usize = 6;

/// What a report holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub dir: PathBuf,
    /// The charts written, file names in `dir`.
    pub charts: Vec<String>,
    /// The charts left out, and why.
    pub missing: Vec<String>,
    /// The frames on the contact sheet (empty: no rendered frames).
    pub sheet_frames: Vec<u32>,
}

/// One chart to draw: file stem, title, y label, and its series.
struct Chart {
    file: String,
    title: String,
    y_label: String,
    series: Vec<Series>,
}

/// The series `names` of the stats channel `topic` against frame (those present).
fn stats_series(log: &LogReader, topic: &str, names: &[&str]) -> Result<Vec<Series>> {
    let rows = frame_stats(log, topic)?;
    Ok(names
        .iter()
        .filter_map(|&name| {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter_map(|(&k, values)| values.iter().find(|(n, _)| n == name).map(|(_, v)| (f64::from(k), *v)))
                .collect();
            (!points.is_empty()).then(|| Series { name: name.to_string(), points })
        })
        .collect())
}

/// The stage times of `/run/timing`, one series per stage.
fn timing_series(log: &LogReader) -> Result<Vec<Series>> {
    let kind = topics::kind_of(RUN_TIMING).expect("declared");
    let mut by_stage: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for (_, a) in log.read(RUN_TIMING, &kind)? {
        if let Some(t) = Timing::from_artifact(&a) {
            by_stage.entry(t.stage).or_default().push((f64::from(t.frame), t.milliseconds));
        }
    }
    Ok(by_stage.into_iter().map(|(name, points)| Series { name, points }).collect())
}

/// The images of `topic` by frame.
fn images(log: &LogReader, topic: &str) -> Result<BTreeMap<u32, RgbImage>> {
    let kind = topics::kind_of(topic).expect("declared");
    Ok(log
        .read(topic, &kind)?
        .into_iter()
        .filter_map(|(k, a)| match a {
            Artifact::Image(i) => Some((k, i)),
            _ => None,
        })
        .collect())
}

/// `k` of `frames` spread evenly, first and last included.
fn spread(frames: &[u32], k: usize) -> Vec<u32> {
    if frames.len() <= k {
        return frames.to_vec();
    }
    (0..k).map(|i| frames[i * (frames.len() - 1) / (k - 1).max(1)]).collect()
}

fn to_image(i: &RgbImage) -> Result<image::RgbImage> {
    image::RgbImage::from_raw(i.width, i.height, i.data.clone()).context("an image's buffer does not match its size")
}

/// The contact sheet: per frame, the input frame scaled to the rendered frame's height, beside it.
fn contact_sheet(
    video: &BTreeMap<u32, RgbImage>,
    render: &BTreeMap<u32, RgbImage>,
    frames: &[u32],
) -> Result<image::RgbImage> {
    let pairs: Vec<(image::RgbImage, image::RgbImage)> = frames
        .iter()
        .map(|k| {
            let r = to_image(&render[k])?;
            let v = to_image(&video[k])?;
            let w = (f64::from(v.width()) * f64::from(r.height()) / f64::from(v.height())).round().max(1.0) as u32;
            Ok((image::imageops::resize(&v, w, r.height(), FilterType::Triangle), r))
        })
        .collect::<Result<_>>()?;
    let gap = 4;
    let width = pairs.iter().map(|(v, r)| v.width() + gap + r.width()).max().unwrap_or(1);
    let height = pairs.iter().map(|(_, r)| r.height() + gap).sum::<u32>().max(1);
    let mut sheet = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    let mut y = 0;
    for (v, r) in &pairs {
        image::imageops::replace(&mut sheet, v, 0, i64::from(y));
        image::imageops::replace(&mut sheet, r, i64::from(v.width() + gap), i64::from(y));
        y += r.height() + gap;
    }
    Ok(sheet)
}

/// One field plane with its width and height.
type Plane = (u32, u32, Vec<f32>);

/// The planes `name` of the fields of `topic` by frame, with their size.
fn planes(log: &LogReader, topic: &str, name: &str) -> Result<BTreeMap<u32, Plane>> {
    let kind = topics::kind_of(topic).expect("declared");
    Ok(log
        .read(topic, &kind)?
        .into_iter()
        .filter_map(|(k, a)| match a {
            Artifact::Field(f) => f.plane(name).map(|p| (k, (f.width, f.height, p.to_vec()))),
            _ => None,
        })
        .collect())
}

/// The height sheet: per frame, the input frame, its cleaned height field as grey (black the
/// lowest, white the highest over all the sheet's frames, so that frames compare), and the
/// frame with its unexplained pixels in red.
fn height_sheet(
    video: &BTreeMap<u32, RgbImage>,
    heights: &BTreeMap<u32, Plane>,
    masks: &BTreeMap<u32, Plane>,
    frames: &[u32],
) -> Result<image::RgbImage> {
    let (lo, hi) = frames
        .iter()
        .flat_map(|k| heights[k].2.iter())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-6);
    let gap = 4;
    let rows: Vec<[image::RgbImage; 3]> = frames
        .iter()
        .map(|k| {
            let v = to_image(&video[k])?;
            let (w, h, z) = &heights[k];
            let grey = |i: usize| ((z[i] - lo) / span * 255.0).round().clamp(0.0, 255.0) as u8;
            let map = image::RgbImage::from_fn(*w, *h, |x, y| {
                let g = grey((y * w + x) as usize);
                image::Rgb([g, g, g])
            });
            let mut masked = v.clone();
            if let Some((mw, mh, m)) = masks.get(k).filter(|(mw, mh, _)| (*mw, *mh) == (v.width(), v.height())) {
                for y in 0..*mh {
                    for x in 0..*mw {
                        if m[(y * mw + x) as usize] > 0.5 {
                            masked.put_pixel(x, y, image::Rgb([230, 30, 30]));
                        }
                    }
                }
            }
            Ok([v, map, masked])
        })
        .collect::<Result<_>>()?;
    let width = rows.iter().map(|r| r.iter().map(|i| i.width() + gap).sum::<u32>()).max().unwrap_or(1);
    let height = rows.iter().map(|r| r[0].height() + gap).sum::<u32>().max(1);
    let mut sheet = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    let mut y = 0;
    for row in &rows {
        let mut x = 0;
        for img in row {
            image::imageops::replace(&mut sheet, img, i64::from(x), i64::from(y));
            x += img.width() + gap;
        }
        y += row[0].height() + gap;
    }
    Ok(sheet)
}

/// Text with the HTML specials escaped.
fn html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Writes the report of the recording `log_path` into `out`, a folder vsph made
/// ([`crate::outputs::own_folder`]: an earlier report's pages, charts and pictures are replaced).
pub fn write(log_path: &Path, out: &Path) -> Result<Report> {
    crate::outputs::check_paths(&[("the recording", log_path)], &[("the report folder", out)])?;
    let log = LogReader::open(log_path)?;
    let info = log.run_info()?;
    crate::outputs::own_folder(out, crate::outputs::kind::REPORT, |name| {
        [".html", ".svg", ".png"].iter().any(|e| name.ends_with(e))
    })?;
    let has = |t: &str| log.has_topic(t);
    let mut wanted: Vec<(Chart, &str)> = Vec::new();
    let mut chart = |file: &str, title: &str, y_label: &str, series: Vec<Series>, source: &'static str| {
        let c = Chart { file: file.into(), title: title.into(), y_label: y_label.into(), series };
        wanted.push((c, source));
    };
    chart(
        "stage_times",
        "Stage times per frame",
        "ms",
        if has(RUN_TIMING) { timing_series(&log)? } else { Vec::new() },
        "/run/timing (record with --timing)",
    );
    let stats = |topic: &str, names: &[&str]| -> Result<Vec<Series>> {
        if has(topic) { stats_series(&log, topic, names) } else { Ok(Vec::new()) }
    };
    chart(
        "photometric_error",
        "SFS photometric error, mean |R − E|",
        "grey (0–1)",
        stats("/recon/height_raw/stats", &["photometric_error"])?,
        "/recon/height_raw/stats",
    );
    chart(
        "prediction_error",
        "Simulated frame against the video's surface",
        "px",
        stats("/correct/prediction/stats", &["prediction_rms_px", "prediction_mean_px", "still_rms_px"])?,
        "/correct/prediction/stats",
    );
    chart(
        "particles",
        "Particles",
        "count",
        [stats("/sph/state/stats", &["particles"])?, stats("/correct/prediction/stats", &["spray"])?].concat(),
        "/sph/state/stats",
    );
    let mut solids: Vec<String> = log
        .channels()
        .into_iter()
        .filter_map(|c| {
            c.topic.strip_prefix(SPH_SOLID_PREFIX).and_then(|r| r.strip_suffix("/stats")).map(str::to_string)
        })
        .collect();
    solids.sort();
    for name in &solids {
        let topic = format!("{SPH_SOLID_PREFIX}{name}/stats");
        chart(
            &format!("solid_{name}_height"),
            &format!("Solid `{name}`: height and the water around it"),
            "px",
            stats_series(&log, &topic, &["z_px", "water_level_px", "draft_px"])?,
            "/sph/solid/<name>/stats",
        );
        chart(
            &format!("solid_{name}_forces"),
            &format!("Solid `{name}`: the fluid's force"),
            "N",
            stats_series(&log, &topic, &["fx_n", "fy_n", "fz_n"])?,
            "/sph/solid/<name>/stats",
        );
    }
    let (mut charts, mut missing, mut body) = (Vec::new(), Vec::new(), String::new());
    for (c, source) in wanted {
        if c.series.is_empty() {
            missing.push(format!("{}: the recording has no {source}", c.title));
            continue;
        }
        let file = format!("{}.svg", c.file);
        std::fs::write(out.join(&file), line_chart(&c.title, "frame", &c.y_label, &c.series))
            .with_context(|| format!("cannot write {}", out.join(&file).display()))?;
        body += &format!("<img src=\"{file}\" alt=\"{}\">\n", html(&c.title));
        charts.push(file);
    }
    let (video, render) = (
        if has(VIDEO_FRAME) { images(&log, VIDEO_FRAME)? } else { BTreeMap::new() },
        if has(RENDER_FRAME) { images(&log, RENDER_FRAME)? } else { BTreeMap::new() },
    );
    let both: Vec<u32> = render.keys().copied().filter(|k| video.contains_key(k)).collect();
    let sheet_frames = spread(&both, SHEET_ROWS);
    let mut sheet_html = String::from("<p>No rendered frames in this recording.</p>");
    if !sheet_frames.is_empty() {
        let path = out.join("contact_sheet.png");
        contact_sheet(&video, &render, &sheet_frames)?
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let list: Vec<String> = sheet_frames.iter().map(u32::to_string).collect();
        sheet_html = format!(
            "<p>Input frames (left) beside rendered frames (right): frames {}.</p><img src=\"contact_sheet.png\" alt=\"contact sheet\">",
            list.join(", ")
        );
    }
    let heights = if has(RECON_HEIGHT) { planes(&log, RECON_HEIGHT, "h")? } else { BTreeMap::new() };
    let masks = if has(RECON_MASK) { planes(&log, RECON_MASK, "unexplained")? } else { BTreeMap::new() };
    let with_height: Vec<u32> = heights.keys().copied().filter(|k| video.contains_key(k)).collect();
    let height_frames = spread(&with_height, SHEET_ROWS);
    let mut height_html = String::from("<p>No height fields in this recording.</p>");
    if !height_frames.is_empty() {
        let path = out.join("height_sheet.png");
        height_sheet(&video, &heights, &masks, &height_frames)?
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let list: Vec<String> = height_frames.iter().map(u32::to_string).collect();
        height_html = format!(
            "<p>Input frames, their heights (/recon/height, black low, white high, one scale for all) and the \
             pixels shading cannot explain (/recon/mask, red): frames {}.</p><img src=\"height_sheet.png\" alt=\"height sheet\">",
            list.join(", ")
        );
    }
    let mut light = String::new();
    if has(RECON_LIGHT) {
        for (_, values) in frame_stats(&log, RECON_LIGHT)? {
            let rows: Vec<String> =
                values.iter().map(|(n, v)| format!("<tr><td>{}</td><td>{v:.4}</td></tr>", html(n))).collect();
            light = format!("<h2>The light estimated from the frames</h2><table>{}</table>", rows.join(""));
        }
    }
    let missing_html = if missing.is_empty() {
        String::new()
    } else {
        format!("<p>Left out: {}.</p>", missing.iter().map(|m| html(m)).collect::<Vec<_>>().join("; "))
    };
    // A cut-short recording says so at the top, as `vsph inspect` does.
    let status_html = match log.status()? {
        Some(st) if st.get("status").map(String::as_str) == Some("cut short") => format!(
            "<p><strong>Cut short</strong> after {} rounds: {}.</p>\n",
            html(st.get("frames").map_or("?", String::as_str)),
            html(st.get("reason").map_or("no reason recorded", String::as_str))
        ),
        _ => String::new(),
    };
    let page = format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>vsph report: {file}</title>\
         <style>body{{font-family:sans-serif;margin:2em}}img{{margin:4px;border:1px solid #ccc}}td{{padding:0 1em 0 0}}</style>\
         </head><body>\n<h1>vsph report: {file}</h1>\n{status_html}<p>Input {input}, {w}×{h} at {fps} fps; stages {stages}; vsph {version}.</p>\n\
         {light}\n<h2>Per frame</h2>\n{body}{missing_html}\n<h2>Heights</h2>\n{height_html}\n<h2>Contact sheet</h2>\n{sheet_html}\n</body></html>\n",
        file = html(&log_path.display().to_string()),
        input = html(&info.input),
        w = info.width,
        h = info.height,
        fps = info.fps,
        stages = html(&info.stages.join(" → ")),
        version = html(&info.vsph_version),
    );
    std::fs::write(out.join("index.html"), page)
        .with_context(|| format!("cannot write {}", out.join("index.html").display()))?;
    Ok(Report { dir: out.to_path_buf(), charts, missing, sheet_frames })
}
