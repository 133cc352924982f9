//! Fig. 5's text in the E1 section (Sec. 4.1): which run the figure draws, how it
//! differs from the paper's protocol, and whether and when each shown object's u fell
//! below u_trig, generated from the run's per-step uncertainties.

use super::super::data::{AssemblyResult, AssemblyRun, ExperimentPolicy};
use super::super::figures::fig5::{Fig5Run, Fig5Source};
use super::*;

/// Writes Fig. 5's paragraph and figure link into `md`.
pub(super) fn section(
    md: &mut String,
    assembly: &AssemblyResult,
    choice: &Fig5Run,
    figures: &[PathBuf],
) {
    let Some(run) = choice.run(assembly) else {
        return;
    };
    let name = |i: usize| assembly.targets.get(i).map_or("?", |t| t.name.as_str());
    let shown: Vec<&str> = choice.shown.iter().map(|&i| name(i)).collect();
    let shown_list = shown.join(", ");
    let main_runs = assembly.runs_of(ExperimentPolicy::MostUncertain).count();
    let caption = match choice.source {
        Fig5Source::Untouched { run: number } => {
            let _ = writeln!(
                md,
                "**Fig. 5.** Most uncertain run {number} above never requested any of {shown_list}, as in the \
                 paper's figure: the run is an ordinary one of this E1.\n"
            );
            format!(
                "Fig. 5: u of {shown_list} over the requests of most uncertain run {number}, in which none of them was demonstrated"
            )
        }
        Fig5Source::HeldOut => {
            let seed = assembly.held_out.as_ref().map_or(0, |h| h.seed);
            let candidates = assembly.targets.len() - choice.shown.len();
            let _ = writeln!(
                md,
                "**Fig. 5.** None of the {main_runs} most uncertain runs above left all of {shown_list} unrequested, \
                 so Fig. 5 is drawn from a dedicated run (`held_out` in data.json): most uncertain, teacher seed {seed}, \
                 starting from {}, with {shown_list} left out of the candidates, so that the policy chose its requests \
                 among the other {candidates} objects only and could never request them; the u of all {} objects was \
                 predicted after every demonstration. This differs from the paper's protocol, in which they were \
                 candidates that the policy did not request, and the run stops when the {candidates} candidates are \
                 confident, whatever u they have. It made {} ({}) and {}.\n",
                name(run.first),
                assembly.targets.len(),
                requests_made(run),
                order(assembly, run),
                if run.all_confident {
                    format!(
                        "ended with every candidate below u_trig = {:.0} cm",
                        assembly.u_trig * 100.0
                    )
                } else {
                    "spent the request budget before every candidate was confident".to_owned()
                },
            );
            format!(
                "Fig. 5: u of {shown_list} over the requests of the dedicated most uncertain run (seed {seed}) that held them out of the candidates"
            )
        }
        Fig5Source::Demonstrated {
            policy,
            run: number,
        } => {
            let first = run
                .steps
                .iter()
                .position(|step| choice.shown.contains(&step.requested))
                .map_or_else(String::new, |k| {
                    format!(" ({} at request {})", name(run.steps[k].requested), k + 1)
                });
            let _ = writeln!(
                md,
                "**Fig. 5.** Every most uncertain run requested one of {shown_list} and no run held them out, so \
                 Fig. 5 shows {} run {number}, in which one was demonstrated{first}, unlike the paper's figure.\n",
                policy.label()
            );
            format!(
                "Fig. 5: u of {shown_list} over the requests of {} run {number} (one of them was demonstrated)",
                policy.label()
            )
        }
    };
    let _ = writeln!(md, "{}\n", threshold_reading(assembly, run, choice));
    link_figure(md, figures, "fig5_screws_uncertainty", &caption);
}

fn requests_made(run: &AssemblyRun) -> String {
    let n = run.requests();
    format!("{n} request{}", if n == 1 { "" } else { "s" })
}

fn order(assembly: &AssemblyResult, run: &AssemblyRun) -> String {
    run.steps
        .iter()
        .map(|step| {
            assembly
                .targets
                .get(step.requested)
                .map_or("?", |t| t.name.as_str())
        })
        .collect::<Vec<_>>()
        .join(" → ")
}

