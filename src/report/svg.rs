//! Line charts as SVG text, for `vsph report`: axes with rounded ticks, one polyline per
//! series (broken where a value is not finite), a legend. Written here because no plotting
//! crate could be added to the pinned dependency set (the registry was not reachable when
//! this was built); the charts need nothing but the values and a browser to show them.

use std::fmt::Write;

/// One line of a chart: its name and its (x, y) points in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 300.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 34.0;
const BOTTOM: f64 = 44.0;
const COLOURS: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];

/// About `n` round tick values covering [lo, hi] (steps of 1, 2 or 5 × 10^k).
fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(f64::EPSILON * hi.abs().max(1.0));
    let raw = span / n as f64;
    let exponent = raw.log10().floor() as i32;
    let base = 10f64.powi(exponent);
    let m = [1.0, 2.0, 5.0, 10.0].into_iter().find(|&m| m * base >= raw).unwrap_or(10.0);
    let step = m * base;
    // k·m·10^e, divided by 10^−e for negative e so that 0.1-steps land on 0.3, not 0.30000000000000004.
    let value = |k: i64| if exponent >= 0 { k as f64 * m * base } else { k as f64 * m / 10f64.powi(-exponent) };
    ((lo / step).ceil() as i64..=(hi / step).floor() as i64).map(value).collect()
}

fn label(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        format!("{v:.1e}")
    } else {
        format!("{}", (v * 1e6).round() / 1e6)
    }
}

