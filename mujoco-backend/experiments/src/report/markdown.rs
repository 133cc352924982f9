//! `report.md`: what was run, a table per experiment with the paper's number beside
//! ours, and a reading of each that is generated from the numbers.

use std::fmt::Write;
use std::path::PathBuf;

use super::data::{
    AssemblyResult, ContextualResult, CoverageResult, CoverageVolumes, Execution, Policy,
    ReportData, SeedOutcome,
};
use super::honesty::{Headline, Interval, coverage_reading};
use super::{DerivedNumbers, ModelCalibration};

/// The paper's request count for the most-uncertain policy in every run (Sec. 4.1).
const PAPER_REQUESTS: usize = 5;
/// The paper's coverage numbers (Sec. 4.3).
const PAPER_CONFIDENT: usize = 11;
const PAPER_REQUESTED: usize = 7;
const PAPER_VOLUME_INITIAL: f64 = 0.036;
const PAPER_VOLUME_GENERALISED: f64 = 0.303;
const PAPER_VOLUME_ADDED: f64 = 0.197;
/// The target for honest uncertainty: fewer confident trajectories than this
/// fraction may be more than `u_trig` off (issue 5).
const CONFIDENT_BEYOND_TARGET: f64 = 0.05;
/// A Gaussian's probability within ±1σ and ±2σ: the calibrated coverages.
pub(super) const CALIBRATED_COVERAGE: [f64; 2] = [0.682_689_492, 0.954_499_736];
/// How far a coverage may be from calibrated and still read "calibrated" (the
/// issue's target: ±5 percentage points).
pub(super) const COVERAGE_TOLERANCE: f64 = 0.05;

/// Renders the report; `figures` and `data_files` are paths relative to the folder.
pub fn render(
    data: &ReportData,
    derived: &DerivedNumbers,
    figures: &[PathBuf],
    data_files: &[PathBuf],
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# gpdmp report\n");
    let _ = writeln!(
        md,
        "Reproduction of Maeda et al., *Active Incremental Learning of Robot Movement Primitives* (CoRL 2017), \
         Sec. 4, in closed loop: `GpDmp.fmu` drives a simulated 7-DoF arm in MuJoCo through FMI 2.0 and a \
         simulated teacher answers its requests.\n"
    );
    let _ = writeln!(md, "## What was run\n");
    let _ = writeln!(md, "- command: `{}`", data.command);
    let _ = writeln!(
        md,
        "- seed: {} (rerun with the same seed to get the same numbers)",
        data.seed
    );
    let _ = writeln!(md, "- u_trig: {:.3} m", data.u_trig);
    let _ = writeln!(md, "- wall-clock time: {:.1} s\n", data.elapsed_s);
    if !data.settings.is_empty() {
        let _ = writeln!(md, "| setting | value |\n|---|---|");
        for setting in &data.settings {
            let _ = writeln!(md, "| {} | {} |", setting.name, setting.value);
        }
        md.push('\n');
    }
    if let Some(assembly) = &data.assembly {
        assembly_section(&mut md, assembly, derived.fig5_run, figures);
        super::e1_gap::section(&mut md, assembly);
        link_figure(
            &mut md,
            figures,
            "fig2_dmp_end",
            "Fig. 2: the GP mean (Eq. 3) and the DMP trained on it with the goal set exactly (Eq. 6), for the nearest and the farthest object after the first demonstration of most uncertain run 0",
        );
    }
    if let Some(contextual) = &data.contextual {
        contextual_section(&mut md, contextual, figures);
    }
    if let (Some(coverage), Some(volumes)) = (&data.coverage, derived.coverage_volumes) {
        coverage_section(&mut md, coverage, volumes, figures);
    }
    if !data.seed_outcomes.is_empty() {
        seeds_section(&mut md, data);
    }
    if !derived.headlines.is_empty() {
        headline_section(&mut md, &derived.headlines, data.u_trig);
    }
    if !derived.calibration.is_empty() {
        calibration_section(&mut md, &derived.calibration, data.u_trig, figures);
    }
    executions_section(&mut md, data);
    if !data.sensitivity.is_empty() {
        sensitivity_section(&mut md, data);
    }
    if !data.conditions.is_empty() {
        super::conditions::section(&mut md, &data.conditions);
    }
    if !data.renders.is_empty() {
        let _ = writeln!(md, "## MuJoCo renders\n");
        for render in &data.renders {
            let _ = writeln!(md, "![{}]({})\n", render.caption, render.file.display());
        }
    }
    let _ = writeln!(md, "## Files\n");
    let _ = writeln!(md, "Raw data (any figure can be redrawn from these):\n");
    for file in data_files {
        let _ = writeln!(md, "- [{0}]({0})", file.display());
    }
    let _ = writeln!(md, "\nFigures (each also as SVG):\n");
    for file in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let _ = writeln!(md, "- [{0}]({0})", file.display());
    }
    md
}

