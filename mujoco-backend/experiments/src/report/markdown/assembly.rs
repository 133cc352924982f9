//! The assembly experiment's section (E1, Sec. 4.1: requests until every object is
//! confident, per policy, beside the paper's) and the sensitivity table.

use super::super::figures::fig5::Fig5Run;
use super::*;

/// Request counts of one policy's runs and how many ended all confident.
struct PolicyCounts {
    requests: Vec<f64>,
    all_confident: usize,
    to_confident: usize,
}

fn policy_counts(assembly: &AssemblyResult, policy: ExperimentPolicy) -> Option<PolicyCounts> {
    let runs: Vec<_> = assembly.runs_of(policy).collect();
    if runs.is_empty() {
        return None;
    }
    Some(PolicyCounts {
        requests: runs.iter().map(|r| r.requests() as f64).collect(),
        all_confident: runs.iter().filter(|r| r.all_confident).count(),
        to_confident: runs
            .iter()
            .map(|r| r.requests_to_confident_targets(assembly.u_trig))
            .sum(),
    })
}

/// Mean over runs and targets of u after `request` demonstrations.
fn mean_uncertainty_after(
    assembly: &AssemblyResult,
    policy: ExperimentPolicy,
    request: usize,
) -> Option<f64> {
    let values: Vec<f64> = assembly
        .runs_of(policy)
        .filter_map(|run| run.uncertainty_after(request))
        .flatten()
        .copied()
        .collect();
    (!values.is_empty()).then(|| mean(&values))
}

pub(super) fn assembly_section(
    md: &mut String,
    assembly: &AssemblyResult,
    fig5_run: Option<&Fig5Run>,
    figures: &[PathBuf],
) {
    let _ = writeln!(md, "## E1 — assembly scenario (Sec. 4.1, Figs. 4-6)\n");
    let _ = writeln!(
        md,
        "{} objects, library empty, first request random (each run starts from a different object), then the \
         policy's request until every object is below u_trig = {:.0} cm (at most {} requests).\n",
        assembly.targets.len(),
        assembly.u_trig * 100.0,
        assembly.max_requests
    );
    let _ = writeln!(
        md,
        "| policy | runs | requests, mean ± std (min-max) | 95% interval of the mean | runs all confident | requests to already-confident objects | paper |\n|---|---|---|---|---|---|---|"
    );
    for policy in ExperimentPolicy::ALL {
        let Some(counts) = policy_counts(assembly, policy) else {
            continue;
        };
        let r = &counts.requests;
        let paper = match policy {
            ExperimentPolicy::MostUncertain => format!("{PAPER_REQUESTS} in every run"),
            ExperimentPolicy::UniformRandom => {
                "much slower decrease; large variance after 5 requests (Fig. 6b)".into()
            }
            ExperimentPolicy::UniformRandomUncertain => {
                "not in the paper (draws only among u ≥ u_trig)".into()
            }
            ExperimentPolicy::ExpectedReduction => "not in the paper".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} ± {:.1} ({}-{}) | {} | {}/{} | {} | {} |",
            policy.label(),
            r.len(),
            mean(r),
            std_dev(r),
            r.iter().copied().fold(f64::MAX, f64::min),
            r.iter().copied().fold(0.0, f64::max),
            mean_interval(r, 1),
            counts.all_confident,
            r.len(),
            counts.to_confident,
            paper
        );
    }
    let _ = writeln!(
        md,
        "\nMean u over all objects and runs after each request (m):\n"
    );
    let horizon = PAPER_REQUESTS.max(
        assembly
            .runs
            .iter()
            .map(|r| r.requests())
            .max()
            .unwrap_or(0)
            .min(8),
    );
    let _ = write!(md, "| policy |");
    for k in 1..=horizon {
        let _ = write!(md, " {k} |");
    }
    let _ = write!(md, "\n|---|");
    for _ in 1..=horizon {
        let _ = write!(md, "---|");
    }
    md.push('\n');
    for policy in ExperimentPolicy::ALL {
        if assembly.runs_of(policy).next().is_none() {
            continue;
        }
        let _ = write!(md, "| {} |", policy.label());
        for k in 1..=horizon {
            match mean_uncertainty_after(assembly, policy, k) {
                Some(u) => {
                    let _ = write!(md, " {u:.3} |");
                }
                None => md.push_str(" – |"),
            }
        }
        md.push('\n');
    }
    md.push('\n');
    let _ = writeln!(md, "**Reading.** {}\n", assembly_reading(assembly));
    let _ = writeln!(
        md,
        "Request order of every run:\n\n| policy | run | first | requests | order |\n|---|---|---|---|---|"
    );
    for run in &assembly.runs {
        let order: Vec<&str> = run
            .steps
            .iter()
            .map(|s| assembly.targets[s.requested].name.as_str())
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {}{} | {} |",
            run.policy.label(),
            run.run,
            assembly.targets[run.first].name,
            run.requests(),
            if run.all_confident {
                ""
            } else {
                " (budget spent)"
            },
            order.join(" → ")
        );
    }
    md.push('\n');
    link_figure(
        md,
        figures,
        "fig4_predictions",
        "Fig. 4: predictions with 1-σ ellipses after 1, 2 and the final number of demonstrations (red: u ≥ u_trig, blue: confident)",
    );
    if let Some(choice) = fig5_run {
        fig5::section(md, assembly, choice, figures);
    }
    for (policy, letter) in ExperimentPolicy::ALL.into_iter().zip(['a', 'b', 'c', 'd']) {
        link_figure(
            md,
            figures,
            &format!("fig6{letter}_{}", policy.slug()),
            &format!(
                "Fig. 6{letter}: per-object uncertainty after each request, {} policy",
                policy.label()
            ),
        );
    }
}

