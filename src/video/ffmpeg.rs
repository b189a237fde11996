//! Any other container (AVI, MP4, MOV, ...) through `ffmpeg` on PATH, piped as Y4M.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};

use super::y4m::Y4mSource;
use super::{Result, VideoError};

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
        .map_err(|source| VideoError::NoFfmpeg { input: input.display().to_string(), source })?;
    let stdout = child.stdout.take().expect("ffmpeg's stdout is piped");
    let pipe = Pipe { child, out: BufReader::new(stdout) };
    Y4mSource::from_reader(format!("{} (via ffmpeg)", input.display()), Box::new(pipe))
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
