//! The stop flag: raised by Ctrl-C, SIGTERM or SIGHUP ([`crate::pipeline::interrupt`]), read by
//! the runner between frames and by work whose length a scene or an input sets (the SPH
//! substeps of a frame, a solid's sampling), so that a stop signal ends any run within a
//! substep's time.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Raises the flag; whether it was raised already.
pub fn request() -> bool {
    REQUESTED.swap(true, Ordering::SeqCst)
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
