//! `gpdmp`: the MuJoCo closed loop around GpDmp.fmu from the command line.

use std::path::{Path, PathBuf};
use std::time::Instant;

mod report;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use gpdmp_sim::ik::HandKinematics;
use gpdmp_sim::metrics::MovementMetrics;
use gpdmp_sim::path::HandPath;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::rehearsal::rehearse;
use gpdmp_sim::render::{Marker, Polyline, render_png};
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::session::{AttemptRecord, Session, SessionConfig, TeachRecord};
use gpdmp_sim::sim::ArmSim;
use gpdmp_sim::teacher::{Teacher, TeacherSettings};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rand::SeedableRng;
use serde::Serialize;

const DEFAULT_FMU: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/fmu/GpDmp.fmu");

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
    Session(SessionArgs),
    /// Run the scripted session quietly and draw the scene with the hand's paths to a PNG:
    /// demonstrations in red, executed movements in blue, goals as green spheres.
    Render(RenderArgs),
    /// List a scene's goals and play the teacher's demonstration of each through MuJoCo
    /// without the FMU: reachability, tracking, contacts.
    Goals(GoalsArgs),
    /// Measure the closed loop's speed: simulated seconds per wall-clock second with the FMU
    /// in the loop, and MuJoCo alone for comparison.
    Bench(BenchArgs),
    /// Run the paper's experiments and the analyses beyond it; write a report folder.
    Report(report::ReportArgs),
    /// Run the loop with the arm as an FMU too (MujocoArm.fmu, as an SSP tool runs it): teach
    /// a demonstration through the arm's physics, then execute a goal 3 cm from its end.
    TwoFmus(TwoFmusArgs),
}

#[derive(Args)]
struct TwoFmusArgs {
    /// The packaged learner.
    #[arg(long, default_value = DEFAULT_FMU)]
    fmu: PathBuf,
    /// The packaged arm.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/fmu/MujocoArm.fmu"))]
    arm: PathBuf,
    /// Print the outcome as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Clone)]
struct ScriptArgs {
    /// Scene name (assembly, table, free) or MJCF path.
    #[arg(long, default_value = "table")]
    scene: String,
    /// The packaged learner.
    #[arg(long, default_value = DEFAULT_FMU)]
    fmu: PathBuf,
    /// Goals the teacher demonstrates first, comma-separated (default: the scene's script:
    /// table teaches the five train_* blocks and tries the test_* blocks; assembly teaches
    /// lower_plate, ratchet, screwdriver, hex_keys, upper_plate and tries the rest; free
    /// teaches [0.40,0.35,0.30] and tries a nearby and a far goal).
    /// A coordinate goal is written `[x,y,z]`, e.g. `--teach 'ratchet,[0.5,0.2,0.3]'`.
    #[arg(long)]
    teach: Option<String>,
    /// Goals the robot then tries, comma-separated (default: the scene's script).
    #[arg(long = "try")]
    attempt: Option<String>,
    /// When the robot requests a demonstration, let the teacher give it (Algorithm 1).
    #[arg(long)]
    answer_requests: bool,
    /// FMU parameter at initialisation, `name=value` (repeatable), e.g. `u_trig=0.09`.
    #[arg(long = "param", value_parser = parse_param)]
    params: Vec<(String, String)>,
    /// Seed of the teacher's variability.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Control (communication) period, s.
    #[arg(long, default_value_t = 0.01)]
    control_period: f64,
    /// Duration of each demonstration, s (also the FMU's `duration` unless given by --param).
    #[arg(long, default_value_t = 4.0)]
    duration: f64,
}

#[derive(Args)]
struct SessionArgs {
    #[command(flatten)]
    script: ScriptArgs,
    /// Also write the records (decisions, errors, contacts) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also draw the session's paths to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
}

#[derive(Args)]
struct RenderArgs {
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

#[derive(Args)]
struct GoalsArgs {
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

#[derive(Args)]
struct BenchArgs {
    /// The packaged learner.
    #[arg(long, default_value = DEFAULT_FMU)]
    fmu: PathBuf,
    /// Simulated seconds of closed-loop execution to time.
    #[arg(long, default_value_t = 300.0)]
    seconds: f64,
    /// Control (communication) period, s.
    #[arg(long, default_value_t = 0.01)]
    control_period: f64,
}

fn parse_param(s: &str) -> Result<(String, String), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not name=value"))?;
    Ok((name.trim().to_owned(), value.trim().to_owned()))
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| v.parse::<u32>().map_err(|e| format!("`{v}`: {e}"));
    Ok((parse(w)?, parse(h)?))
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Session(args) => run_session(args),
        Command::Render(args) => run_render(args),
        Command::Goals(args) => run_goals(args),
        Command::Bench(args) => run_bench(args),
        Command::Report(args) => report::run(&args).map(drop),
        Command::TwoFmus(args) => run_two_fmus(&args),
    }
}

fn run_two_fmus(args: &TwoFmusArgs) -> Result<()> {
    let outcome = gpdmp_sim::two_fmus::run_scenario(&args.fmu, &args.arm)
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

/// The default script of each shipped scene: (taught, tried).
fn default_script(scene: &str) -> (Vec<&'static str>, Vec<&'static str>) {
    match scene {
        "table" => (
            vec![
                "train_table_1",
                "train_table_2",
                "train_table_3",
                "train_pole_1",
                "train_pole_2",
            ],
            vec!["test_table_1", "test_table_2", "test_pole", "test_far"],
        ),
        "assembly" => (
            vec![
                "lower_plate",
                "ratchet",
                "screwdriver",
                "hex_keys",
                "upper_plate",
            ],
            vec![
                "screw_left",
                "screw_middle",
                "screw_right",
                "wrench",
                "pliers",
            ],
        ),
        _ => (
            vec!["[0.40,0.35,0.30]"],
            vec!["[0.43,0.30,0.33]", "[0.35,-0.40,0.45]"],
        ),
    }
}

/// Splits `a,[x,y,z],b` at the commas outside brackets.
fn split_goal_list(list: &str) -> Vec<String> {
    let mut items = vec![String::new()];
    let mut depth = 0;
    for c in list.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                items.push(String::new());
                continue;
            }
            _ => {}
        }
        items.last_mut().expect("starts with one item").push(c);
    }
    items.into_iter().filter(|s| !s.trim().is_empty()).collect()
}