fn link_figure(md: &mut String, figures: &[PathBuf], stem: &str, caption: &str) {
    let png = format!("{stem}.png");
    if figures.iter().any(|f| f.as_os_str() == png.as_str()) {
        let _ = writeln!(
            md,
            "![{caption}]({png})\n\n*{caption}* ([SVG]({stem}.svg))\n"
        );
    }
}

pub(super) fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

pub(super) fn std_dev(values: &[f64]) -> f64 {
    let m = mean(values);
    (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// The 95 % confidence interval of the mean of `values` (Student-t with n − 1
/// degrees of freedom), as "[low, high]"; "–" for fewer than two values.
pub(super) fn mean_interval(values: &[f64], digits: usize) -> String {
    let n = values.len();
    if n < 2 {
        return "–".into();
    }
    let m = mean(values);
    let s = (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let half = gpdmp_core::gp::student_t_central_quantile(0.95, n - 1) * s / (n as f64).sqrt();
    format!("[{:.d$}, {:.d$}]", m - half, m + half, d = digits)
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

/// Request counts of one policy's runs and how many ended all confident.
struct PolicyCounts {
    requests: Vec<f64>,
    all_confident: usize,
    to_confident: usize,
}

fn policy_counts(assembly: &AssemblyResult, policy: Policy) -> Option<PolicyCounts> {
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
    policy: Policy,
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

fn assembly_section(
    md: &mut String,
    assembly: &AssemblyResult,
    fig5_run: Option<(Policy, usize, bool)>,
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
    for policy in Policy::ALL {
        let Some(counts) = policy_counts(assembly, policy) else {
            continue;
        };
        let r = &counts.requests;
        let paper = match policy {
            Policy::MostUncertain => format!("{PAPER_REQUESTS} in every run"),
            Policy::UniformRandom => {
                "much slower decrease; large variance after 5 requests (Fig. 6b)".into()
            }
            Policy::UniformRandomUncertain => {
                "not in the paper (draws only among u ≥ u_trig)".into()
            }
            Policy::ExpectedReduction => "not in the paper".into(),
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
    for policy in Policy::ALL {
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
    let fig5 = match fig5_run {
        Some((policy, run, true)) => format!(
            "Fig. 5: the screws' uncertainty over the requests, {} run {run}, in which no screw was demonstrated",
            policy.label()
        ),
        Some((policy, run, false)) => format!(
            "Fig. 5: the screws' uncertainty over the requests, {} run {run} (every run demonstrated a screw)",
            policy.label()
        ),
        None => "Fig. 5: the screws' uncertainty over the requests".to_owned(),
    };
    link_figure(md, figures, "fig5_screws_uncertainty", &fig5);
    for (policy, letter) in Policy::ALL.into_iter().zip(['a', 'b', 'c', 'd']) {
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

fn assembly_reading(assembly: &AssemblyResult) -> String {
    let mut sentences = Vec::new();
    if let Some(counts) = policy_counts(assembly, Policy::MostUncertain) {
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
        if let Some(random) = policy_counts(assembly, Policy::UniformRandom) {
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
                mean_uncertainty_after(assembly, Policy::MostUncertain, PAPER_REQUESTS),
                mean_uncertainty_after(assembly, Policy::UniformRandom, PAPER_REQUESTS),
            ) {
                sentences.push(format!(
                    "After {PAPER_REQUESTS} requests the mean u was {mu:.3} m (most uncertain) against {ra:.3} m (random)."
                ));
            }
        }
        if let Some(reduction) = policy_counts(assembly, Policy::ExpectedReduction) {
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

fn contextual_section(md: &mut String, c: &ContextualResult, figures: &[PathBuf]) {
    let _ = writeln!(md, "## E2 — contextual primitives (Sec. 4.2, Fig. 7)\n");
    let _ = writeln!(
        md,
        "{} demonstrations ({}), generalisation to {} test blocks.\n",
        c.demonstrations.len(),
        c.training
            .iter()
            .map(|t| t.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        c.tests.len()
    );
    let _ = writeln!(
        md,
        "| test block | u (m) | decision | paper |\n|---|---|---|---|"
    );
    for (index, (target, prediction)) in c.tests.iter().zip(&c.predictions).enumerate() {
        let paper = if c.far_test == Some(index) {
            "far from the data: uncertain"
        } else {
            "confident"
        };
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {} |",
            target.name,
            prediction.uncertainty,
            if prediction.uncertainty < c.u_trig {
                "confident"
            } else {
                "uncertain"
            },
            paper
        );
    }
    let uncertain: Vec<&str> = c
        .tests
        .iter()
        .zip(&c.predictions)
        .filter(|(_, p)| p.uncertainty >= c.u_trig)
        .map(|(t, _)| t.name.as_str())
        .collect();
    let mut reading = format!(
        "{} of {} test blocks came out uncertain{}.",
        uncertain.len(),
        c.tests.len(),
        if uncertain.is_empty() {
            String::new()
        } else {
            format!(" ({})", uncertain.join(", "))
        }
    );
    if let Some(far) = c
        .far_test
        .and_then(|i| c.tests.get(i).zip(c.predictions.get(i)))
    {
        let flagged = far.1.uncertainty >= c.u_trig;
        let others = uncertain.len() - usize::from(flagged);
        let _ = write!(
            reading,
            " The block placed far from the training data ({}) was {}.",
            far.0.name,
            if flagged {
                "flagged as uncertain, as in the paper"
            } else {
                "not flagged, unlike the paper"
            }
        );
        if others > 0 {
            let _ = write!(
                reading,
                " {others} other test block{} also came out uncertain, where the paper flagged only the far one.",
                if others == 1 { "" } else { "s" }
            );
        }
    }
    if !c.executions.is_empty() {
        let touching = c
            .executions
            .iter()
            .filter(|e| !e.contacts.is_empty())
            .count();
        let _ = write!(
            reading,
            " Of {} executed movement(s), {touching} touched an obstacle.",
            c.executions.len()
        );
    }
    let _ = writeln!(md, "\n**Reading.** {reading}\n");
    link_figure(
        md,
        figures,
        "fig7_contextual",
        "Fig. 7: demonstrations, generalisations (blue confident, red uncertain) and executed paths around the table and pole",
    );
}

fn coverage_section(
    md: &mut String,
    c: &CoverageResult,
    v: super::data::CoverageVolumes,
    figures: &[PathBuf],
) {
    let confident = c.generalised().count();
    let requested = c.added().count();
    let _ = writeln!(md, "## E3 — coverage on demand (Sec. 4.3, Fig. 8)\n");
    let _ = writeln!(
        md,
        "{} initial demonstrations, {} new goals; each is executed if u < u_trig, otherwise a demonstration is requested.\n",
        c.initial.len(),
        c.goals.len()
    );
    let ratio = |a: f64, b: f64| {
        if b > 0.0 {
            format!("{:.1}x", a / b)
        } else {
            "–".into()
        }
    };
    let _ = writeln!(
        md,
        "| quantity | paper | ours |\n|---|---|---|\n\
         | goals executed with confidence | {PAPER_CONFIDENT} | {confident} |\n\
         | demonstrations requested | {PAPER_REQUESTED} | {requested} |\n\
         | hull volume, initial (m³) | {PAPER_VOLUME_INITIAL:.3} | {:.3} |\n\
         | hull volume, generalised (m³) | {PAPER_VOLUME_GENERALISED:.3} | {:.3} |\n\
         | hull volume, added (m³) | {PAPER_VOLUME_ADDED:.3} | {:.3} |\n\
         | generalised / initial | {} | {} |\n",
        v.initial_m3,
        v.generalised_m3,
        v.added_m3,
        ratio(PAPER_VOLUME_GENERALISED, PAPER_VOLUME_INITIAL),
        ratio(v.generalised_m3, v.initial_m3)
    );
    let growth = if v.initial_m3 > 0.0 {
        format!(
            "the confident generalisations cover {:.1} times the initial demonstrations' hull (paper: {:.1} times)",
            v.generalised_m3 / v.initial_m3,
            PAPER_VOLUME_GENERALISED / PAPER_VOLUME_INITIAL
        )
    } else {
        "the initial demonstrations span no volume, so no growth factor can be given".to_owned()
    };
    let _ = writeln!(
        md,
        "**Reading.** {confident} of {} goals were executed with confidence and {requested} needed a demonstration \
         (paper: {PAPER_CONFIDENT} and {PAPER_REQUESTED}); {growth}.\n",
        c.goals.len()
    );
    link_figure(
        md,
        figures,
        "fig8_coverage",
        "Fig. 8: initial, generalised and added trajectories with their convex-hull volumes",
    );
}

/// E2 and E3 at every seed, beside the paper's numbers.
fn seeds_section(md: &mut String, data: &ReportData) {
    let of = |experiment: &str| -> Vec<&SeedOutcome> {
        data.seed_outcomes
            .iter()
            .filter(|o| o.experiment == experiment)
            .collect()
    };
    let row = |md: &mut String, name: &str, paper: &str, values: &[f64], digits: usize| {
        let _ = writeln!(
            md,
            "| {name} | {paper} | {:.d$} | {} | {:.d$}-{:.d$} |",
            mean(values),
            mean_interval(values, digits),
            values.iter().copied().fold(f64::MAX, f64::min),
            values.iter().copied().fold(f64::MIN, f64::max),
            d = digits
        );
    };
    let _ = writeln!(
        md,
        "## E2 and E3 over seeds
"
    );
    let _ = writeln!(
        md,
        "The sections above draw the report's own seed; here every seed (teacher's variability, E3's goals).\n"
    );
    let _ = writeln!(
        md,
        "| quantity | paper | mean | 95% interval of the mean | range |\n|---|---|---|---|---|"
    );
    let e2 = of("E2");
    if !e2.is_empty() {
        let flagged: Vec<f64> = e2.iter().map(|o| o.requested as f64).collect();
        row(
            md,
            "E2: test blocks flagged uncertain",
            "1 (the far one)",
            &flagged,
            1,
        );
        let far = data
            .contextual
            .as_ref()
            .and_then(|c| c.far_test.map(|i| c.tests[i].name.clone()));
        if let Some(far) = far {
            let only_far: Vec<f64> = e2
                .iter()
                .map(|o| f64::from(u8::from(o.flagged == [far.clone()])))
                .collect();
            row(
                md,
                "E2: share of seeds flagging only the far block",
                "1",
                &only_far,
                2,
            );
        }
    }
    let e3 = of("E3");
    if !e3.is_empty() {
        let executed: Vec<f64> = e3.iter().map(|o| o.executed as f64).collect();
        let requested: Vec<f64> = e3.iter().map(|o| o.requested as f64).collect();
        row(
            md,
            "E3: goals executed with confidence",
            &PAPER_CONFIDENT.to_string(),
            &executed,
            1,
        );
        row(
            md,
            "E3: demonstrations requested",
            &PAPER_REQUESTED.to_string(),
            &requested,
            1,
        );
        let volumes: Vec<CoverageVolumes> = e3.iter().filter_map(|o| o.volumes).collect();
        let initial: Vec<f64> = volumes.iter().map(|v| v.initial_m3).collect();
        let generalised: Vec<f64> = volumes.iter().map(|v| v.generalised_m3).collect();
        let ratio: Vec<f64> = volumes
            .iter()
            .filter(|v| v.initial_m3 > 0.0)
            .map(|v| v.generalised_m3 / v.initial_m3)
            .collect();
        row(
            md,
            "E3: hull volume, initial (m³)",
            &format!("{PAPER_VOLUME_INITIAL:.3}"),
            &initial,
            3,
        );
        row(
            md,
            "E3: hull volume, generalised (m³)",
            &format!("{PAPER_VOLUME_GENERALISED:.3}"),
            &generalised,
            3,
        );
        row(
            md,
            "E3: generalised / initial hull",
            &format!("{:.1}", PAPER_VOLUME_GENERALISED / PAPER_VOLUME_INITIAL),
            &ratio,
            1,
        );
    }
    md.push('\n');
}

fn interval(i: &Interval, digits: usize) -> String {
    format!(
        "{:.d$} [{:.d$}, {:.d$}]",
        i.estimate,
        i.low,
        i.high,
        d = digits
    )
}

pub(super) fn percent(i: &Interval) -> String {
    format!(
        "{:.0}% [{:.0}, {:.0}]",
        i.estimate * 100.0,
        i.low * 100.0,
        i.high * 100.0
    )
}

fn headline_section(md: &mut String, headlines: &[Headline], u_trig: f64) {
    let _ = writeln!(
        md,
        "## Is the uncertainty honest? The headline
"
    );
    let _ = writeln!(
        md,
        "Only predictions the robot would act on count: **confident** (u < u_trig) predictions of targets \
         **never demonstrated** in that run, **one per (seed, run, target)** — the last confident one, made with \
         the most demonstrations. True error: against the teacher's noise-free intended path, raw at equal \
         normalised time (both trimmed of idle head and tail as the FMU trims recordings) and time-aligned at \
         equal arc length. Coverage: the share of (step, axis) errors inside the central intervals of the \
         predictive distribution actually used (Student-t for marginalised amplitudes) that hold a Gaussian's \
         1σ and 2σ probability; calibrated is {:.1}% and {:.1}%. Brackets: 95% percentile-bootstrap intervals \
         over seeds. Readings: within ±{:.0} points of calibrated reads *calibrated*, below *overconfident*, \
         above *underconfident*.\n",
        CALIBRATED_COVERAGE[0] * 100.0,
        CALIBRATED_COVERAGE[1] * 100.0,
        COVERAGE_TOLERANCE * 100.0
    );
    let _ = writeln!(
        md,
        "| experiment | model | seeds | trajectories (confident predictions) | coverage 1σ | coverage 2σ | error / u, median | error / u, 90th pct | time-aligned error / u, median | > u_trig off | largest error (its u) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for h in headlines {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {:.1} cm ({:.1} cm) |",
            h.experiment,
            h.model,
            h.seeds,
            h.trajectories,
            h.confident_predictions,
            percent(&h.coverage_1sigma),
            percent(&h.coverage_2sigma),
            interval(&h.ratio_median, 2),
            interval(&h.ratio_p90, 2),
            interval(&h.aligned_ratio_median, 2),
            h.beyond_threshold,
            h.largest_error * 100.0,
            h.largest_error_u * 100.0
        );
    }
    let readings: Vec<String> = headlines
        .iter()
        .map(|h| {
            let at = |i: &Interval, k: usize| {
                coverage_reading(i.estimate, CALIBRATED_COVERAGE[k], COVERAGE_TOLERANCE)
            };
            let threshold = if h.beyond_threshold == 0 {
                format!(
                    "none of its {} trajectories is more than u_trig = {:.0} cm off",
                    h.trajectories,
                    u_trig * 100.0
                )
            } else {
                format!(
                    "{} of its {} trajectories {} more than u_trig = {:.0} cm off",
                    h.beyond_threshold,
                    h.trajectories,
                    if h.beyond_threshold == 1 { "is" } else { "are" },
                    u_trig * 100.0
                )
            };
            format!(
                "{} (*{}*) is {} at 1σ ({:.0}%) and {} at 2σ ({:.0}%); {threshold}.",
                h.experiment,
                h.model,
                at(&h.coverage_1sigma, 0),
                h.coverage_1sigma.estimate * 100.0,
                at(&h.coverage_2sigma, 1),
                h.coverage_2sigma.estimate * 100.0
            )
        })
        .collect();
    let _ = writeln!(md, "\n**Reading.** {}\n", readings.join(" "));
}

fn calibration_section(
    md: &mut String,
    models: &[ModelCalibration],
    u_trig: f64,
    figures: &[PathBuf],
) {
    let _ = writeln!(
        md,
        "## All predictions of never-demonstrated targets, pooled\n"
    );
    let _ = writeln!(
        md,
        "Every generalised trajectory's u (Eq. 5) against its true error: per step the summed absolute error of \
         the three axes against the teacher's noise-free intended path, averaged over the steps. For a calibrated \
         Gaussian prediction error / u ≈ 0.80. Target: fewer than {:.0}% of confident trajectories more than \
         u_trig = {:.0} cm off.\n",
        CONFIDENT_BEYOND_TARGET * 100.0,
        u_trig * 100.0
    );
    let _ = writeln!(
        md,
        "| model | trajectories | confident | confident but > u_trig off | error / u, median | error / u, 90th pct |\n|---|---|---|---|---|---|"
    );
    for m in models {
        let s = &m.summary;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} ({}) | {:.2} | {:.2} |",
            m.model,
            s.count,
            s.confident,
            s.confident_beyond_threshold,
            s.confident_beyond_fraction
                .map_or("–".into(), |f| format!("{:.1}%", f * 100.0)),
            s.ratio_median,
            s.ratio_p90
        );
    }
    let readings: Vec<String> = models
        .iter()
        .map(|m| {
            let s = &m.summary;
            let honesty = if s.ratio_median > 1.0 {
                format!(
                    "overconfident (true errors {:.1} times u at the median)",
                    s.ratio_median
                )
            } else if s.ratio_median < 0.5 {
                format!(
                    "underconfident (true errors {:.2} of u at the median)",
                    s.ratio_median
                )
            } else {
                format!(
                    "roughly calibrated (median error / u {:.2})",
                    s.ratio_median
                )
            };
            let target = match s.confident_beyond_fraction {
                Some(f) if f < CONFIDENT_BEYOND_TARGET => "meets the 5% target".to_owned(),
                Some(f) => format!("misses the 5% target ({:.1}%)", f * 100.0),
                None => "has no confident trajectory to judge".to_owned(),
            };
            format!("Model *{}* is {honesty} and {target}.", m.model)
        })
        .collect();
    let _ = writeln!(md, "\n**Reading.** {}\n", readings.join(" "));
    for m in models {
        let _ = writeln!(
            md,
            "Calibration table, model *{}*:\n\n| u bin (m) | n | mean u | mean error | max error | share > u_trig |\n|---|---|---|---|---|---|",
            m.model
        );
        for b in &m.summary.bins {
            let _ = writeln!(
                md,
                "| {:.3}-{:.3} | {} | {:.3} | {:.3} | {:.3} | {:.0}% |",
                b.u_low,
                b.u_high,
                b.count,
                b.mean_uncertainty,
                b.mean_error,
                b.max_error,
                b.fraction_beyond_threshold * 100.0
            );
        }
        md.push('\n');
    }
    link_figure(
        md,
        figures,
        "calibration",
        "Calibration: true error against u, with the diagonal and the u_trig lines",
    );
}

fn executions_section(md: &mut String, data: &ReportData) {
    let mut groups: Vec<(&str, Vec<&Execution>)> = Vec::new();
    if let Some(a) = &data.assembly {
        groups.push((
            "E1 assembly",
            a.runs.iter().flat_map(|r| &r.executions).collect(),
        ));
    }
    if let Some(c) = &data.contextual {
        groups.push(("E2 contextual", c.executions.iter().collect()));
    }
    if let Some(c) = &data.coverage {
        groups.push(("E3 coverage", c.executions.iter().collect()));
    }
    groups.retain(|(_, e)| !e.is_empty());
    if groups.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## Beyond the paper: does the executed movement succeed?\n"
    );
    let _ = writeln!(
        md,
        "Every movement the FMU executed in MuJoCo: final hand error against the goal, largest distance from the \
         teacher's intended path, the mean summed axis error against it raw (equal normalised time, both trimmed \
         of idle head and tail as the FMU trims recordings) and time-aligned (equal arc length), contacts between \
         arm and obstacles.\n"
    );
    let _ = writeln!(
        md,
        "| experiment | executions | final error, median (mm) | final error, max (mm) | path deviation, median (mm) | error raw, median (mm) | error time-aligned, median (mm) | with contacts | max contact force (N) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (name, executions) in &groups {
        let errors: Vec<f64> = executions
            .iter()
            .map(|e| e.final_error_m * 1000.0)
            .collect();
        let deviations: Vec<f64> = executions
            .iter()
            .map(|e| e.path_deviation_m * 1000.0)
            .collect();
        let raw: Vec<f64> = executions.iter().map(|e| e.time_error_m * 1000.0).collect();
        let aligned: Vec<f64> = executions
            .iter()
            .map(|e| e.aligned_error_m * 1000.0)
            .collect();
        let touching = executions.iter().filter(|e| !e.contacts.is_empty()).count();
        let force = executions
            .iter()
            .flat_map(|e| &e.contacts)
            .map(|c| c.normal_force_n)
            .fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "| {name} | {} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {touching} | {force:.1} |",
            executions.len(),
            median(&errors),
            errors.iter().copied().fold(0.0, f64::max),
            median(&deviations),
            median(&raw),
            median(&aligned)
        );
    }
    md.push('\n');
}

fn sensitivity_section(md: &mut String, data: &ReportData) {
    let _ = writeln!(
        md,
        "## Beyond the paper: sensitivity of the request counts\n"
    );
    let _ = writeln!(
        md,
        "Assembly experiment, requests until all objects are confident.\n\n| model | u_trig (m) | policy | runs | requests, mean (min-max) | runs all confident |\n|---|---|---|---|---|---|"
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
            "| {} | {:.3} | {} | {} | {summary} | {}/{} |",
            row.model,
            row.u_trig,
            row.policy.label(),
            row.requests.len(),
            row.runs_all_confident,
            row.requests.len()
        );
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::{AssemblyRun, Prediction, RequestStep, Target};

    fn target(name: &str) -> Target {
        Target {
            name: name.into(),
            position: [0.5, 0.0, 0.2],
        }
    }

    /// A run whose u falls below u_trig for every target after `requests` steps.
    fn run(policy: Policy, index: usize, requests: usize) -> AssemblyRun {
        let steps = (1..=requests)
            .map(|k| RequestStep {
                requested: (index + k) % 3,
                uncertainty: vec![if k == requests { 0.05 } else { 0.2 }; 3],
                predictions: Vec::new(),
            })
            .collect();
        AssemblyRun {
            policy,
            run: index,
            first: index % 3,
            steps,
            all_confident: true,
            demonstrations: Vec::new(),
            executions: Vec::new(),
        }
    }

    fn report(runs: Vec<AssemblyRun>) -> ReportData {
        ReportData {
            command: "gpdmp report".into(),
            seed: 3,
            u_trig: 0.09,
            settings: Vec::new(),
            elapsed_s: 0.0,
            assembly: Some(AssemblyResult {
                targets: vec![target("a"), target("b"), target("c")],
                u_trig: 0.09,
                max_requests: 12,
                runs,
            }),
            contextual: None,
            coverage: None,
            calibration: Vec::new(),
            seed_outcomes: Vec::new(),
            sensitivity: Vec::new(),
            renders: Vec::new(),
            conditions: Vec::new(),
        }
    }

    fn no_derived() -> DerivedNumbers {
        DerivedNumbers {
            coverage_volumes: None,
            fig5_run: None,
            headlines: Vec::new(),
            calibration: Vec::new(),
        }
    }

    #[test]
    fn reading_compares_request_counts_with_the_paper() {
        let same = report((0..3).map(|i| run(Policy::MostUncertain, i, 5)).collect());
        let md = render(&same, &no_derived(), &[], &[]);
        assert!(md.contains("exactly the paper's 5 in every run"), "{md}");
        assert!(
            md.contains("| most uncertain | 3 | 5.0 ± 0.0 (5-5) | [5.0, 5.0] | 3/3 | 0 |"),
            "{md}"
        );

        let mut runs: Vec<_> = (0..3).map(|i| run(Policy::MostUncertain, i, 3)).collect();
        runs.extend((0..3).map(|i| run(Policy::UniformRandom, i, 7)));
        let md = render(&report(runs), &no_derived(), &[], &[]);
        assert!(md.contains("fewer than the paper's 5 in every run"), "{md}");
        assert!(md.contains("more by 4.0 than most uncertain"), "{md}");
        assert!(
            md.contains("consistent with the paper's slower decrease"),
            "{md}"
        );
    }

    #[test]
    fn requests_to_confident_objects_are_reported() {
        let mut bad = run(Policy::MostUncertain, 0, 3);
        let next = bad.steps[2].requested;
        bad.steps[1].uncertainty[next] = 0.01;
        let md = render(&report(vec![bad]), &no_derived(), &[], &[]);
        assert!(
            md.contains("1 requests went to objects already below u_trig"),
            "{md}"
        );
    }

    #[test]
    fn the_mean_interval_is_the_student_t_one() {
        let values: Vec<f64> = (1..=10).map(f64::from).collect();
        // mean 5.5, s = 3.028, t(0.975, 9) = 2.262: ±2.17.
        assert_eq!(mean_interval(&values, 1), "[3.3, 7.7]");
        assert_eq!(mean_interval(&values[..1], 1), "–");
    }

    #[test]
    fn contextual_reading_says_whether_the_far_block_was_flagged() {
        let prediction = |u: f64| Prediction {
            mean: vec![[0.0; 3]; 2],
            std: vec![[u / 3.0; 3]; 2],
            uncertainty: u,
            interval_half_widths: [1.0, 2.0],
        };
        let mut data = report(Vec::new());
        data.assembly = None;
        data.contextual = Some(ContextualResult {
            u_trig: 0.09,
            obstacles: Vec::new(),
            training: vec![target("t1")],
            demonstrations: Vec::new(),
            tests: vec![target("near"), target("far")],
            predictions: vec![prediction(0.03), prediction(0.05)],
            far_test: Some(1),
            executions: Vec::new(),
        });
        let md = render(&data, &no_derived(), &[], &[]);
        assert!(
            md.contains("(far) was not flagged, unlike the paper"),
            "{md}"
        );
        assert!(md.contains("| far | 0.050 | confident | far from the data: uncertain |"));
        if let Some(c) = data.contextual.as_mut() {
            c.predictions[1] = prediction(0.3);
        }
        let md = render(&data, &no_derived(), &[], &[]);
        assert!(
            md.contains("(far) was flagged as uncertain, as in the paper."),
            "{md}"
        );
        assert!(!md.contains("other test block"), "{md}");
    }

    #[test]
    fn figures_are_linked_only_when_written() {
        let data = report((0..2).map(|i| run(Policy::MostUncertain, i, 5)).collect());
        let md = render(
            &data,
            &no_derived(),
            &[PathBuf::from("fig5_screws_uncertainty.png")],
            &[PathBuf::from("data.json")],
        );
        assert!(md.contains("](fig5_screws_uncertainty.png)"));
        assert!(!md.contains("fig4_predictions.png"));
        assert!(md.contains("- [data.json](data.json)"));
    }
}
