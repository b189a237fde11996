//! Any other container (AVI, MP4, MOV, ...) through `ffmpeg` on PATH, piped as Y4M.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};

use anyhow::{Context, Result};

use super::y4m::Y4mSource;

/// Starts `ffmpeg` decoding `input` to a 4:4:4 Y4M stream on its stdout.
pub fn open(input: &Path) -> Result<Y4mSource> {
    let mut child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(input)
        .args(["-f", "yuv4mpegpipe", "-pix_fmt", "yuv444p", "-strict", "-1", "-"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| {
            anyhow::anyhow!(
                "reading {} needs ffmpeg on PATH ({e}); install it (e.g. `apt-get install ffmpeg`) \
                 or give a directory of PNG frames, a .y4m or a .gif",
                input.display()
            )
        })?;
    let stdout = child.stdout.take().context("ffmpeg has no stdout")?;
    let pipe = Pipe { child, out: BufReader::new(stdout) };
    Y4mSource::from_reader(format!("{} (via ffmpeg)", input.display()), Box::new(pipe))
        .with_context(|| format!("ffmpeg could not decode {}", input.display()))
}

/// ffmpeg's stdout; the process is reaped when the stream is dropped.
struct Pipe {
    child: Child,
    out: BufReader<ChildStdout>,
}

impl Read for Pipe {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.out.read(buf)
    }
}

impl BufRead for Pipe {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.out.fill_buf()
    }
    fn consume(&mut self, n: usize) {
        self.out.consume(n)
    }
}

impl Drop for Pipe {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
