//! `vsph bench`: milliseconds per frame of each reconstruction stage on synthetic waves at a
//! chosen size (the paper's 352×288 by default), with the machine's core count. Stages run as
//! the pipeline runs them, on the previous stage's output, without logging.

use std::fmt;
use std::time::Instant;

use crate::artifact::Artifact;
use crate::log::topics::VIDEO_FRAME;
use crate::pipeline::stage::{self, Outbox, Stage};
use crate::scene::Scene;
use crate::synth::{Preset, SynthSpec};

/// The mean time of one stage per input frame.
#[derive(Clone, Debug)]
pub struct StageTime {
    pub stage: &'static str,
    pub ms_per_frame: f64,
}

/// A benchmark run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub threads: usize,
    pub times: Vec<StageTime>,
    pub volume_particles: usize,
}

/// Times sfs, clean, remap, velocity and volume over `frames` frames of `width`×`height` waves
/// (the first two frames warm up and are not counted; the velocity stage emits with a lag of
/// two frames, so every stage has then reached its steady state).
pub fn reconstruction(scene: &Scene, width: u32, height: u32, frames: u32) -> anyhow::Result<BenchReport> {
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height, spec.frames) = (width, height, frames + 2);
    let names = ["sfs", "clean", "remap", "velocity", "volume"];
    let mut stages: Vec<Box<dyn Stage>> = names.iter().filter_map(|n| stage::build(n, scene)).collect();
    let mut total_ms = vec![0.0; stages.len()];
    let mut volume_particles = 0;
    for k in 0..spec.frames {
        let counted = k >= 2;
        let mut queue = vec![(0usize, VIDEO_FRAME.to_string(), k, Artifact::Image(spec.render(k).image))];
        while let Some((from, topic, frame, artifact)) = queue.pop() {
            for i in from..stages.len() {
                if !stages[i].consumes(&topic) {
                    continue;
                }
                let mut out = Outbox::default();
                let start = Instant::now();
                stages[i].on_message(&topic, frame, &artifact, &mut out)?;
                if counted {
                    total_ms[i] += start.elapsed().as_secs_f64() * 1e3;
                }
                for (t, f, a) in out.messages.into_iter().rev() {
                    if let Artifact::Particles(p) = &a {
                        volume_particles = p.len();
                    }
                    queue.push((i + 1, t, f, a));
                }
            }
        }
    }
    let times = stages
        .iter()
        .zip(total_ms)
        .map(|(s, ms)| StageTime { stage: s.name(), ms_per_frame: ms / f64::from(frames.max(1)) })
        .collect();
    Ok(BenchReport { width, height, frames, threads: rayon::current_num_threads(), times, volume_particles })
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "reconstruction at {}x{}, {} frames, {} threads",
            self.width, self.height, self.frames, self.threads
        )?;
        writeln!(f, "{:<10} {:>12}", "stage", "ms/frame")?;
        for t in &self.times {
            writeln!(f, "{:<10} {:>12.2}", t.stage, t.ms_per_frame)?;
        }
        let total: f64 = self.times.iter().filter(|t| t.stage != "remap").map(|t| t.ms_per_frame).sum();
        writeln!(f, "sfs + clean + velocity + volume: {total:.1} ms/frame")?;
        writeln!(f, "volume particles per frame: {}", self.volume_particles)
    }
}
