//! Ctrl-C, SIGTERM (what `timeout` and container stops send) and SIGHUP: the handler only
//! raises the stop flag ([`crate::stop`]); the run stops at the next frame boundary or SPH
//! substep, whichever comes first (a frame whose simulation is stopped is dropped), and keeps
//! the file with its completed frames, marked as cut short. A second signal while that frame finishes ends the process at once (exit code 130);
//! the chunks committed before it are complete, and `vsph recover` makes the file whole.

/// Installs the Ctrl-C handler (once per process; later calls do nothing).
pub fn install() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let handler = || {
            if crate::stop::request() {
                eprintln!("vsph: stopped at once (second interrupt)");
                std::process::exit(130);
            }
        };
        if let Err(e) = ctrlc::set_handler(handler) {
            eprintln!("vsph: cannot install the Ctrl-C handler: {e}");
        }
    });
}

/// Whether Ctrl-C was pressed (or SIGTERM or SIGHUP received).
pub fn requested() -> bool {
    crate::stop::requested()
}
