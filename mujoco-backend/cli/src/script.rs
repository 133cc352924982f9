//! The scripted session behind `session` and `render`: the teacher demonstrates some
//! goals through MuJoCo, then the robot tries others (Algorithm 1 answering each with u
//! against u_trig), optionally answering its requests; and how its records are printed
//! and drawn.

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::Args;
use gpdmp_models::scenes;
use gpdmp_sim::metrics::MovementMetrics;
use gpdmp_sim::pose::Pose;
use gpdmp_sim::render::{Polyline, render_png};
use gpdmp_sim::scene::{self, Goal};
use gpdmp_sim::session::{AttemptRecord, Session, SessionConfig, TeachRecord};
use gpdmp_sim::teacher::TeacherSettings;
use nalgebra::Vector3;
use serde::Serialize;

use crate::args::{LearnerFmu, parse_param};
use crate::draw;
use crate::progress::{bar, say};

/// The scene, the FMU and the goals of a scripted session.
#[derive(Args, Clone)]
pub struct ScriptArgs {
    /// Scene name (assembly, table, free) or MJCF path.
    #[arg(long, default_value = "table")]
    pub scene: String,
    #[command(flatten)]
    pub fmu: LearnerFmu,
    /// Goals the teacher demonstrates first, comma-separated (default: the scene's script:
    /// table teaches the five train_* blocks and tries the test_* blocks; assembly teaches
    /// lower_plate, ratchet, screwdriver, hex_keys, upper_plate and tries the rest; free
    /// teaches [0.40,0.35,0.30] and tries a nearby and a far goal).
    /// A coordinate goal is written `[x,y,z]`, e.g. `--teach 'ratchet,[0.5,0.2,0.3]'`.
    #[arg(long)]
    pub teach: Option<String>,
    /// Goals the robot then tries, comma-separated (default: the scene's script).
    #[arg(long = "try")]
    pub attempt: Option<String>,
    /// When the robot requests a demonstration, let the teacher give it (Algorithm 1).
    #[arg(long)]
    pub answer_requests: bool,
    /// FMU parameter at initialisation, `name=value` (repeatable), e.g. `u_trig=0.09`.
    #[arg(long = "param", value_parser = parse_param)]
    pub params: Vec<(String, String)>,
    /// Seed of the teacher's variability.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Control (communication) period, s.
    #[arg(long, default_value_t = 0.01)]
    pub control_period: f64,
    /// Duration of each demonstration, s (also the FMU's `duration` unless given by --param).
    #[arg(long, default_value_t = 4.0)]
    pub duration: f64,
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
pub fn resolve_goal(spec: &str, goals: &[Goal], start: &Pose) -> Result<Goal> {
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

/// Everything a scripted session produced.
#[derive(Serialize)]
pub struct SessionReport {
    pub scene: String,
    pub seed: u64,
    pub control_period: f64,
    pub taught: Vec<TeachRecord>,
    pub attempts: Vec<AttemptRecord>,
    /// Demonstrations given in answer to requests.
    pub answered: Vec<TeachRecord>,
}

/// The session settings of `script`; the FMU's `duration` follows the demonstrations'
/// unless given as a parameter.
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

/// Runs `script`: teaches, tries (answering requests if asked); prints each record when
/// `verbose`.
pub fn scripted_session(script: &ScriptArgs, verbose: bool) -> Result<(Session, SessionReport)> {
    let scene_path = scene::scene_path(&script.scene);
    let fmu = script.fmu.path()?;
    let mut session = Session::new(&scene_path, &fmu, session_config(script))
        .with_context(|| format!("setting up scene {}", scene_path.display()))?;
    let default = scenes::script(&script.scene);
    let listed = |given: &Option<String>, default: &[&str]| match given {
        Some(list) => split_goal_list(list),
        None => default.iter().map(|&g| g.to_owned()).collect(),
    };
    let teach = listed(&script.teach, default.teach);
    let attempt = listed(&script.attempt, default.attempt);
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
    let bar = bar((teach.len() + attempt.len()) as u64, "session");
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

/// One line on a movement's contacts.
pub fn describe_contacts(metrics: &MovementMetrics) -> String {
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

/// Draws the session's paths and goals into its scene, to a PNG at `out`.
pub fn draw_session(
    session: &mut Session,
    report: &SessionReport,
    out: &Path,
    size: (u32, u32),
) -> Result<()> {
    let mut paths: Vec<Polyline> = report
        .taught
        .iter()
        .chain(&report.answered)
        .map(|t| draw::demonstration(t.measured.positions()))
        .collect();
    paths.extend(
        report
            .attempts
            .iter()
            .filter_map(|a| a.execution.as_ref())
            .map(|e| draw::execution(e.executed.positions())),
    );
    let markers: Vec<_> = report
        .taught
        .iter()
        .filter_map(|t| t.demonstration.hand.poses.last().map(|p| p.position))
        .chain(
            report
                .attempts
                .iter()
                .map(|a| Vector3::from(a.goal_position)),
        )
        .map(draw::goal)
        .collect();
    session.sim_mut().reset();
    render_png(session.sim_mut(), None, &paths, &markers, size, out)
        .with_context(|| format!("rendering {}", out.display()))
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
}
