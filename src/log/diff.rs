//! `vsph diff A B`: per channel, the message counts and the largest absolute and relative
//! difference of every numeric field; equal only when every channel matches within the
//! tolerance. `/run/timing` (wall-clock) is left out unless asked for.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use super::error::LogError;

type Result<T, E = LogError> = std::result::Result<T, E>;

use super::codec;
use super::reader::{LogReader, RawMessage, ReadOrder};
use super::topics::{self, RUN_TIMING};
use crate::artifact::Artifact;

/// Numeric and text parts of an artifact, by field name.
#[derive(Default)]
struct Flat {
    numbers: BTreeMap<String, Vec<f64>>,
    texts: BTreeMap<String, String>,
}

fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut Flat) {
    match v {
        serde_json::Value::Number(n) => {
            out.numbers.insert(prefix.to_string(), vec![n.as_f64().unwrap_or(f64::NAN)]);
        }
        serde_json::Value::Object(m) => m.iter().for_each(|(k, v)| flatten_json(&format!("{prefix}.{k}"), v, out)),
        serde_json::Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, v)| flatten_json(&format!("{prefix}[{i}]"), v, out))
        }
        other => {
            out.texts.insert(prefix.to_string(), other.to_string());
        }
    }
}

fn flatten(a: &Artifact) -> Flat {
    let mut f = Flat::default();
    let mut num = |name: &str, v: Vec<f64>| {
        f.numbers.insert(name.to_string(), v);
    };
    let vec3 = |v: &[[f32; 3]]| v.iter().flatten().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    let f32s = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    match a {
        Artifact::Image(img) => {
            num("size", vec![img.width.into(), img.height.into()]);
            num("rgb", img.data.iter().map(|&b| f64::from(b)).collect());
        }
        Artifact::Field(fl) => {
            num("size", vec![fl.width.into(), fl.height.into()]);
            for (n, p) in fl.names.iter().zip(&fl.planes) {
                num(n, f32s(p));
            }
        }
        Artifact::Particles(p) => {
            num("id", p.id.iter().map(|&i| f64::from(i)).collect());
            num("position", vec3(&p.position));
            num("velocity", vec3(&p.velocity));
            if let Some(a) = &p.acceleration {
                num("acceleration", vec3(a));
            }
            if let Some(d) = &p.density {
                num("density", f32s(d));
            }
            if let Some(pr) = &p.pressure {
                num("pressure", f32s(pr));
            }
            if let Some(k) = &p.kind {
                num("kind", k.iter().map(|&k| f64::from(k as u8)).collect());
            }
        }
        Artifact::Transform(t) => {
            num("translation", t.translation.to_vec());
            num("rotation", t.rotation.to_vec());
            f.texts.insert("frames".into(), format!("{} -> {}", t.child, t.parent));
        }
        Artifact::Mesh(m) => {
            num("vertices", vec3(&m.vertices));
            num("triangles", m.triangles.iter().flatten().map(|&i| f64::from(i)).collect());
            num("color", m.color.iter().map(|&c| f64::from(c)).collect());
            f.texts.insert("name".into(), m.name.clone());
        }
        Artifact::Json(v) => flatten_json("", v, &mut f),
    }
    f
}

/// The first difference found in a channel.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstDifference {
    /// Index of the message within the channel.
    pub message: usize,
    pub frame: u32,
    pub field: String,
    pub detail: String,
}

/// Comparison of one channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelDiff {
    pub topic: String,
    pub count_a: usize,
    pub count_b: usize,
    pub max_abs: f64,
    pub max_rel: f64,
    /// Field of the largest absolute difference.
    pub worst_field: String,
    pub first: Option<FirstDifference>,
}

impl ChannelDiff {
    pub fn equal(&self) -> bool {
        self.first.is_none()
    }
}

/// The comparison of two files.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffReport {
    pub channels: Vec<ChannelDiff>,
    pub tolerance: f64,
}

impl DiffReport {
    pub fn equal(&self) -> bool {
        self.channels.iter().all(ChannelDiff::equal)
    }
}

