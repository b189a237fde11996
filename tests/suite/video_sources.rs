//! Frame sources: image directories in name order, animated GIF, an MCAP image topic, Y4M, and
//! the frame range and stride options.

use crate::common;

use common::{scratch, vsph};
use vsph::artifact::Artifact;
use vsph::log::reader::LogReader;
use vsph::log::topics::{VIDEO_FRAME, kind_of};

fn frames_of(path: &std::path::Path) -> Vec<(u32, vsph::artifact::RgbImage)> {
    let log = LogReader::open(path).unwrap();
    log.read(VIDEO_FRAME, &kind_of(VIDEO_FRAME).unwrap())
        .unwrap()
        .into_iter()
        .map(|(k, a)| match a {
            Artifact::Image(i) => (k, i),
            _ => unreachable!(),
        })
        .collect()
}

fn shade(k: u8) -> image::Rgb<u8> {
    image::Rgb([10 * k, 255 - 10 * k, 7])
}

#[test]
fn directory_gif_y4m_and_mcap_sources_agree() {
    let dir = scratch("sources");
    std::fs::create_dir(dir.join("clip")).unwrap();
    for k in 0..6u8 {
        // Names sort as frames 0..5 even though they were written in another order.
        image::RgbImage::from_pixel(5, 3, shade(k)).save(dir.join(format!("clip/img_{k:03}.png"))).unwrap();
    }
    let o = vsph(&dir, &["record", "--input", "clip", "--out", "dir.mcap", "--first", "1", "--stride", "2"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let frames = frames_of(&dir.join("dir.mcap"));
    assert_eq!(frames.len(), 3);
    for (i, (k, img)) in frames.iter().enumerate() {
        assert_eq!(*k as usize, i);
        let s = shade(1 + 2 * i as u8).0;
        assert_eq!(&img.data[..3], &s);
    }
    // The first recording is itself a clip: its image topic reads back frame for frame.
    assert!(vsph(&dir, &["record", "--input", "dir.mcap", "--out", "again.mcap"]).status.success());
    assert_eq!(
        frames_of(&dir.join("again.mcap")).iter().map(|f| &f.1).collect::<Vec<_>>(),
        frames.iter().map(|f| &f.1).collect::<Vec<_>>()
    );

    // An animated GIF with exact palette colours.
    let file = std::fs::File::create(dir.join("clip.gif")).unwrap();
    let mut enc = image::codecs::gif::GifEncoder::new(file);
    let gif_frames = (0..4u8).map(|k| {
        let img = image::RgbaImage::from_pixel(6, 4, image::Rgba([40 * k, 80, 160, 255]));
        image::Frame::from_parts(img, 0, 0, image::Delay::from_numer_denom_ms(40, 1))
    });
    enc.encode_frames(gif_frames).unwrap();
    drop(enc);
    assert!(vsph(&dir, &["record", "--input", "clip.gif", "--out", "gif.mcap", "--count", "3"]).status.success());
    let g = frames_of(&dir.join("gif.mcap"));
    assert_eq!(g.len(), 3);
    assert_eq!(&g[2].1.data[..3], &[80, 80, 160]);
    assert_eq!(LogReader::open(&dir.join("gif.mcap")).unwrap().run_info().unwrap().fps, 25.0);

    // Y4M, 4:4:4 full range: mid grey.
    let mut y4m = b"YUV4MPEG2 W2 H2 F30:1 C444 XCOLORRANGE=FULL\n".to_vec();
    for v in [100u8, 150] {
        y4m.extend_from_slice(b"FRAME\n");
        y4m.extend_from_slice(&[v; 4]);
        y4m.extend_from_slice(&[128; 8]);
    }
    std::fs::write(dir.join("clip.y4m"), y4m).unwrap();
    assert!(vsph(&dir, &["record", "--input", "clip.y4m", "--out", "y.mcap"]).status.success());
    let y = frames_of(&dir.join("y.mcap"));
    assert_eq!(y.iter().map(|f| f.1.data[0]).collect::<Vec<_>>(), vec![100, 150]);
    assert_eq!(LogReader::open(&dir.join("y.mcap")).unwrap().run_info().unwrap().fps, 30.0);
}

#[test]
fn synth_writes_png_frames_with_truth() {
    let dir = scratch("synth_dir");
    let o = vsph(&dir, &["synth", "--out", "waves", "--frames", "3", "--size", "32x24", "--noise", "1.5"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let pngs = std::fs::read_dir(dir.join("waves"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(pngs, 3);
    let truth = LogReader::open(&dir.join("waves/truth.mcap")).unwrap();
    let h = truth.read("/truth/height", &kind_of("/truth/height").unwrap()).unwrap();
    assert_eq!(h.len(), 3);
    assert!(vsph(&dir, &["synth", "--out", "s.mcap", "--preset", "sphere"]).status.success());
    let r = LogReader::open(&dir.join("s.mcap")).unwrap().run_info().unwrap();
    assert_eq!((r.width, r.height), (128, 128));
}
