//! The `vsph` command line: parses the arguments (`cli`, one file per subcommand) and runs the
//! command on the thread pool; every error is one line on stderr and exit code 2.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let level = match args.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(format!("vsph={level}"))).init();
    vsph::pipeline::interrupt::install();
    // The command runs on a worker of the thread pool, so the pool's idle workers do not
    // compete with it for the cores between parallel loops (RAYON_NUM_THREADS sets the size).
    let outcome = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| cli::run(args)),
        Err(e) => Err(anyhow::anyhow!("cannot start the thread pool: {e}")),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("vsph: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
