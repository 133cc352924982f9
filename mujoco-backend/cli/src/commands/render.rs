//! `gpdmp render`: the scripted session run quietly and drawn to a PNG, or only the
//! teacher's intended paths to every goal of the scene (no FMU).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use gpdmp_sim::render::render_png;
use gpdmp_sim::scene;
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::{Teacher, TeacherSettings};

use crate::args::parse_size;
use crate::draw;
use crate::script::{ScriptArgs, draw_session, scripted_session};

#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    script: ScriptArgs,
    /// Output PNG.
    #[arg(long, short, default_value = "scene.png")]
    out: PathBuf,
    /// Draw only the teacher's intended paths to every goal (no FMU needed).
    #[arg(long)]
    teacher_only: bool,
    /// Image size, `WIDTHxHEIGHT` (at most the model's offscreen buffer).
    #[arg(long, default_value = "1280x960", value_parser = parse_size)]
    size: (u32, u32),
}

/// Draws the picture and prints its path.
pub fn run(args: &RenderArgs) -> Result<()> {
    if args.teacher_only {
        let scene_path = scene::scene_path(&args.script.scene);
        let mut sim = ArmSim::load(&scene_path)?;
        let teacher = Teacher::new(scene::obstacles(&sim), TeacherSettings::default());
        let start = sim.hand_pose();
        let goals = scene::goals(&sim);
        let paths = goals
            .iter()
            .map(|g| {
                teacher
                    .intended_path(&start, g, args.script.control_period)
                    .map(|p| draw::demonstration(p.positions()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        render_png(
            &mut sim,
            None,
            &paths,
            &draw::goal_markers(&goals),
            args.size,
            &args.out,
        )?;
    } else {
        let (mut session, report) = scripted_session(&args.script, false)?;
        draw_session(&mut session, &report, &args.out, args.size)?;
        session.finish()?;
    }
    println!("{}", args.out.display());
    Ok(())
}
