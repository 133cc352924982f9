//! `gpdmp bench`: the closed loop's speed, simulated seconds per wall-clock second with
//! the FMU executing, and MuJoCo alone for comparison.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use gpdmp_sim::scene;
use gpdmp_sim::session::{Session, SessionConfig};
use gpdmp_sim::sim::ArmSim;

use crate::args::LearnerFmu;
use crate::progress::bar;
use crate::script::resolve_goal;

#[derive(Args)]
pub struct BenchArgs {
    #[command(flatten)]
    fmu: LearnerFmu,
    /// Simulated seconds of closed-loop execution to time.
    #[arg(long, default_value_t = 300.0)]
    seconds: f64,
    /// Control (communication) period, s.
    #[arg(long, default_value_t = 0.01)]
    control_period: f64,
}

/// Times MuJoCo alone, then the closed loop executing a learned primitive.
pub fn run(args: &BenchArgs) -> Result<()> {
    let scene_path = scene::scene_path("free");
    // MuJoCo alone, for comparison.
    let mut sim = ArmSim::load(&scene_path)?;
    let steps = 100_000;
    let mut contacts = Vec::new();
    let began = Instant::now();
    for _ in 0..steps {
        sim.step(&mut contacts);
    }
    let physics_rate = steps as f64 / began.elapsed().as_secs_f64();
    println!(
        "MuJoCo alone: {:.0} physics steps/s = {:.0} simulated s per wall-clock s",
        physics_rate,
        physics_rate * sim.timestep()
    );

    let config = SessionConfig {
        control_period: args.control_period,
        ..SessionConfig::default()
    };
    let mut session = Session::new(&scene_path, &args.fmu.path()?, config)?;
    let start = session.hand_pose();
    let taught = resolve_goal("[0.45,0.25,0.25]", &[], &start)?;
    let nearby = resolve_goal("[0.47,0.22,0.27]", &[], &start)?;
    session.teach(&taught)?;
    session.return_to_start()?;
    let bar = bar(args.seconds.ceil() as u64, "simulated s");
    let t0 = session.time();
    let began = Instant::now();
    // Time spent in the FMU-driven executions alone (no teacher IK for the return).
    let (mut executing_sim, mut executing_wall, mut executed) = (0.0, 0.0, 0);
    while session.time() - t0 < args.seconds {
        let (sim_before, wall_before) = (session.time(), Instant::now());
        let record = session.attempt(&nearby)?;
        executing_wall += wall_before.elapsed().as_secs_f64();
        executing_sim += session.time() - sim_before;
        executed += usize::from(record.execution.is_some());
        session.return_to_start()?;
        bar.set_position((session.time() - t0) as u64);
    }
    bar.finish_and_clear();
    let wall = began.elapsed().as_secs_f64();
    let simulated = session.time() - t0;
    println!(
        "closed loop with GpDmp.fmu at {:.0} Hz ({executed} executions of a learned primitive):",
        1.0 / session.config().control_period
    );
    println!(
        "  executing: {executing_sim:.1} simulated s in {executing_wall:.2} wall-clock s = {:.1} simulated s per wall-clock s",
        executing_sim / executing_wall
    );
    println!(
        "  with the returns to the start posture: {simulated:.1} simulated s in {wall:.2} wall-clock s = {:.1} simulated s per wall-clock s",
        simulated / wall
    );
    session.finish()?;
    Ok(())
}