/// `*` matches any run of characters, `?` any one character.
pub fn glob_match(pattern: &str, text: &str) -> bool {
    let (p, t): (Vec<char>, Vec<char>) = (pattern.chars().collect(), text.chars().collect());
    let (mut pi, mut ti, mut star, mut mark) = (0, 0, None, 0);
    while ti < t.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == t[ti]) {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ti;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ti = mark;
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

/// One recorded message with its decoded values (`None`: a topic vsph does not decode).
type Decoded = (RawMessage, Option<Flat>);

/// The messages of `topic` in `log` (none if it lacks the channel), decoded as they are read.
fn decoded<'a>(log: &'a LogReader, topic: &'a str) -> Result<Box<dyn Iterator<Item = Result<Decoded>> + 'a>> {
    if !log.has_topic(topic) {
        return Ok(Box::new(std::iter::empty()));
    }
    let msgs = log.stream(Some(&[topic]), ReadOrder::LogTime)?;
    let Some(kind) = topics::kind_of(topic) else {
        return Ok(Box::new(msgs.map(|m| m.map(|m| (m, None)))));
    };
    let schema = log.check_channel(topic, &kind)?;
    Ok(Box::new(msgs.map(move |m| {
        let m = m?;
        let a = codec::decode(&kind, &schema, &m.data).map_err(|source| LogError::Decode {
            path: log.path().to_path_buf(),
            topic: topic.to_string(),
            frame: m.frame,
            source,
        })?;
        Ok((m, Some(flatten(&a))))
    })))
}

/// Compares two channels message by message as they are read: only one message of each is in
/// memory at a time.
fn compare_channel(
    topic: &str,
    mut a: impl Iterator<Item = Result<Decoded>>,
    mut b: impl Iterator<Item = Result<Decoded>>,
    tol: f64,
) -> Result<ChannelDiff> {
    let mut d = ChannelDiff {
        topic: topic.to_string(),
        count_a: 0,
        count_b: 0,
        max_abs: 0.0,
        max_rel: 0.0,
        worst_field: String::new(),
        first: None,
    };
    let note = |d: &mut ChannelDiff, message: usize, frame: u32, field: &str, detail: String| {
        if d.first.is_none() {
            d.first = Some(FirstDifference { message, frame, field: field.to_string(), detail });
        }
    };
    for i in 0.. {
        let (ma, fa, mb, fb) = match (a.next().transpose()?, b.next().transpose()?) {
            (None, None) => break,
            (Some((ma, fa)), Some((mb, fb))) => (ma, fa, mb, fb),
            (rest_a, rest_b) => {
                // One channel ended: count what the other still holds.
                let frame = rest_a.as_ref().or(rest_b.as_ref()).map_or(0, |m| m.0.frame);
                let (more_a, more_b) = (usize::from(rest_a.is_some()), usize::from(rest_b.is_some()));
                d.count_a += more_a + a.by_ref().count();
                d.count_b += more_b + b.by_ref().count();
                let detail = format!("{} messages vs {}", d.count_a, d.count_b);
                note(&mut d, i, frame, "count", detail);
                break;
            }
        };
        d.count_a += 1;
        d.count_b += 1;
        let (fa, fb) = (&fa, &fb);
        if ma.frame != mb.frame {
            note(&mut d, i, ma.frame, "frame", format!("frame {} vs {}", ma.frame, mb.frame));
        }
        let (Some(fa), Some(fb)) = (fa, fb) else {
            if ma.data != mb.data {
                note(&mut d, i, ma.frame, "payload", "payload bytes differ".into());
            }
            continue;
        };
        for (name, va) in &fa.numbers {
            let Some(vb) = fb.numbers.get(name) else {
                note(&mut d, i, ma.frame, name, "field only in the first file".into());
                continue;
            };
            if va.len() != vb.len() {
                note(&mut d, i, ma.frame, name, format!("{} values vs {}", va.len(), vb.len()));
                continue;
            }
            for (j, (x, y)) in va.iter().zip(vb).enumerate() {
                let abs = (x - y).abs();
                let rel = if abs == 0.0 { 0.0 } else { abs / x.abs().max(y.abs()) };
                if abs > d.max_abs {
                    d.max_abs = abs;
                    d.worst_field = name.clone();
                }
                d.max_rel = d.max_rel.max(rel);
                if abs > tol || x.is_nan() != y.is_nan() {
                    note(&mut d, i, ma.frame, name, format!("value {j}: {x} vs {y}"));
                }
            }
        }
        for name in fb.numbers.keys().filter(|k| !fa.numbers.contains_key(*k)) {
            note(&mut d, i, ma.frame, name, "field only in the second file".into());
        }
        for (name, ta) in &fa.texts {
            if fb.texts.get(name) != Some(ta) {
                note(&mut d, i, ma.frame, name, format!("{ta} vs {}", fb.texts.get(name).map_or("(none)", |s| s)));
            }
        }
    }
    Ok(d)
}

/// Compares the channels of `a` and `b` that match `channels` (all if `None`).
pub fn diff(a: &Path, b: &Path, channels: Option<&str>, tol: f64, include_timing: bool) -> Result<DiffReport> {
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(LogError::Tolerance(tol));
    }
    let (la, lb) = (LogReader::open(a)?, LogReader::open(b)?);
    let mut topics: Vec<String> = la.channels().into_iter().chain(lb.channels()).map(|c| c.topic).collect();
    topics.sort();
    topics.dedup();
    let mut out = Vec::new();
    for topic in topics {
        if (topic == RUN_TIMING && !include_timing) || channels.is_some_and(|g| !glob_match(g, &topic)) {
            continue;
        }
        out.push(compare_channel(&topic, decoded(&la, &topic)?, decoded(&lb, &topic)?, tol)?);
    }
    Ok(DiffReport { channels: out, tolerance: tol })
}

impl fmt::Display for DiffReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{:<24} {:>9} {:>12} {:>12}  result", "channel", "messages", "max |Δ|", "max rel")?;
        for c in &self.channels {
            let counts =
                if c.count_a == c.count_b { c.count_a.to_string() } else { format!("{}/{}", c.count_a, c.count_b) };
            let result = match &c.first {
                None => "equal".to_string(),
                Some(d) => {
                    format!("DIFFERENT: message {} (frame {}), field `{}`: {}", d.message, d.frame, d.field, d.detail)
                }
            };
            writeln!(f, "{:<24} {:>9} {:>12.3e} {:>12.3e}  {result}", c.topic, counts, c.max_abs, c.max_rel)?;
        }
        let n = self.channels.iter().filter(|c| !c.equal()).count();
        match n {
            0 => writeln!(f, "equal within {} on {} channels", self.tolerance, self.channels.len()),
            _ => writeln!(f, "{n} of {} channels differ (tolerance {})", self.channels.len(), self.tolerance),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::glob_match;

    #[test]
    fn globs() {
        assert!(glob_match("/sph/*", "/sph/solid/box"));
        assert!(glob_match("*", "/x"));
        assert!(glob_match("/recon/h?ight*", "/recon/height_raw"));
        assert!(!glob_match("/sph/*", "/recon/volume"));
        assert!(!glob_match("/a", "/ab"));
    }
}
