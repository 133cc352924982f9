//! `gpdmp session`: one scripted session, printed as it runs (what the robot decided and
//! why), optionally kept as JSON and drawn to a PNG.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::script::{ScriptArgs, draw_session, scripted_session};

#[derive(Args)]
pub struct SessionArgs {
    #[command(flatten)]
    script: ScriptArgs,
    /// Also write the records (decisions, errors, contacts) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also draw the session's paths to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
}

/// Runs the session and prints its summary.
pub fn run(args: &SessionArgs) -> Result<()> {
    let (mut session, report) = scripted_session(&args.script, true)?;
    let executed = report
        .attempts
        .iter()
        .filter(|a| a.execution.is_some())
        .count();
    let requested = report.attempts.iter().filter(|a| a.requested_demo).count();
    println!(
        "{} demonstrations taught, {} goals tried: {} executed, {} requested; {:.1} s simulated",
        report.taught.len() + report.answered.len(),
        report.attempts.len(),
        executed,
        requested,
        session.time()
    );
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        println!("records written to {}", path.display());
    }
    if let Some(png) = &args.png {
        draw_session(&mut session, &report, png, (1280, 960))?;
        println!("picture written to {}", png.display());
    }
    session.finish()?;
    Ok(())
}