pub(super) fn assembly_reading(assembly: &AssemblyResult) -> String {
    let mut sentences = Vec::new();
    if let Some(counts) = policy_counts(assembly, ExperimentPolicy::MostUncertain) {
        let r = &counts.requests;
        let (lo, hi) = (
            r.iter().copied().fold(f64::MAX, f64::min) as usize,
            r.iter().copied().fold(0.0, f64::max) as usize,
        );
        let exact = r.iter().filter(|&&v| v as usize == PAPER_REQUESTS).count();
        let comparison = if hi < PAPER_REQUESTS {
            "fewer than the paper's 5 in every run".to_owned()
        } else if lo > PAPER_REQUESTS {
            "more than the paper's 5 in every run".to_owned()
        } else if lo == hi {
            "exactly the paper's 5 in every run".to_owned()
        } else {
            format!("the paper's 5 in {exact} of {} runs", r.len())
        };
        sentences.push(format!(
            "With the paper's most-uncertain policy, {}/{} runs reached all-confident, needing {lo}-{hi} requests \
             (mean {:.1}): {comparison}.",
            counts.all_confident,
            r.len(),
            mean(r)
        ));
        if counts.to_confident > 0 {
            sentences.push(format!(
                "{} requests went to objects already below u_trig, which the policy should never do.",
                counts.to_confident
            ));
        }
        if let Some(random) = policy_counts(assembly, ExperimentPolicy::UniformRandom) {
            let difference = mean(&random.requests) - mean(r);
            let verdict = if difference >= 1.0 {
                "consistent with the paper's slower decrease for random requests"
            } else if difference > -1.0 {
                "within one request of each other, unlike the paper, where random requests were clearly slower"
            } else {
                "unlike the paper, where random requests were slower"
            };
            sentences.push(format!(
                "Uniform random requests needed {:.1} requests on average ({} {:.1} than most uncertain; \
                 {}/{} runs all confident within the budget): {verdict}.",
                mean(&random.requests),
                if difference >= 0.0 { "more by" } else { "fewer by" },
                difference.abs(),
                random.all_confident,
                random.requests.len(),
            ));
            if let (Some(mu), Some(ra)) = (
                mean_uncertainty_after(assembly, ExperimentPolicy::MostUncertain, PAPER_REQUESTS),
                mean_uncertainty_after(assembly, ExperimentPolicy::UniformRandom, PAPER_REQUESTS),
            ) {
                sentences.push(format!(
                    "After {PAPER_REQUESTS} requests the mean u was {mu:.3} m (most uncertain) against {ra:.3} m (random)."
                ));
            }
        }
        if let Some(reduction) = policy_counts(assembly, ExperimentPolicy::ExpectedReduction) {
            let difference = mean(&reduction.requests) - mean(r);
            sentences.push(format!(
                "Our greatest-expected-reduction policy needed {:.1} on average ({}).",
                mean(&reduction.requests),
                if difference.abs() < 0.05 {
                    "the same as most uncertain".to_owned()
                } else if difference < 0.0 {
                    format!("{:.1} fewer than most uncertain", -difference)
                } else {
                    format!("{difference:.1} more than most uncertain")
                }
            ));
        }
    }
    sentences.join(" ")
}

pub(super) fn sensitivity_section(md: &mut String, data: &ReportData) {
    let _ = writeln!(
        md,
        "## Beyond the paper: sensitivity of the request counts\n"
    );
    let _ = writeln!(
        md,
        "Assembly experiment, requests until all objects are confident.\n\n| model | u_trig (m) | policy | runs | requests, mean (min-max) | 95% interval of the mean | runs all confident |\n|---|---|---|---|---|---|---|"
    );
    for row in &data.sensitivity {
        let requests: Vec<f64> = row.requests.iter().map(|&r| r as f64).collect();
        let summary = if requests.is_empty() {
            "–".to_owned()
        } else {
            format!(
                "{:.1} ({}-{})",
                mean(&requests),
                row.requests.iter().min().unwrap_or(&0),
                row.requests.iter().max().unwrap_or(&0)
            )
        };
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {} | {summary} | {} | {}/{} |",
            row.model,
            row.u_trig,
            row.policy.label(),
            row.requests.len(),
            mean_interval(&requests, 1),
            row.runs_all_confident,
            row.requests.len()
        );
    }
    md.push('\n');
}
