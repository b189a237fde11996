//! Progress bars for long work: drawn on a terminal, silent on a pipe.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

pub struct Progress(ProgressBar);

impl Progress {
    /// A bar of `len` steps (a spinner if unknown), hidden unless `enabled` and stderr is a terminal.
    pub fn new(enabled: bool, len: Option<u64>, label: &'static str) -> Self {
        let bar = match len {
            Some(n) => ProgressBar::new(n),
            None => ProgressBar::new_spinner(),
        };
        let style = match len {
            Some(_) => ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames, {elapsed}"),
            None => ProgressStyle::with_template("{spinner} {msg}: {pos} frames, {elapsed}"),
        }
        .expect("valid template");
        bar.set_style(style);
        bar.set_message(label);
        if !(enabled && std::io::stderr().is_terminal()) {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        Self(bar)
    }

    pub fn tick(&self) {
        self.0.inc(1);
    }

    pub fn done(&self) {
        self.0.finish_and_clear();
    }
}
