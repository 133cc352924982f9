//! The report's section on the evaluation under other conditions: the whole task
//! scaled (s = 0.3, 0.5 next to the main run's 1.0) and the second teacher style.
//! Every number comes from the same statistics as the headline ([`super::honesty`]),
//! against both truths, with u_trig scaled as the task is, and every reading (against
//! the noise-free recording, as the headline's) from the targets:
//! coverage within ±5 points of 68.3 % / 95.4 %, no confident trajectory more than
//! u_trig off, E1 most uncertain at most [`E1_REQUEST_TARGET`] requests on average.

use super::super::data::{CalibrationPair, ConditionResult};
use super::super::honesty::headlines;
use super::*;

/// The most E1 requests (mean over runs, most-uncertain policy) the target allows.
pub const E1_REQUEST_TARGET: f64 = 6.0;

/// Writes the section for `conditions` into `md`.
pub fn section(md: &mut String, conditions: &[ConditionResult]) {
    let _ = writeln!(
        md,
        "## Beyond the paper: another task size, another teacher\n\n\
         The evaluation repeated with the whole task — scene objects, goals and the teacher's \
         paths — scaled about the hand's start by s (the arm unchanged; u_trig = {:.2} m · s, \
         since the learner's priors follow the demonstrations' reach and u_trig is the user's \
         metric tolerance), and with a second teacher style used only here (more clearance, a \
         4 cm lift over the route, a shorter final approach, a wider bow and more varied \
         durations). Nothing of the learner was chosen on these runs. E1 is the most-uncertain \
         policy; the statistics are the headline's (confident, never demonstrated, one per \
         (seed, run, target), 95% bootstrap intervals), against the noise-free recording \
         (read against the targets) and, beside it, against the intended path, with the gap \
         between the two. Targets: coverage {:.0}% ± {:.0} and \
         {:.0}% ± {:.0} at 1σ/2σ, no confident trajectory more than u_trig off, E1 at most {} \
         requests on average.\n",
        conditions.first().map_or(0.0, |c| c.u_trig / c.scale),
        CALIBRATED_COVERAGE[0] * 100.0,
        COVERAGE_TOLERANCE * 100.0,
        CALIBRATED_COVERAGE[1] * 100.0,
        COVERAGE_TOLERANCE * 100.0,
        E1_REQUEST_TARGET
    );
    let _ = writeln!(
        md,
        "| condition | scale | teacher | u_trig (m) | E1 requests, mean ± std | 95% interval | runs all confident |\n|---|---|---|---|---|---|---|"
    );
    for c in conditions {
        let requests: Vec<f64> = c.e1_requests.iter().map(|&r| r as f64).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3} | {:.1} ± {:.1} | {} | {}/{} |",
            c.label,
            c.scale,
            c.teacher_style,
            c.u_trig,
            mean(&requests),
            std_dev(&requests),
            mean_interval(&requests, 1),
            c.e1_all_confident,
            c.e1_requests.len()
        );
    }
    let _ = writeln!(
        md,
        "\n| condition | experiment | seeds | trajectories | coverage 1σ | coverage 2σ | > u_trig off | largest error / u_trig | intended path: coverage 1σ / 2σ | > u_trig off | largest error / u_trig | recording gap, mean / largest (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut misses = Vec::new();
    let mut parts = Vec::new();
    for c in conditions {
        let requests: Vec<f64> = c.e1_requests.iter().map(|&r| r as f64).collect();
        if !requests.is_empty() && mean(&requests) > E1_REQUEST_TARGET {
            misses.push(format!(
                "{}: E1 needs {:.1} requests on average (target ≤ {})",
                c.label,
                mean(&requests),
                E1_REQUEST_TARGET
            ));
        }
        for h in headlines(&c.calibration, c.u_trig) {
            let (r, i) = (&h.recorded, &h.intended);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.0}% / {:.0}% | {} | {:.2} | {:.1} / {:.1} |",
                c.label,
                h.experiment,
                h.seeds,
                h.trajectories,
                percent(&r.coverage_1sigma),
                percent(&r.coverage_2sigma),
                r.beyond_threshold,
                r.largest_error / c.u_trig,
                i.coverage_1sigma.estimate * 100.0,
                i.coverage_2sigma.estimate * 100.0,
                i.beyond_threshold,
                i.largest_error / c.u_trig,
                h.recording_gap_mean * 1000.0,
                h.recording_gap_max * 1000.0
            );
            for (k, coverage) in [r.coverage_1sigma, r.coverage_2sigma].iter().enumerate() {
                let reading = coverage_reading(
                    coverage.estimate,
                    CALIBRATED_COVERAGE[k],
                    COVERAGE_TOLERANCE,
                );
                if reading != "calibrated" {
                    misses.push(format!(
                        "{} {}: {} at {}σ ({:.0}%)",
                        c.label,
                        h.experiment,
                        reading,
                        k + 1,
                        coverage.estimate * 100.0
                    ));
                }
            }
            if r.beyond_threshold > 0 {
                misses.push(format!(
                    "{} {}: {} confident trajectories more than u_trig off",
                    c.label, h.experiment, r.beyond_threshold
                ));
            }
            parts.push((format!("{} {}", c.label, h.experiment), h));
        }
        for experiment in ["E1", "E2", "E3"] {
            if !has_confident(&c.calibration, experiment) {
                misses.push(format!(
                    "{} {experiment}: no confident prediction to judge",
                    c.label
                ));
            }
        }
    }
    for c in conditions {
        if let Some(first) = c.not_run.first() {
            misses.push(format!(
                "{}: {} run(s) not done, e.g. {first}",
                c.label,
                c.not_run.len()
            ));
        }
    }
    if misses.is_empty() {
        let _ = writeln!(
            md,
            "\n**Reading.** Every target holds under every condition.\n"
        );
    } else {
        let _ = writeln!(
            md,
            "\n**Reading.** Targets missed: {}. Everything else holds.\n",
            misses.join("; ")
        );
    }
    let columns: Vec<(String, &Headline)> =
        parts.iter().map(|(label, h)| (label.clone(), h)).collect();
    parts_section(md, &columns);
    targets_section(md, &columns);
}

