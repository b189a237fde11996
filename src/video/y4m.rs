//! YUV4MPEG2 (`.y4m`) streams: the uncompressed format ffmpeg and most tools write, read from a
//! file or from ffmpeg's stdout. 4:2:0, 4:2:2, 4:4:4 and mono, 8 bit, converted to RGB by
//! BT.601 (limited range unless the header says `XCOLORRANGE=FULL`). The header is read as
//! bytes: a size beyond [`super::MAX_FRAME_PIXELS`], a token that is not ASCII or a line longer
//! than 4 KiB is refused, not decoded.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use super::{FrameSource, Result, SourceFrame, VideoError, check_frame_size};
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

/// One header line without its newline, `None` at the end of the stream, `Some(Err(problem))`
/// for a line that is too long, cut off or not ASCII.
fn read_line(r: &mut dyn BufRead, limit: usize) -> std::io::Result<Option<Result<String, String>>> {
    let mut buf = Vec::new();
    let n = r.take(limit as u64).read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(None);
    }
    if buf.last() != Some(&b'\n') {
        return Ok(Some(Err(format!("has a header line longer than {limit} bytes or cut off"))));
    }
    buf.pop();
    if !buf.is_ascii() {
        return Ok(Some(Err("has a header line that is not ASCII".into())));
    }
    Ok(Some(Ok(String::from_utf8(buf).expect("ASCII is UTF-8"))))
}

fn number<T: std::str::FromStr>(name: &str, what: &str, value: &str) -> Result<T> {
    value.parse().map_err(|_| VideoError::format(name, format!("bad {what} `{value}` in the Y4M header")))
}

impl Y4mSource {
    pub fn open(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| VideoError::io(&name, e))?;
        Self::from_reader(name, Box::new(BufReader::new(file)))
    }

    /// Reads the stream header from `reader`.
    pub fn from_reader(name: String, mut reader: Box<dyn BufRead>) -> Result<Self> {
        let header = match read_line(reader.as_mut(), 4096).map_err(|e| VideoError::io(&name, e))? {
            None => return Err(VideoError::format(&name, "is an empty stream")),
            Some(line) => line.map_err(|problem| VideoError::format(&name, problem))?,
        };
        let mut tokens = header.split(' ');
        if tokens.next() != Some("YUV4MPEG2") {
            return Err(VideoError::format(&name, "is not a YUV4MPEG2 stream"));
        }
        let (mut width, mut height, mut fps, mut chroma, mut full_range) = (0u32, 0u32, None, Chroma::Sub(1, 1), false);
        for t in tokens.filter(|t| !t.is_empty()) {
            let (tag, value) = t.split_at(1);
            match tag {
                "W" => width = number(&name, "width", value)?,
                "H" => height = number(&name, "height", value)?,
                "F" => {
                    let rate = || VideoError::format(&name, format!("bad frame rate `{value}` in the Y4M header"));
                    let (n, d) = value.split_once(':').ok_or_else(rate)?;
                    let (n, d): (f64, f64) = (n.parse().map_err(|_| rate())?, d.parse().map_err(|_| rate())?);
                    fps = (n > 0.0 && d > 0.0 && (n / d).is_finite()).then_some(n / d);
                }
                "C" => {
                    chroma = match value {
                        v if v.starts_with("420") => Chroma::Sub(1, 1),
                        "422" => Chroma::Sub(1, 0),
                        "444" => Chroma::Sub(0, 0),
                        "mono" => Chroma::Mono,
                        other => {
                            return Err(VideoError::format(
                                &name,
                                format!("unsupported Y4M colour space C{other} (8-bit 420, 422, 444, mono are read)"),
                            ));
                        }
                    }
                }
                "X" if value == "COLORRANGE=FULL" => full_range = true,
                _ => {}
            }
        }
        if width == 0 || height == 0 {
            return Err(VideoError::format(&name, "has a Y4M header without a frame size"));
        }
        check_frame_size(&name, width.into(), height.into())?;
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
        let (name, index) = (self.name.clone(), self.index);
        let frame_error = |problem: &str| VideoError::frame(&name, index, problem);
        let line = match read_line(self.reader.as_mut(), 4096).map_err(|e| VideoError::io(&name, e))? {
            None => return Ok(None),
            Some(line) => line.map_err(|problem| frame_error(&problem))?,
        };
        if !line.starts_with("FRAME") {
            return Err(frame_error("does not start with FRAME"));
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let chroma_len = match self.chroma {
            Chroma::Sub(sx, sy) => w.div_ceil(1 << sx) * h.div_ceil(1 << sy),
            Chroma::Mono => 0,
        };
        let mut buf = vec![0u8; w * h + 2 * chroma_len];
        self.reader.read_exact(&mut buf).map_err(|_| frame_error("is cut off"))?;
        let (y, rest) = buf.split_at(w * h);
        let (u, v) = rest.split_at(chroma_len);
        let data = self.to_rgb(y, u, v);
        self.index += 1;
        Ok(Some(SourceFrame { image: RgbImage { width: self.width, height: self.height, data }, beside: Vec::new() }))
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
        let e = src.next_frame().err().unwrap().to_string();
        assert_eq!(e, "clip.y4m: frame 0 is cut off");
    }

    fn header_error(header: &[u8]) -> String {
        let mut s = header.to_vec();
        s.extend_from_slice(b"\nFRAME\n");
        match Y4mSource::from_reader("h.y4m".into(), Box::new(std::io::Cursor::new(s))) {
            Ok(_) => panic!("{} was accepted", String::from_utf8_lossy(header)),
            Err(e) => e.to_string(),
        }
    }

    /// Headers found by a hostile run: a non-ASCII token once panicked (a split inside a
    /// character), a 4294967295² frame overflowed the buffer size, 60000² aborted on allocation.
    #[test]
    fn hostile_headers_are_refused_by_name() {
        assert_eq!(header_error("YUV4MPEG2 W4 H4 \u{e9}x".as_bytes()), "h.y4m: has a header line that is not ASCII");
        let huge = header_error(b"YUV4MPEG2 W4294967295 H4294967295 C420");
        assert!(huge.starts_with("h.y4m: frames of 4294967295x4294967295 px would need"), "{huge}");
        assert!(header_error(b"YUV4MPEG2 W60000 H60000").contains("at most 16777216 pixels"));
        assert_eq!(header_error(b"YUV4MPEG2 W99999999999 H4"), "h.y4m: bad width `99999999999` in the Y4M header");
        assert_eq!(header_error(b"YUV4MPEG2 W4 H4 F1:x"), "h.y4m: bad frame rate `1:x` in the Y4M header");
        assert_eq!(header_error(b"YUV4MPEG2 W4"), "h.y4m: has a Y4M header without a frame size");
        assert_eq!(header_error(b"MPEG W4 H4"), "h.y4m: is not a YUV4MPEG2 stream");
    }
}
