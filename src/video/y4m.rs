//! YUV4MPEG2 (`.y4m`) streams: the uncompressed format ffmpeg and most tools write, read from a
//! file or from ffmpeg's stdout. 4:2:0, 4:2:2, 4:4:4 and mono, 8 bit, converted to RGB by
//! BT.601 (limited range unless the header says `XCOLORRANGE=FULL`).

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use anyhow::{Context, Result, bail};

use super::{FrameSource, SourceFrame};
use crate::artifact::RgbImage;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Chroma {
    /// Horizontal and vertical subsampling shifts.
    Sub(u32, u32),
    Mono,
}

pub struct Y4mSource {
    name: String,
    reader: Box<dyn BufRead>,
    width: u32,
    height: u32,
    fps: Option<f64>,
    chroma: Chroma,
    full_range: bool,
    index: u32,
}

fn read_line(r: &mut dyn BufRead, limit: usize) -> Result<Option<String>> {
    let mut buf = Vec::new();
    let n = r.take(limit as u64).read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(None);
    }
    if buf.last() != Some(&b'\n') {
        bail!("header line longer than {limit} bytes or cut off");
    }
    buf.pop();
    Ok(Some(String::from_utf8_lossy(&buf).into_owned()))
}

impl Y4mSource {
    pub fn open(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
        Self::from_reader(path.display().to_string(), Box::new(BufReader::new(file)))
    }

    /// Reads the stream header from `reader`.
    pub fn from_reader(name: String, mut reader: Box<dyn BufRead>) -> Result<Self> {
        let header = read_line(reader.as_mut(), 4096)
            .with_context(|| format!("{name}: unreadable Y4M header"))?
            .with_context(|| format!("{name}: empty stream"))?;
        let mut tokens = header.split(' ');
        if tokens.next() != Some("YUV4MPEG2") {
            bail!("{name} is not a YUV4MPEG2 stream");
        }
        let (mut width, mut height, mut fps, mut chroma, mut full_range) = (0, 0, None, Chroma::Sub(1, 1), false);
        for t in tokens.filter(|t| !t.is_empty()) {
            let (tag, value) = t.split_at(1);
            match tag {
                "W" => width = value.parse().with_context(|| format!("{name}: bad width {value}"))?,
                "H" => height = value.parse().with_context(|| format!("{name}: bad height {value}"))?,
                "F" => {
                    let (n, d) = value.split_once(':').with_context(|| format!("{name}: bad rate {value}"))?;
                    let (n, d): (f64, f64) = (n.parse()?, d.parse()?);
                    fps = (n > 0.0 && d > 0.0).then_some(n / d);
                }
                "C" => {
                    chroma = match value {
                        v if v.starts_with("420") => Chroma::Sub(1, 1),
                        "422" => Chroma::Sub(1, 0),
                        "444" => Chroma::Sub(0, 0),
                        "mono" => Chroma::Mono,
                        other => {
                            bail!("{name}: unsupported Y4M colour space C{other} (8-bit 420, 422, 444, mono are read)")
                        }
                    }
                }
                "X" if value == "COLORRANGE=FULL" => full_range = true,
                _ => {}
            }
        }
        if width == 0 || height == 0 {
            bail!("{name}: Y4M header without a frame size");
        }
        Ok(Self { name, reader, width, height, fps, chroma, full_range, index: 0 })
    }

    fn to_rgb(&self, y: &[u8], u: &[u8], v: &[u8]) -> Vec<u8> {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut out = Vec::with_capacity(3 * w * h);
        let (sx, sy, cw) = match self.chroma {
            Chroma::Sub(sx, sy) => (sx, sy, w.div_ceil(1 << sx)),
            Chroma::Mono => (0, 0, 0),
        };
        for row in 0..h {
            for col in 0..w {
                let luma = f32::from(y[row * w + col]);
                let (cb, cr) = if self.chroma == Chroma::Mono {
                    (128.0, 128.0)
                } else {
                    let ci = (row >> sy) * cw + (col >> sx);
                    (f32::from(u[ci]), f32::from(v[ci]))
                };
                let (yy, scale) = if self.full_range { (luma, 1.0) } else { (luma - 16.0, 255.0 / 219.0) };
                let cscale = if self.full_range { 1.0 } else { 255.0 / 224.0 };
                let (pb, pr) = ((cb - 128.0) * cscale, (cr - 128.0) * cscale);
                let yv = yy * scale;
                let px = [yv + 1.402 * pr, yv - 0.344_136 * pb - 0.714_136 * pr, yv + 1.772 * pb];
                out.extend(px.map(|c| c.round().clamp(0.0, 255.0) as u8));
            }
        }
        out
    }
}

impl FrameSource for Y4mSource {
    fn describe(&self) -> String {
        self.name.clone()
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let Some(line) =
            read_line(self.reader.as_mut(), 4096).with_context(|| format!("{}: frame {}", self.name, self.index))?
        else {
            return Ok(None);
        };
        if !line.starts_with("FRAME") {
            bail!("{}: frame {} does not start with FRAME", self.name, self.index);
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let chroma_len = match self.chroma {
            Chroma::Sub(sx, sy) => w.div_ceil(1 << sx) * h.div_ceil(1 << sy),
            Chroma::Mono => 0,
        };
        let mut buf = vec![0u8; w * h + 2 * chroma_len];
        self.reader.read_exact(&mut buf).with_context(|| format!("{}: frame {} is cut off", self.name, self.index))?;
        let (y, rest) = buf.split_at(w * h);
        let (u, v) = rest.split_at(chroma_len);
        let data = self.to_rgb(y, u, v);
        self.index += 1;
        Ok(Some(SourceFrame { image: RgbImage { width: self.width, height: self.height, data }, truth: Vec::new() }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_444_full_range_grey_and_colour() {
        let mut s = b"YUV4MPEG2 W2 H1 F25:1 C444 XCOLORRANGE=FULL\nFRAME\n".to_vec();
        s.extend_from_slice(&[128, 76, 128, 85, 128, 255]); // Y: 128 76; U: 128 85; V: 128 255
        let mut src = Y4mSource::from_reader("t".into(), Box::new(std::io::Cursor::new(s))).unwrap();
        assert_eq!(src.fps(), Some(25.0));
        let f = src.next_frame().unwrap().unwrap().image;
        assert_eq!(&f.data[..3], &[128, 128, 128]);
        // BT.601 pure red is Y 76, Cb 85, Cr 255.
        assert!(f.data[3] >= 253 && f.data[4] <= 2 && f.data[5] <= 2, "{:?}", &f.data[3..]);
        assert!(src.next_frame().unwrap().is_none());
    }

    #[test]
    fn cut_off_frame_is_an_error() {
        let s = b"YUV4MPEG2 W4 H4 F25:1 C420jpeg\nFRAME\n\x10\x10".to_vec();
        let mut src = Y4mSource::from_reader("clip.y4m".into(), Box::new(std::io::Cursor::new(s))).unwrap();
        let e = format!("{:#}", src.next_frame().err().unwrap());
        assert!(e.contains("clip.y4m: frame 0 is cut off"), "{e}");
    }
}
