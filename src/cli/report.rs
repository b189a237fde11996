//! `vsph report`: a folder of charts, a contact sheet and an index page made from a recording.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct ReportArgs {
    /// The recording.
    file: PathBuf,
    /// Directory for the report (default: `<file stem>-report` beside the recording).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

pub fn run(a: ReportArgs) -> Result<ExitCode> {
    let out = a.out.unwrap_or_else(|| {
        let stem = a.file.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        a.file.with_file_name(format!("{stem}-report"))
    });
    let r = vsph::report::write(&a.file, &out)?;
    outln!(
        "wrote {} with {} charts and a contact sheet of {} frames: open {}",
        r.dir.display(),
        r.charts.len(),
        r.sheet_frames.len(),
        r.dir.join("index.html").display()
    );
    for m in &r.missing {
        outln!("  left out: {m}");
    }
    Ok(ExitCode::SUCCESS)
}
