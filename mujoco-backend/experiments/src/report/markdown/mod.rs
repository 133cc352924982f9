//! `report.md`: what was run, a table per experiment with the paper's number beside
//! ours, and a reading of each that is generated from the numbers.

use std::fmt::Write;
use std::path::PathBuf;

use super::data::{
    AssemblyResult, ContextualResult, CoverageResult, CoverageVolumes, Execution, ExperimentPolicy,
    ReportData, SeedOutcome,
};
use super::honesty::{Headline, PART_NAMES, coverage_reading};
use super::{DerivedNumbers, ModelCalibration};
use crate::stats::{self, Interval, mean, median, std_dev};

mod assembly;
mod calibration;
mod conditions;
mod contextual;
mod coverage;
mod e1_gap;
mod fig5;

use assembly::{assembly_section, sensitivity_section};
use calibration::{
    calibration_section, executions_section, headline_section, parts_section, targets_section,
};
use contextual::contextual_section;
use coverage::{coverage_section, seeds_section};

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
const CALIBRATED_COVERAGE: [f64; 2] = [0.682_689_492, 0.954_499_736];
/// How far a coverage may be from calibrated and still read "calibrated" (the
/// issue's target: ±5 percentage points).
const COVERAGE_TOLERANCE: f64 = 0.05;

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
        assembly_section(&mut md, assembly, derived.fig5_run.as_ref(), figures);
        e1_gap::section(&mut md, assembly);
        link_figure(
            &mut md,
            figures,
            "fig2_dmp_end",
            "Fig. 2: the GP mean (Eq. 3) and the DMP trained on it with the goal set exactly (Eq. 6) in most uncertain run 0, near: the not yet demonstrated object of lowest u after one, two or the final number of demonstrations; far: the object of highest u after the first",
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
        conditions::section(&mut md, &data.conditions);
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

/// The 95 % confidence interval of the mean of `values` as "[low, high]"; "–" for
/// fewer than two values.
fn mean_interval(values: &[f64], digits: usize) -> String {
    match stats::mean_interval(values) {
        Some((low, high)) => format!("[{low:.digits$}, {high:.digits$}]"),
        None => "–".into(),
    }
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

fn percent(i: &Interval) -> String {
    format!(
        "{:.0}% [{:.0}, {:.0}]",
        i.estimate * 100.0,
        i.low * 100.0,
        i.high * 100.0
    )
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
    fn run(policy: ExperimentPolicy, index: usize, requests: usize) -> AssemblyRun {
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
                held_out: None,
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
        let same = report(
            (0..3)
                .map(|i| run(ExperimentPolicy::MostUncertain, i, 5))
                .collect(),
        );
        let md = render(&same, &no_derived(), &[], &[]);
        assert!(md.contains("exactly the paper's 5 in every run"), "{md}");
        assert!(
            md.contains("| most uncertain | 3 | 5.0 ± 0.0 (5-5) | [5.0, 5.0] | 3/3 | 0 |"),
            "{md}"
        );

        let mut runs: Vec<_> = (0..3)
            .map(|i| run(ExperimentPolicy::MostUncertain, i, 3))
            .collect();
        runs.extend((0..3).map(|i| run(ExperimentPolicy::UniformRandom, i, 7)));
        let md = render(&report(runs), &no_derived(), &[], &[]);
        assert!(md.contains("fewer than the paper's 5 in every run"), "{md}");
        assert!(md.contains("more by 4.0 than most uncertain"), "{md}");
        assert!(
            md.contains("consistent with the paper's slower decrease"),
            "{md}"
        );
    }

    #[test]
    fn executed_movements_give_each_median_its_interval_over_runs() {
        let execution = |millimetres: f64| Execution {
            target: "a".into(),
            goal: [0.5, 0.0, 0.2],
            executed: Vec::new(),
            intended: Vec::new(),
            final_error_m: millimetres / 1000.0,
            path_deviation_m: 2.0 * millimetres / 1000.0,
            time_error_m: millimetres / 1000.0,
            aligned_error_m: millimetres / 1000.0,
            contacts: Vec::new(),
        };
        let mut runs: Vec<_> = (0..2)
            .map(|i| run(ExperimentPolicy::MostUncertain, i, 3))
            .collect();
        runs[0].executions = vec![execution(1.0), execution(2.0)];
        runs[1].executions = vec![execution(5.0)];
        let md = render(&report(runs), &no_derived(), &[], &[]);
        // Median 2 mm over the three; resampling the two runs gives medians of
        // {1, 2} (1.5), {5} (5) or all three (2).
        assert!(
            md.contains("| E1 assembly | 3 | 2.00 [1.50, 5.00] | 5.00 | 4.0 [3.0, 10.0] |"),
            "{md}"
        );
    }

    #[test]
    fn the_sensitivity_table_gives_each_mean_its_interval() {
        let mut data = report(Vec::new());
        data.sensitivity = vec![crate::report::data::SensitivityRow {
            model: "fitted".into(),
            u_trig: 0.09,
            policy: ExperimentPolicy::MostUncertain,
            requests: vec![5, 6, 6, 7],
            runs_all_confident: 4,
        }];
        let md = render(&data, &no_derived(), &[], &[]);
        assert!(
            md.contains("| fitted | 0.090 | most uncertain | 4 | 6.0 (5-7) | [4.7, 7.3] | 4/4 |"),
            "{md}"
        );
    }

    #[test]
    fn requests_to_confident_objects_are_reported() {
        let mut bad = run(ExperimentPolicy::MostUncertain, 0, 3);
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
        let data = report(
            (0..2)
                .map(|i| run(ExperimentPolicy::MostUncertain, i, 5))
                .collect(),
        );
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
