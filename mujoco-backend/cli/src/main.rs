//! `gpdmp`: the MuJoCo closed loop around GpDmp.fmu from the command line.

#![forbid(unsafe_code)]

mod args;
mod commands;
mod draw;
mod progress;
mod script;

use anyhow::Result;
use clap::{Parser, Subcommand};

use commands::{bench, goals, render, report, session, two_fmus};

/// The MuJoCo closed loop of gpdmp: a simulated 7-DoF arm, a simulated human teacher and
/// the learner GpDmp.fmu (Maeda et al., CoRL 2017), coupled through FMI 2.0 Co-Simulation.
///
/// Scenes are `assembly`, `table` and `free` (models/scenes/*.xml) or a path to an MJCF file
/// that includes models/arm/lwr.xml. Goals are the scene's `goal:<name>` sites, or `[x,y,z]`
/// positions (m, world frame) reached with the hand's start orientation.
#[derive(Parser)]
#[command(name = "gpdmp", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scripted session: the teacher demonstrates some goals through MuJoCo, then the
    /// robot tries others; for each it prints its uncertainty against the threshold, whether
    /// it executed or requested a demonstration, and how the movement went.
    Session(session::SessionArgs),
    /// Run the scripted session quietly and draw the scene with the hand's paths to a PNG:
    /// demonstrations in red, executed movements in blue, goals as green spheres.
    Render(render::RenderArgs),
    /// List a scene's goals and play the teacher's demonstration of each through MuJoCo
    /// without the FMU: reachability, tracking, contacts.
    Goals(goals::GoalsArgs),
    /// Measure the closed loop's speed: simulated seconds per wall-clock second with the FMU
    /// in the loop, and MuJoCo alone for comparison.
    Bench(bench::BenchArgs),
    /// Run the paper's experiments and the analyses beyond it; write a report folder.
    Report(report::ReportArgs),
    /// Run the loop with the arm as an FMU too (MujocoArm.fmu, as an SSP tool runs it): teach
    /// a demonstration through the arm's physics, then execute a goal 3 cm from its end.
    TwoFmus(two_fmus::TwoFmusArgs),
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Session(args) => session::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Goals(args) => goals::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Report(args) => report::run(&args).map(drop),
        Command::TwoFmus(args) => two_fmus::run(&args),
    }
}