fn has_confident(pairs: &[CalibrationPair], experiment: &str) -> bool {
    pairs
        .iter()
        .any(|p| p.experiment == experiment && p.confident)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(experiment: &str, seed: u64, within: [usize; 2], error: f64) -> CalibrationPair {
        CalibrationPair {
            experiment: experiment.into(),
            model: "m".into(),
            seed,
            run: 0,
            target: "t".into(),
            demonstrations: 3,
            uncertainty: 0.02,
            confident: true,
            recorded_error: error,
            recorded_aligned_error: error,
            recorded_within_1sigma: within[0],
            recorded_within_2sigma: within[1],
            // The intended path always misses: readings must not come from it.
            intended_error: 1.0,
            intended_aligned_error: 1.0,
            intended_within_1sigma: 0,
            intended_within_2sigma: 0,
            components: 100,
            recording_gap_mean: 0.002,
            recording_gap_max: 0.004,
            ..CalibrationPair::default()
        }
    }

    fn condition(requests: Vec<usize>, within_e2: [usize; 2], error_e3: f64) -> ConditionResult {
        let mut calibration = Vec::new();
        for seed in 0..4 {
            calibration.push(pair("E1", seed, [68, 95], 0.01));
            calibration.push(pair("E2", seed, within_e2, 0.01));
            calibration.push(pair("E3", seed, [68, 95], error_e3));
        }
        ConditionResult {
            label: "task x0.5".into(),
            scale: 0.5,
            teacher_style: "first".into(),
            u_trig: 0.045,
            e1_all_confident: requests.len(),
            e1_requests: requests,
            calibration,
            not_run: Vec::new(),
        }
    }

    #[test]
    fn readings_follow_the_targets() {
        let mut md = String::new();
        section(&mut md, &[condition(vec![5, 6, 5], [68, 95], 0.01)]);
        assert!(md.contains("Every target holds"), "{md}");
        // Where on the path: one column per condition and experiment.
        assert!(
            md.contains("| part | task x0.5 E1 | task x0.5 E2 | task x0.5 E3 |"),
            "{md}"
        );
        assert!(
            md.contains("| task x0.5 | E2 | 4 | 4 | 68% [68, 68] | 95% [95, 95] | 0 | 0.22 | 0% / 0% | 4 | 22.22 | 2.0 / 4.0 |"),
            "{md}"
        );
        // Which target: E1 and E2, whose targets are the scene's, not E3.
        assert!(
            md.contains("| task x0.5 E2 | t | 4 | 68% [68, 68] | 95% [95, 95] |"),
            "{md}"
        );
        assert!(!md.contains("| task x0.5 E3 | t |"), "{md}");

        let mut md = String::new();
        section(&mut md, &[condition(vec![7, 7, 6], [50, 80], 0.05)]);
        assert!(md.contains("E1 needs 6.7 requests"), "{md}");
        assert!(
            md.contains("task x0.5 E2: overconfident at 1σ (50%)"),
            "{md}"
        );
        assert!(
            md.contains("task x0.5 E3: 4 confident trajectories more than u_trig off"),
            "{md}"
        );
    }

    #[test]
    fn runs_that_could_not_be_done_are_listed() {
        let mut c = condition(vec![5], [68, 95], 0.01);
        c.calibration.retain(|p| p.experiment != "E2");
        c.not_run.push("E2 at seed 3: unreachable".into());
        let mut md = String::new();
        section(&mut md, &[c]);
        assert!(
            md.contains("task x0.5 E2: no confident prediction to judge"),
            "{md}"
        );
        assert!(
            md.contains("1 run(s) not done, e.g. E2 at seed 3: unreachable"),
            "{md}"
        );
    }
}
