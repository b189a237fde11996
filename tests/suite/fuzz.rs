//! Bounded fuzzing (proptest) of the readers of untrusted input: the codecs on mutated payloads
//! of the golden recording, the MCAP reader and `recover` on mutated and cut files, Y4M
//! streams, GIF files, image directories with a mutated PNG, and the scene parser on mutated
//! scene text. Each property must end in a value or an
//! error, never a panic, a hang or an allocation of what a length field claims. CI runs 48
//! cases of each; `PROPTEST_CASES=20000 cargo test --test suite fuzz::` runs longer by hand.

use std::path::PathBuf;
use std::sync::OnceLock;

use proptest::prelude::*;
use proptest::sample::Index;
use vsph::log::codec;
use vsph::log::reader::{LogReader, RawMessage, ReadOrder};
use vsph::log::topics::kind_of;

const GOLDEN: &[u8] = include_bytes!("../../fixtures/pipeline-48x40.mcap");

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48)
}

/// One message of each channel of the golden recording.
fn samples() -> &'static [RawMessage] {
    static SAMPLES: OnceLock<Vec<RawMessage>> = OnceLock::new();
    SAMPLES.get_or_init(|| {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/pipeline-48x40.mcap");
        let log = LogReader::open(&path).unwrap();
        let mut seen = std::collections::BTreeSet::new();
        log.raw_messages(None).unwrap().into_iter().filter(|m| seen.insert(m.topic.clone())).collect()
    })
}

/// A file of the fuzz's own, per test and thread.
fn scratch_file(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{name}-{:?}", std::thread::current().id()).replace(['(', ')'], ""))
}

/// `bytes` with each (position, mask) flip applied and cut at `cut` if given.
fn mutate(bytes: &[u8], flips: &[(Index, u8)], cut: Option<Index>) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for (at, mask) in flips {
        if !b.is_empty() {
            let k = at.index(b.len());
            b[k] ^= mask | 1;
        }
    }
    if let Some(cut) = cut {
        b.truncate(cut.index(b.len() + 1));
    }
    b
}

/// An 8×6 PNG, as the image crate writes it.
fn png() -> &'static [u8] {
    static PNG: OnceLock<Vec<u8>> = OnceLock::new();
    PNG.get_or_init(|| {
        let mut out = std::io::Cursor::new(Vec::new());
        image::RgbImage::from_fn(8, 6, |x, y| image::Rgb([x as u8 * 30, y as u8 * 40, 90]))
            .write_to(&mut out, image::ImageFormat::Png)
            .unwrap();
        out.into_inner()
    })
}

/// Reads up to four frames of a clip that opened.
fn read_clip(path: &std::path::Path) {
    if let Ok(source) = vsph::video::open(path, None) {
        let mut source = vsph::video::Selected::new(source, 0, 4, 1);
        while let Ok(Some(_)) = source.next_frame() {}
    }
}

/// Reads every message of a recording that opened, decoding the channels vsph knows.
fn read_all(log: &LogReader) {
    for m in log.stream(None, ReadOrder::File).unwrap().flatten() {
        if let (Some(kind), Some((schema, _))) = (kind_of(&m.topic), log.channel_schema(&m.topic)) {
            let _ = codec::decode(&kind, &schema.name, &m.data);
        }
    }
}

/// A Y4M stream header: `YUV4MPEG2` and up to six parameters, each a tag letter and up to 12
/// characters of `[0-9A-Za-z:=]`, then a newline.
fn y4m_header() -> impl Strategy<Value = String> {
    let chars: Vec<char> = ('0'..='9').chain('A'..='Z').chain('a'..='z').chain([':', '=']).collect();
    let tags = vec!['W', 'H', 'F', 'C', 'I', 'A', 'X'];
    let parameter = (prop::sample::select(tags), prop::collection::vec(prop::sample::select(chars), 0..=12));
    prop::collection::vec(parameter, 0..=6).prop_map(|parameters| {
        let mut header = String::from("YUV4MPEG2");
        for (tag, value) in parameters {
            header.push(' ');
            header.push(tag);
            header.extend(value);
        }
        header.push('\n');
        header
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn codecs_refuse_mutated_payloads(which in any::<Index>(), flips in prop::collection::vec((any::<Index>(), any::<u8>()), 0..6), cut in any::<Option<Index>>()) {
        let m = which.get(samples());
        let kind = kind_of(&m.topic).unwrap();
        let _ = codec::decode(&kind, &kind.schema_name(), &mutate(&m.data, &flips, cut));
    }

    #[test]
    fn codecs_refuse_random_bytes(which in any::<Index>(), data in prop::collection::vec(any::<u8>(), 0..512)) {
        let kind = kind_of(&which.get(samples()).topic).unwrap();
        let _ = codec::decode(&kind, &kind.schema_name(), &data);
    }

    #[test]
    fn mutated_recordings_are_read_or_refused(flips in prop::collection::vec((any::<Index>(), any::<u8>()), 1..4), cut in any::<Option<Index>>()) {
        let path = scratch_file("mcap");
        std::fs::write(&path, mutate(GOLDEN, &flips, cut)).unwrap();
        if let Ok(log) = LogReader::open(&path) {
            read_all(&log);
        }
        let _ = vsph::log::recover::recover(&path, &scratch_file("recovered.mcap"));
    }

    #[test]
    fn y4m_streams_are_read_or_refused(header in y4m_header(), body in prop::collection::vec(any::<u8>(), 0..600)) {
        let path = scratch_file("clip.y4m");
        std::fs::write(&path, [header.as_bytes(), b"FRAME\n", &body].concat()).unwrap();
        read_clip(&path);
    }

    #[test]
    fn gif_files_are_read_or_refused(w in any::<u16>(), h in any::<u16>(), flags in any::<u8>(), body in prop::collection::vec(any::<u8>(), 0..300)) {
        let path = scratch_file("clip.gif");
        let head = [&b"GIF89a"[..], &w.to_le_bytes(), &h.to_le_bytes(), &[flags, 0, 0]].concat();
        std::fs::write(&path, [&head[..], &body, b";"].concat()).unwrap();
        read_clip(&path);
    }

    #[test]
    fn image_directories_with_a_mutated_png_are_read_or_refused(flips in prop::collection::vec((any::<Index>(), any::<u8>()), 1..4), cut in any::<Option<Index>>()) {
        let dir = scratch_file("frames");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("f0.png"), png()).unwrap();
        std::fs::write(dir.join("f1.png"), mutate(png(), &flips, cut)).unwrap();
        read_clip(&dir);
    }

    #[test]
    fn mutated_scenes_are_parsed_or_refused(flips in prop::collection::vec((any::<Index>(), any::<u8>()), 1..6)) {
        let text = mutate(vsph::scene::DEFAULT_SCENE_TOML.as_bytes(), &flips, None);
        if let Ok(scene) = vsph::scene::Scene::from_toml_str(&String::from_utf8_lossy(&text)) {
            prop_assert!(scene.validate().is_ok());
        }
    }
}