/// Text with the XML specials escaped.
fn escaped(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A chart's frame over the finite `points`: the SVG opened with title, grid, ticks and axis
/// labels, and the mapping from values to the plot's pixels.
struct Frame {
    svg: String,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn new<'a>(title: &str, x_label: &str, y_label: &str, points: impl Iterator<Item = &'a (f64, f64)>) -> Self {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 == x0 {
            (x0, x1) = (x0 - 0.5, x1 + 0.5);
        }
        if y1 == y0 {
            let pad = 0.5 * y0.abs().max(1.0);
            (y0, y1) = (y0 - pad, y1 + pad);
        }
        let mut frame = Self { svg: String::new(), x: (x0, x1), y: (y0, y1) };
        let (pw, ph) = (WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM);
        let svg = &mut frame.svg;
        let _ = write!(
            svg,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="11">"#
        );
        let _ = write!(svg, r#"<rect width="{WIDTH}" height="{HEIGHT}" fill="white"/>"#);
        let _ = write!(
            svg,
            r#"<text x="{}" y="18" font-size="14" text-anchor="middle">{}</text>"#,
            WIDTH / 2.0,
            escaped(title)
        );
        let (sx, sy) = (|x: f64| LEFT + (x - x0) / (x1 - x0) * pw, |y: f64| TOP + ph - (y - y0) / (y1 - y0) * ph);
        for t in ticks(x0, x1, 8) {
            let x = sx(t);
            let _ = write!(svg, r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#eee"/>"##, TOP + ph);
            let _ =
                write!(svg, r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#, TOP + ph + 14.0, label(t));
        }
        for t in ticks(y0, y1, 5) {
            let y = sy(t);
            let _ = write!(svg, r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#eee"/>"##, LEFT + pw);
            let _ =
                write!(svg, r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#, LEFT - 6.0, y + 4.0, label(t));
        }
        let _ = write!(svg, r##"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>"##);
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            HEIGHT - 8.0,
            escaped(x_label)
        );
        let _ = write!(
            svg,
            r#"<text transform="translate(14 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
            TOP + ph / 2.0,
            escaped(y_label)
        );
        frame
    }

    fn sx(&self, x: f64) -> f64 {
        LEFT + (x - self.x.0) / (self.x.1 - self.x.0) * (WIDTH - LEFT - RIGHT)
    }

    fn sy(&self, y: f64) -> f64 {
        let ph = HEIGHT - TOP - BOTTOM;
        TOP + ph - (y - self.y.0) / (self.y.1 - self.y.0) * ph
    }

    fn close(mut self) -> String {
        self.svg.push_str("</svg>\n");
        self.svg
    }
}

/// The chart of `series` as an SVG document.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let mut frame = Frame::new(title, x_label, y_label, series.iter().flat_map(|s| &s.points));
    let (sx, sy) = (|x: f64| frame.sx(x), |y: f64| frame.sy(y));
    let mut svg = String::new();
    for (k, s) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        // One polyline per run of finite points.
        for run in s.points.split(|(x, y)| !x.is_finite() || !y.is_finite()).filter(|r| !r.is_empty()) {
            let pts: Vec<String> = run.iter().map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y))).collect();
            let _ = write!(
                svg,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#,
                pts.join(" ")
            );
            if run.len() == 1 {
                let _ = write!(
                    svg,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{colour}"/>"#,
                    sx(run[0].0),
                    sy(run[0].1)
                );
            }
        }
        let ly = TOP + 14.0 + 14.0 * k as f64;
        let _ = write!(svg, r#"<text x="{:.1}" y="{ly:.1}" fill="{colour}">{}</text>"#, LEFT + 8.0, escaped(&s.name));
    }
    frame.svg.push_str(&svg);
    frame.close()
}

/// The points (x, y) that no other point beats in both (smaller is better in each), by
/// increasing x: the Pareto front; indices into `points`.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> =
        (0..points.len()).filter(|&i| points[i].0.is_finite() && points[i].1.is_finite()).collect();
    order.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0).then(points[a].1.total_cmp(&points[b].1)));
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// A scatter of labelled points (cost on x, error on y) with their Pareto front drawn as a
/// staircase and its points labelled.
pub fn pareto_chart(title: &str, x_label: &str, y_label: &str, points: &[(String, f64, f64)]) -> String {
    let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.1, p.2)).collect();
    let mut frame = Frame::new(title, x_label, y_label, xy.iter());
    let front = pareto_front(&xy);
    let mut svg = String::new();
    for &(x, y) in &xy {
        if x.is_finite() && y.is_finite() {
            let _ = write!(svg, r##"<circle cx="{:.1}" cy="{:.1}" r="3" fill="#aaa"/>"##, frame.sx(x), frame.sy(y));
        }
    }
    let mut stairs = Vec::new();
    for (k, &i) in front.iter().enumerate() {
        let (x, y) = xy[i];
        if k > 0 {
            stairs.push(format!("{:.1},{:.1}", frame.sx(x), frame.sy(xy[front[k - 1]].1)));
        }
        stairs.push(format!("{:.1},{:.1}", frame.sx(x), frame.sy(y)));
    }
    let colour = COLOURS[0];
    let _ =
        write!(svg, r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#, stairs.join(" "));
    for &i in &front {
        let (x, y) = (frame.sx(xy[i].0), frame.sy(xy[i].1));
        let _ = write!(svg, r#"<circle cx="{x:.1}" cy="{y:.1}" r="3.5" fill="{colour}"/>"#);
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" fill="{colour}">{}</text>"#,
            x + 5.0,
            y - 5.0,
            escaped(&points[i].0)
        );
    }
    frame.svg.push_str(&svg);
    frame.close()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(0.13, 0.58, 5), vec![0.2, 0.3, 0.4, 0.5]);
        assert_eq!(ticks(-3.0, 1e6, 5), vec![0.0, 5e5, 1e6]);
    }

    #[test]
    fn the_front_keeps_the_points_no_other_beats_in_both() {
        let p = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.5, 3.0), (f64::NAN, 0.0)];
        assert_eq!(pareto_front(&p), vec![0, 1, 3]);
        // Brute force: a front point is beaten by none; every other point by some.
        let beats = |a: (f64, f64), b: (f64, f64)| a.0 <= b.0 && a.1 <= b.1 && a != b;
        for (i, &q) in p.iter().enumerate().filter(|(_, q)| q.0.is_finite()) {
            let beaten = p.iter().any(|&o| o.0.is_finite() && beats(o, q));
            assert_eq!(!beaten, pareto_front(&p).contains(&i), "point {i}");
        }
        let labelled: Vec<(String, f64, f64)> =
            p.iter().enumerate().map(|(i, q)| (format!("p{i}"), q.0, q.1)).collect();
        let svg = pareto_chart("t", "ms", "px", &labelled);
        assert_eq!(svg.matches("<circle").count(), 5 + 3);
        assert!(svg.contains(">p3<") && !svg.contains(">p2<"));
    }

    #[test]
    fn a_series_is_a_polyline_of_its_finite_runs() {
        let s = Series {
            name: "a<b".into(),
            points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, f64::NAN), (3.0, 4.0), (4.0, 3.0)],
        };
        let svg = line_chart("t", "frame", "px", &[s]);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains("a&lt;b") && svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        // The first point sits at the plot's left edge, the lowest value at its bottom.
        assert!(svg.contains(&format!("points=\"{LEFT:.1},{:.1}", TOP + (HEIGHT - TOP - BOTTOM))));
    }
}
