//! `gpdmp goals`: a scene's goals, each demonstrated by the teacher through MuJoCo
//! without the FMU: reachability, tracking, contacts.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use gpdmp_sim::ik::HandKinematics;
use gpdmp_sim::rehearsal::rehearse;
use gpdmp_sim::render::render_png;
use gpdmp_sim::scene;
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::{Teacher, TeacherSettings};
use rand::SeedableRng;

use crate::draw;
use crate::progress::{bar, say};
use crate::script::describe_contacts;

#[derive(Args)]
pub struct GoalsArgs {
    /// Scene name (assembly, table, free) or MJCF path.
    #[arg(long, default_value = "table")]
    scene: String,
    /// Seed of the teacher's variability.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Draw the demonstrations to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
}

/// Rehearses every goal; fails when any goal failed or touched an obstacle.
pub fn run(args: &GoalsArgs) -> Result<()> {
    let scene_path = scene::scene_path(&args.scene);
    let mut sim = ArmSim::load(&scene_path)
        .with_context(|| format!("loading scene {}", scene_path.display()))?;
    let teacher = Teacher::new(scene::obstacles(&sim), TeacherSettings::default());
    let start = sim.layout().start_posture(sim.model());
    let mut kinematics = HandKinematics::new(sim.model_handle(), sim.layout().clone(), start);
    let goals = scene::goals(&sim);
    if goals.is_empty() {
        println!(
            "{} has no goal sites (goals are given as [x,y,z])",
            scene_path.display()
        );
        return Ok(());
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let bar = bar(goals.len() as u64, "goals");
    let mut paths = Vec::new();
    let mut failures = 0;
    for goal in &goals {
        bar.set_message(goal.name.clone());
        let p = goal.pose.position;
        match rehearse(
            &mut sim,
            &teacher,
            &mut kinematics,
            goal,
            0.01,
            0.3,
            &mut rng,
        ) {
            Ok(r) => {
                say(
                    &bar,
                    format!(
                        "{:<18} ({:.3}, {:.3}, {:.3})  final error {:.2} mm, {:.2} deg; {:.1} mm mean from intended; {}",
                        goal.name,
                        p.x,
                        p.y,
                        p.z,
                        r.metrics.final_position_error * 1e3,
                        r.metrics.final_orientation_error.to_degrees(),
                        r.metrics.path_deviation.mean * 1e3,
                        describe_contacts(&r.metrics)
                    ),
                );
                failures += usize::from(r.metrics.in_contact());
                paths.push(draw::demonstration(r.measured.positions()));
            }
            Err(e) => {
                failures += 1;
                say(&bar, format!("{:<18} FAILED: {e}", goal.name));
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(png) = &args.png {
        sim.reset();
        render_png(
            &mut sim,
            None,
            &paths,
            &draw::goal_markers(&goals),
            (1280, 960),
            png,
        )?;
        println!("picture written to {}", png.display());
    }
    if failures > 0 {
        bail!(
            "{failures} of {} goals failed or touched an obstacle",
            goals.len()
        );
    }
    Ok(())
}