/// The demonstrated object of `run` nearest to `target` (by goal position), and its
/// distance: the contexts whose demonstrations inform `target`'s prediction (Eq. 2).
fn nearest_demonstrated<'a>(
    assembly: &'a AssemblyResult,
    run: &AssemblyRun,
    target: usize,
) -> Option<(&'a str, f64)> {
    let at = assembly.targets.get(target)?.position;
    run.steps
        .iter()
        .filter_map(|step| assembly.targets.get(step.requested))
        .map(|other| {
            let d = (0..3)
                .map(|a| (other.position[a] - at[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            (other.name.as_str(), d)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Per shown object: when its u first fell below u_trig and where it ended; then how
/// many ended below (the paper: all three).
fn threshold_reading(assembly: &AssemblyResult, run: &AssemblyRun, choice: &Fig5Run) -> String {
    let u_trig = assembly.u_trig;
    let mut parts = Vec::new();
    let mut ended_below = 0;
    for &target in &choice.shown {
        let name = assembly
            .targets
            .get(target)
            .map_or("?", |t| t.name.as_str());
        let below = run.below_threshold(target, u_trig);
        if below.ends_below(u_trig) {
            ended_below += 1;
        }
        let last = format!(
            "u {:.3} m after the last request{}",
            below.last,
            nearest_demonstrated(assembly, run, target).map_or_else(
                String::new,
                |(other, d)| format!(
                    "; the nearest demonstrated object, {other}, is {d:.2} m away"
                )
            )
        );
        parts.push(match below.first_below {
            Some(k) if below.ends_below(u_trig) => {
                format!("{name} fell below u_trig after request {k} ({last})")
            }
            Some(k) => {
                format!(
                    "{name} fell below u_trig after request {k} but rose above it again ({last})"
                )
            }
            None => format!("{name} never fell below u_trig ({last})"),
        });
    }
    let total = choice.shown.len();
    let verdict = if matches!(choice.source, Fig5Source::Demonstrated { .. }) {
        format!("{ended_below} of {total} ended below u_trig, one of them demonstrated")
    } else if ended_below == total {
        format!("all {total} ended confident without a demonstration of their own, as in the paper")
    } else {
        format!(
            "{ended_below} of {total} ended confident without a demonstration of their own; in the paper all three did"
        )
    };
    format!(
        "With u_trig = {:.0} cm: {}. So {verdict}.",
        u_trig * 100.0,
        parts.join("; ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::{HeldOutRun, RequestStep, Target};

    /// A most-uncertain run requesting `requested` with the targets' u after each.
    fn run(requested: &[usize], u: &[[f64; 4]], all_confident: bool) -> AssemblyRun {
        AssemblyRun {
            policy: ExperimentPolicy::MostUncertain,
            run: 0,
            first: requested[0],
            steps: requested
                .iter()
                .zip(u)
                .map(|(&r, u)| RequestStep {
                    requested: r,
                    uncertainty: u.to_vec(),
                    predictions: Vec::new(),
                })
                .collect(),
            all_confident,
            demonstrations: Vec::new(),
            executions: Vec::new(),
        }
    }

    fn assembly(main: AssemblyRun, held_out: AssemblyRun) -> AssemblyResult {
        AssemblyResult {
            targets: ["plate", "wrench", "screw_left", "screw_right"]
                .iter()
                .zip(0..)
                .map(|(n, k)| Target {
                    name: (*n).into(),
                    position: [0.1 * f64::from(k), 0.0, 0.0],
                })
                .collect(),
            u_trig: 0.09,
            max_requests: 10,
            runs: vec![main],
            held_out: Some(HeldOutRun {
                held_out: vec![2, 3],
                seed: 11,
                run: held_out,
            }),
        }
    }

    fn text(assembly: &AssemblyResult) -> String {
        let choice = Fig5Run::choose(assembly, &[2, 3], None).unwrap();
        let mut md = String::new();
        section(
            &mut md,
            assembly,
            &choice,
            &[PathBuf::from("fig5_screws_uncertainty.png")],
        );
        md
    }

    #[test]
    fn the_held_out_run_is_named_and_each_screws_threshold_crossing_stated() {
        let main = run(
            &[0, 2],
            &[[0.05, 0.2, 0.2, 0.2], [0.05, 0.05, 0.05, 0.05]],
            true,
        );
        let held = run(
            &[1, 0, 1],
            &[
                [0.3, 0.05, 0.2, 0.12],
                [0.05, 0.05, 0.08, 0.10],
                [0.05, 0.05, 0.07, 0.11],
            ],
            true,
        );
        let md = text(&assembly(main, held));
        for needle in [
            "None of the 1 most uncertain runs above left all of screw_left, screw_right unrequested",
            "dedicated run (`held_out` in data.json): most uncertain, teacher seed 11, starting from wrench",
            "among the other 2 objects only",
            "It made 3 requests (wrench → plate → wrench) and ended with every candidate below u_trig = 9 cm.",
            "screw_left fell below u_trig after request 2 (u 0.070 m after the last request; the nearest demonstrated object, wrench, is 0.10 m away)",
            "screw_right never fell below u_trig (u 0.110 m after the last request; the nearest demonstrated object, wrench, is 0.20 m away)",
            "So 1 of 2 ended confident without a demonstration of their own; in the paper all three did.",
            "![Fig. 5: u of screw_left, screw_right over the requests of the dedicated most uncertain run (seed 11)",
        ] {
            assert!(md.contains(needle), "{needle:?} not in {md}");
        }
    }

    #[test]
    fn a_main_run_without_a_screw_is_described_as_the_papers_protocol() {
        let main = run(
            &[0, 1],
            &[[0.05, 0.2, 0.2, 0.2], [0.05, 0.05, 0.1, 0.05]],
            true,
        );
        let held = run(&[0], &[[0.05; 4]], true);
        let mut data = assembly(main, held);
        data.runs[0].steps[0].uncertainty[2] = 0.08;
        let md = text(&data);
        assert!(
            md.contains(
                "Most uncertain run 0 above never requested any of screw_left, screw_right"
            ),
            "{md}"
        );
        assert!(!md.contains("dedicated"), "{md}");
        assert!(
            md.contains("screw_left fell below u_trig after request 1 but rose above it again (u 0.100 m after the last request; the nearest"),
            "{md}"
        );
        assert!(
            md.contains("screw_right fell below u_trig after request 2"),
            "{md}"
        );
    }

    #[test]
    fn without_a_qualifying_run_the_text_says_a_screw_was_demonstrated() {
        let main = run(
            &[0, 3],
            &[[0.05, 0.2, 0.2, 0.2], [0.05, 0.05, 0.05, 0.05]],
            true,
        );
        let mut data = assembly(main, run(&[0], &[[0.05; 4]], true));
        data.held_out = None;
        let md = text(&data);
        assert!(
            md.contains("so Fig. 5 shows most uncertain run 0, in which one was demonstrated (screw_right at request 2), unlike the paper's figure"),
            "{md}"
        );
        assert!(
            md.contains("2 of 2 ended below u_trig, one of them demonstrated"),
            "{md}"
        );
    }
}
