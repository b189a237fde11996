//! The synthetic clips of [`crate::synth`] as a frame source, with their truth channels.

use super::{FrameSource, Result, SourceFrame};
use crate::artifact::Artifact;
use crate::log::topics::{TRUTH_HEIGHT, TRUTH_VELOCITY};
use crate::synth::SynthSpec;

pub struct SynthSource {
    spec: SynthSpec,
    next: u32,
}

impl SynthSource {
    pub fn new(spec: SynthSpec) -> Self {
        Self { spec, next: 0 }
    }
}

impl FrameSource for SynthSource {
    fn describe(&self) -> String {
        self.spec.describe()
    }

    fn fps(&self) -> Option<f64> {
        Some(self.spec.fps)
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        if self.next >= self.spec.frames {
            return Ok(None);
        }
        let f = self.spec.render(self.next);
        self.next += 1;
        let mut beside = vec![(TRUTH_HEIGHT, Artifact::Field(f.height))];
        if let Some(v) = f.velocity {
            beside.push((TRUTH_VELOCITY, Artifact::Field(v)));
        }
        Ok(Some(SourceFrame { image: f.image, beside }))
    }
}
