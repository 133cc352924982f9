//! `gpdmp two-fmus`: the loop with the arm as an FMU too (MujocoArm.fmu, as an SSP tool
//! runs it): teach a demonstration through the arm's physics, then execute a goal 3 cm
//! from its end.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use gpdmp_sim::artefacts::{self, ARM_FMU};

use crate::args::LearnerFmu;

#[derive(Args)]
pub struct TwoFmusArgs {
    #[command(flatten)]
    fmu: LearnerFmu,
    /// The packaged arm [default: fmu/MujocoArm.fmu in the `target` folder the gpdmp
    /// executable runs from].
    #[arg(long)]
    arm: Option<PathBuf>,
    /// Print the outcome as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs the scenario and prints its outcome.
pub fn run(args: &TwoFmusArgs) -> Result<()> {
    let arm = artefacts::fmu_path(args.arm.clone(), ARM_FMU).context("the arm FMU")?;
    let outcome = gpdmp_sim::two_fmus::run_scenario(&args.fmu.path()?, &arm)
        .context("the two-FMU scenario failed")?;
    if args.json {
        println!("{}", serde_json::to_string(&outcome)?);
    } else {
        println!(
            "demonstrations {}, executed {}, goal {:?}, hand {:?}: {:.4} mm; contact {} (largest {:.3} N); {:.2} s simulated",
            outcome.n_demos,
            outcome.executed,
            outcome.goal,
            outcome.hand,
            outcome.error * 1e3,
            outcome.contact,
            outcome.largest_contact_force,
            outcome.simulated
        );
    }
    Ok(())
}