/// A goal by scene name or `[x,y,z]` (reached with the hand's start orientation).
fn resolve_goal(spec: &str, goals: &[Goal], start: &Pose) -> Result<Goal> {
    let spec = spec.trim();
    if let Some(inner) = spec.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
        let v: Vec<f64> = inner
            .split(',')
            .map(|c| c.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("goal `{spec}` is not [x,y,z]"))?;
        let [x, y, z] = v[..] else {
            bail!("goal `{spec}` needs three coordinates");
        };
        return Ok(Goal {
            name: format!("[{x:.3},{y:.3},{z:.3}]"),
            pose: Pose::new(Vector3::new(x, y, z), start.orientation),
        });
    }
    scene::goal(goals, spec).cloned().with_context(|| {
        let names: Vec<&str> = goals.iter().map(|g| g.name.as_str()).collect();
        format!(
            "the scene has no goal `{spec}`; its goals: {}",
            names.join(", ")
        )
    })
}

/// Prints above the progress bar (and also when the bar is hidden, e.g. output is piped).
fn say(bar: &ProgressBar, text: impl AsRef<str>) {
    bar.suspend(|| println!("{}", text.as_ref()));
}

fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{bar:30}] {pos}/{len} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_owned());
    bar
}

/// Everything a scripted session produced.
#[derive(Serialize)]
struct SessionReport {
    scene: String,
    seed: u64,
    control_period: f64,
    taught: Vec<TeachRecord>,
    attempts: Vec<AttemptRecord>,
    /// Demonstrations given in answer to requests.
    answered: Vec<TeachRecord>,
}

fn session_config(script: &ScriptArgs) -> SessionConfig {
    let mut parameters = script.params.clone();
    if !parameters.iter().any(|(n, _)| n == "duration") {
        parameters.push(("duration".into(), script.duration.to_string()));
    }
    SessionConfig {
        control_period: script.control_period,
        seed: script.seed,
        teacher: TeacherSettings {
            duration: script.duration,
            ..TeacherSettings::default()
        },
        parameters,
        ..SessionConfig::default()
    }
}

fn scripted_session(script: &ScriptArgs, verbose: bool) -> Result<(Session, SessionReport)> {
    let scene_path = scene::scene_path(&script.scene);
    let mut session = Session::new(&scene_path, &script.fmu, session_config(script))
        .with_context(|| format!("setting up scene {}", scene_path.display()))?;
    let (default_teach, default_try) = default_script(&script.scene);
    let listed = |given: &Option<String>, default: Vec<&str>| match given {
        Some(list) => split_goal_list(list),
        None => default.into_iter().map(str::to_owned).collect(),
    };
    let teach = listed(&script.teach, default_teach);
    let attempt = listed(&script.attempt, default_try);
    let start = session.hand_pose();
    let resolve = |specs: &[String], session: &Session| -> Result<Vec<Goal>> {
        specs
            .iter()
            .map(|s| resolve_goal(s, session.goals(), &start))
            .collect()
    };
    let teach = resolve(&teach, &session)?;
    let attempt = resolve(&attempt, &session)?;
    let mut report = SessionReport {
        scene: script.scene.clone(),
        seed: script.seed,
        control_period: session.config().control_period,
        taught: Vec::new(),
        attempts: Vec::new(),
        answered: Vec::new(),
    };
    let bar = progress(teach.len() + attempt.len(), "session");
    for goal in &teach {
        bar.set_message(format!("teaching {}", goal.name));
        let record = session
            .teach(goal)
            .with_context(|| format!("teaching {}", goal.name))?;
        if verbose {
            say(&bar, describe_teach(&record));
        }
        report.taught.push(record);
        session.return_to_start()?;
        bar.inc(1);
    }
    for goal in &attempt {
        bar.set_message(format!("trying {}", goal.name));
        let record = session
            .attempt(goal)
            .with_context(|| format!("trying {}", goal.name))?;
        if verbose {
            say(&bar, describe_attempt(&record));
        }
        let requested = record.requested_demo;
        report.attempts.push(record);
        session.return_to_start()?;
        if requested && script.answer_requests {
            let record = session
                .teach(goal)
                .with_context(|| format!("answering the request for {}", goal.name))?;
            if verbose {
                say(&bar, format!("  answered: {}", describe_teach(&record)));
            }
            report.answered.push(record);
            session.return_to_start()?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok((session, report))
}

fn describe_contacts(metrics: &MovementMetrics) -> String {
    if metrics.contacts.is_empty() {
        return "no contacts".into();
    }
    let list: Vec<String> = metrics
        .contacts
        .iter()
        .map(|c| {
            format!(
                "{} touched {} at {:.2}-{:.2} s ({} steps, max {:.1} N, {:.1} mm deep)",
                c.arm_body,
                c.obstacle,
                c.first_time,
                c.last_time,
                c.steps,
                c.max_force,
                c.max_penetration * 1e3
            )
        })
        .collect();
    format!("CONTACTS: {}", list.join("; "))
}

fn describe_teach(r: &TeachRecord) -> String {
    format!(
        "taught {:<18} demonstration tracked within {:.1} mm, ends {:.2} mm from the goal, {} -> {} demonstrations",
        r.goal,
        r.tracking_error_max * 1e3,
        r.metrics.final_position_error * 1e3,
        describe_contacts(&r.metrics),
        r.n_demos
    )
}

fn describe_attempt(r: &AttemptRecord) -> String {
    let relation = if r.confident { "<" } else { ">=" };
    let head = format!(
        "tried  {:<18} u = {:.3} m {relation} u_trig {:.3} m",
        r.goal, r.uncertainty, r.u_trig
    );
    match &r.execution {
        Some(e) => format!(
            "{head}: confident, EXECUTED: final error {:.2} mm / {:.2} deg, {:.1} cm mean ({:.1} cm max) from the teacher's path, IK residual {:.1} mm, {}",
            e.metrics.final_position_error * 1e3,
            e.metrics.final_orientation_error.to_degrees(),
            e.metrics.path_deviation.mean * 1e2,
            e.metrics.path_deviation.max * 1e2,
            e.max_ik_residual * 1e3,
            describe_contacts(&e.metrics)
        ),
        None if r.out_of_reach => format!("{head}: OUT OF REACH for the arm, nothing moved"),
        None if r.requested_demo => format!("{head}: not confident, REQUESTED a demonstration"),
        None => format!("{head}: neither executed nor requested (the FMU did not react)"),
    }
}

fn run_session(args: SessionArgs) -> Result<()> {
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

const RED: [f32; 4] = [0.85, 0.1, 0.1, 1.0];
const BLUE: [f32; 4] = [0.1, 0.3, 0.9, 1.0];
const GREEN: [f32; 4] = [0.1, 0.75, 0.2, 0.9];

fn polyline(path: &HandPath, rgba: [f32; 4]) -> Polyline {
    Polyline {
        points: path.positions().collect(),
        rgba,
        radius: 0.004,
    }
}

fn goal_markers<'a>(goals: impl Iterator<Item = &'a Goal>) -> Vec<Marker> {
    goals
        .map(|g| Marker {
            position: g.pose.position,
            rgba: GREEN,
            radius: 0.012,
        })
        .collect()
}

fn draw_session(
    session: &mut Session,
    report: &SessionReport,
    out: &Path,
    size: (u32, u32),
) -> Result<()> {
    let mut paths: Vec<Polyline> = report
        .taught
        .iter()
        .chain(&report.answered)
        .map(|t| polyline(&t.measured, RED))
        .collect();
    paths.extend(
        report
            .attempts
            .iter()
            .filter_map(|a| a.execution.as_ref())
            .map(|e| polyline(&e.executed, BLUE)),
    );
    let markers: Vec<Marker> = report
        .taught
        .iter()
        .filter_map(|t| t.demonstration.hand.poses.last().map(|p| p.position))
        .chain(
            report
                .attempts
                .iter()
                .map(|a| Vector3::from(a.goal_position)),
        )
        .map(|position| Marker {
            position,
            rgba: GREEN,
            radius: 0.012,
        })
        .collect();
    session.sim_mut().reset();
    render_png(session.sim_mut(), None, &paths, &markers, size, out)
        .with_context(|| format!("rendering {}", out.display()))
}

fn run_render(args: RenderArgs) -> Result<()> {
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
                    .map(|p| polyline(&p, RED))
            })
            .collect::<Result<Vec<_>, _>>()?;
        render_png(
            &mut sim,
            None,
            &paths,
            &goal_markers(goals.iter()),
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

fn run_goals(args: GoalsArgs) -> Result<()> {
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
    let bar = progress(goals.len(), "goals");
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
                paths.push(polyline(&r.measured, RED));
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
            &goal_markers(goals.iter()),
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

fn run_bench(args: BenchArgs) -> Result<()> {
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
    let mut session = Session::new(&scene_path, &args.fmu, config)?;
    let start = session.hand_pose();
    let taught = resolve_goal("[0.45,0.25,0.25]", &[], &start)?;
    let nearby = resolve_goal("[0.47,0.22,0.27]", &[], &start)?;
    session.teach(&taught)?;
    session.return_to_start()?;
    let bar = progress(args.seconds.ceil() as usize, "simulated s");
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_lists_split_at_commas_outside_brackets() {
        assert_eq!(
            split_goal_list("ratchet,[0.5,0.2,0.3], pliers,"),
            vec!["ratchet", "[0.5,0.2,0.3]", " pliers"]
        );
        assert!(split_goal_list("").is_empty());
    }

    #[test]
    fn coordinate_goals_parse_and_bad_ones_are_refused() {
        let start = Pose::new(Vector3::zeros(), nalgebra::UnitQuaternion::identity());
        let g = resolve_goal("[0.5, 0.2, 0.3]", &[], &start).unwrap();
        assert_eq!(g.pose.position, Vector3::new(0.5, 0.2, 0.3));
        assert!(resolve_goal("[0.5,0.2]", &[], &start).is_err());
        assert!(resolve_goal("[a,b,c]", &[], &start).is_err());
        let err = resolve_goal("nothing", &[], &start).unwrap_err();
        assert!(err.to_string().contains("no goal `nothing`"));
    }

    #[test]
    fn parameters_and_sizes_parse() {
        assert_eq!(
            parse_param("u_trig = 0.1").unwrap(),
            ("u_trig".into(), "0.1".into())
        );
        assert!(parse_param("u_trig").is_err());
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        assert!(parse_size("640").is_err());
    }
}
