//! The calibration sections: the headline numbers that cannot flatter, calibration of u
//! against the true error per model variant, and the executed movements.

use super::super::calibration::CALIBRATED_RATIO;
use super::super::data::Truth;
use super::*;

/// How far (relative) a pooled median error / u may be from [`CALIBRATED_RATIO`] and
/// still read *calibrated*.
const RATIO_TOLERANCE: f64 = 0.2;

/// The reading of a median error / u: within ±[`RATIO_TOLERANCE`] of
/// [`CALIBRATED_RATIO`] *calibrated*, above *overconfident* (errors larger than u
/// claims), below *underconfident*.
fn ratio_reading(ratio: f64) -> &'static str {
    if ratio > CALIBRATED_RATIO * (1.0 + RATIO_TOLERANCE) {
        "overconfident"
    } else if ratio < CALIBRATED_RATIO * (1.0 - RATIO_TOLERANCE) {
        "underconfident"
    } else {
        "calibrated"
    }
}

/// Which truths the calibration sections compare with, and why.
const TRUTHS: &str = "Two ground truths. **Noise-free recording** (the targets are read against it): what \
    the FMU would record of the teacher's noise-free demonstration of the target — its intended motion \
    played through the servos from the start posture, without the learner. The learner is trained on \
    recordings and predicts them, and its σ is that of the latent trajectory without a noise term, so this \
    is the matched comparison. **Intended path**: the teacher's noise-free hand path itself. Every \
    recording differs from it by how the arm follows the teacher (the servos' tracking error, and near the \
    edge of reach the closest posture the arm finds), a bias that all demonstrations share and that no \
    learner can see; it is reported beside, with the gap between the two truths.";

pub(super) fn headline_section(md: &mut String, headlines: &[Headline], u_trig: f64) {
    let _ = writeln!(
        md,
        "## Is the uncertainty honest? The headline
"
    );
    let _ = writeln!(
        md,
        "Only predictions the robot would act on count: **confident** (u < u_trig) predictions of targets \
         **never demonstrated** in that run, **one per (seed, run, target)** — the last confident one, made with \
         the most demonstrations. {TRUTHS} True error: raw at equal normalised time (both trimmed of idle head \
         and tail as the FMU trims recordings) and time-aligned at equal arc length. Coverage: the share of \
         (step, axis) errors inside the central intervals of the predictive distribution actually used \
         (Student-t for marginalised amplitudes) that hold a Gaussian's 1σ and 2σ probability; calibrated is \
         {:.1}% and {:.1}%. Brackets: 95% percentile-bootstrap intervals over seeds. Readings (against the \
         recording): within ±{:.0} points of calibrated reads *calibrated*, below *overconfident*, above \
         *underconfident*.\n",
        CALIBRATED_COVERAGE[0] * 100.0,
        CALIBRATED_COVERAGE[1] * 100.0,
        COVERAGE_TOLERANCE * 100.0
    );
    let _ = writeln!(
        md,
        "| experiment | model | seeds | trajectories (confident predictions) | truth | coverage 1σ | coverage 2σ | error / u, median | error / u, 90th pct | time-aligned error / u, median | > u_trig off | largest error (its u) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for h in headlines {
        for truth in Truth::BOTH {
            let t = h.against(truth);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {:.1} cm ({:.1} cm) |",
                h.experiment,
                h.model,
                h.seeds,
                h.trajectories,
                h.confident_predictions,
                truth.label(),
                percent(&t.coverage_1sigma),
                percent(&t.coverage_2sigma),
                interval(&t.ratio_median, 2),
                interval(&t.ratio_p90, 2),
                interval(&t.aligned_ratio_median, 2),
                t.beyond_threshold,
                t.largest_error * 100.0,
                t.largest_error_u * 100.0
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThe teaching interface's own gap, the noise-free recording against the intended path over the same \
         trajectories (summed axis distance per step, as the true error):\n\n\
         | experiment | model | mean (mm) | largest step (mm) |\n|---|---|---|---|"
    );
    for h in headlines {
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} |",
            h.experiment,
            h.model,
            h.recording_gap_mean * 1000.0,
            h.recording_gap_max * 1000.0
        );
    }
    let readings: Vec<String> = headlines
        .iter()
        .map(|h| {
            let (r, i) = (&h.recorded, &h.intended);
            let at = |c: &Interval, k: usize| {
                coverage_reading(c.estimate, CALIBRATED_COVERAGE[k], COVERAGE_TOLERANCE)
            };
            let threshold = if r.beyond_threshold == 0 {
                format!(
                    "none of its {} trajectories is more than u_trig = {:.0} cm off",
                    h.trajectories,
                    u_trig * 100.0
                )
            } else {
                format!(
                    "{} of its {} trajectories {} more than u_trig = {:.0} cm off",
                    r.beyond_threshold,
                    h.trajectories,
                    if r.beyond_threshold == 1 { "is" } else { "are" },
                    u_trig * 100.0
                )
            };
            format!(
                "{} (*{}*) is {} at 1σ ({:.0}%) and {} at 2σ ({:.0}%) against the recording \
                 ({:.0}% / {:.0}% against the intended path, {:.1} mm away on average); {threshold}.",
                h.experiment,
                h.model,
                at(&r.coverage_1sigma, 0),
                r.coverage_1sigma.estimate * 100.0,
                at(&r.coverage_2sigma, 1),
                r.coverage_2sigma.estimate * 100.0,
                i.coverage_1sigma.estimate * 100.0,
                i.coverage_2sigma.estimate * 100.0,
                h.recording_gap_mean * 1000.0
            )
        })
        .collect();
    let _ = writeln!(md, "\n**Reading.** {}\n", readings.join(" "));
    let columns: Vec<(String, &Headline)> = headlines
        .iter()
        .map(|h| (format!("{} (*{}*)", h.experiment, h.model), h))
        .collect();
    parts_section(md, &columns);
    // By target only each experiment's first model, the main runs': the variants' few
    // runs would split into rows of one or two trajectories.
    let mut seen: Vec<&str> = Vec::new();
    let main: Vec<(String, &Headline)> = columns
        .into_iter()
        .filter(|(_, h)| {
            let first = !seen.contains(&h.experiment.as_str());
            seen.push(&h.experiment);
            first
        })
        .collect();
    targets_section(md, &main);
}

/// The coverage of each target of the experiments whose targets are the scene's
/// ([`Headline::targets`]), one block of rows per (label, headline), so that a
/// calibrated pool cannot hide one target that is off.
pub(super) fn targets_section(md: &mut String, columns: &[(String, &Headline)]) {
    let rows: Vec<&(String, &Headline)> = columns
        .iter()
        .filter(|(_, h)| !h.targets.is_empty())
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "**Which target.** The same coverage against the recording, 1σ / 2σ, by target, where the targets are \
         the scene's (E3 draws its goals anew at every seed); brackets: 95% bootstrap intervals over the seeds \
         at which the target has a trajectory:\n\n\
         | experiment | target | trajectories | coverage 1σ | coverage 2σ |\n|---|---|---|---|---|"
    );
    let mut off: Vec<String> = Vec::new();
    for (label, h) in rows {
        let mut own: Vec<String> = Vec::new();
        for t in &h.targets {
            let _ = writeln!(
                md,
                "| {label} | {} | {} | {} | {} |",
                t.target,
                t.trajectories,
                percent(&t.coverage_1sigma),
                percent(&t.coverage_2sigma)
            );
            let readings: Vec<String> = [&t.coverage_1sigma, &t.coverage_2sigma]
                .iter()
                .zip(CALIBRATED_COVERAGE)
                .zip(["1σ", "2σ"])
                .filter_map(|((c, calibrated), level)| {
                    let reading = coverage_reading(c.estimate, calibrated, COVERAGE_TOLERANCE);
                    (reading != "calibrated")
                        .then(|| format!("{reading} at {level} ({:.0}%)", c.estimate * 100.0))
                })
                .collect();
            if !readings.is_empty() {
                let noun = if t.trajectories == 1 {
                    "trajectory"
                } else {
                    "trajectories"
                };
                own.push(format!(
                    "{} ({} {noun}) {}",
                    t.target,
                    t.trajectories,
                    readings.join(", ")
                ));
            }
        }
        if !own.is_empty() {
            off.push(format!("{label}: {}", own.join("; ")));
        }
    }
    let reading = if off.is_empty() {
        "every target calibrated at 1σ and 2σ.".to_owned()
    } else {
        format!("{}.", off.join(". "))
    };
    let _ = writeln!(md, "\n**Reading.** {reading}\n");
}

/// The coverage of each (label, headline) by part of the path, so that a calibrated
/// total cannot hide a path that is overconfident in one part and underconfident in
/// another.
pub(super) fn parts_section(md: &mut String, columns: &[(String, &Headline)]) {
    if columns.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "**Where on the path.** The same coverage against the recording, 1σ / 2σ, split by quarter of the \
         path's N steps and by axis (same trajectories, brackets as above):\n"
    );
    let labels: Vec<&str> = columns.iter().map(|(label, _)| label.as_str()).collect();
    let _ = writeln!(
        md,
        "| part | {} |\n|---|{}",
        labels.join(" | "),
        "---|".repeat(labels.len())
    );
    for (k, name) in PART_NAMES.iter().enumerate() {
        let cells: Vec<String> = columns
            .iter()
            .map(|(_, h)| {
                let part = &h.parts[k];
                format!(
                    "{} / {}",
                    percent(&part.coverage_1sigma),
                    percent(&part.coverage_2sigma)
                )
            })
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    let readings: Vec<String> = columns
        .iter()
        .map(|(label, h)| {
            let off: Vec<String> = h
                .parts
                .iter()
                .filter_map(|part| {
                    let c = part.coverage_1sigma.estimate;
                    let reading = coverage_reading(c, CALIBRATED_COVERAGE[0], COVERAGE_TOLERANCE);
                    (reading != "calibrated")
                        .then(|| format!("{} {reading} ({:.0}%)", part.part, c * 100.0))
                })
                .collect();
            if off.is_empty() {
                format!("{label}: every part calibrated at 1σ.")
            } else {
                format!("{label} at 1σ: {}.", off.join("; "))
            }
        })
        .collect();
    let _ = writeln!(md, "\n**Reading.** {}\n", readings.join(" "));
}

pub(super) fn calibration_section(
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
         the three axes, averaged over the steps, against the noise-free recording and against the intended \
         path (see the headline). For a calibrated Gaussian prediction error / u ≈ {:.2}. Readings (against the \
         recording): a median error / u within ±{:.0}% of {:.2} ({:.2}-{:.2}) reads *calibrated*, above \
         *overconfident*, below *underconfident*. Target: fewer than {:.0}% of confident trajectories more than \
         u_trig = {:.0} cm off.\n",
        CALIBRATED_RATIO,
        RATIO_TOLERANCE * 100.0,
        CALIBRATED_RATIO,
        CALIBRATED_RATIO * (1.0 - RATIO_TOLERANCE),
        CALIBRATED_RATIO * (1.0 + RATIO_TOLERANCE),
        CONFIDENT_BEYOND_TARGET * 100.0,
        u_trig * 100.0
    );
    let _ = writeln!(
        md,
        "| model | truth | trajectories | confident | confident but > u_trig off | error / u, median | error / u, 90th pct |\n|---|---|---|---|---|---|---|"
    );
    for m in models {
        for (truth, s) in [
            (Truth::Recorded, &m.recorded),
            (Truth::Intended, &m.intended),
        ] {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} ({}) | {:.2} | {:.2} |",
                m.model,
                truth.label(),
                s.count,
                s.confident,
                s.confident_beyond_threshold,
                s.confident_beyond_fraction
                    .map_or("–".into(), |f| format!("{:.1}%", f * 100.0)),
                s.ratio_median,
                s.ratio_p90
            );
        }
    }
    let readings: Vec<String> = models
        .iter()
        .map(|m| {
            let s = &m.recorded;
            let honesty = format!(
                "{} (median error / u {:.2})",
                ratio_reading(s.ratio_median),
                s.ratio_median
            );
            let target = match s.confident_beyond_fraction {
                Some(f) if f < CONFIDENT_BEYOND_TARGET => "meets the 5% target".to_owned(),
                Some(f) => format!("misses the 5% target ({:.1}%)", f * 100.0),
                None => "has no confident trajectory to judge".to_owned(),
            };
            format!(
                "Model *{}* is {honesty} against the recording and {target} (against the intended \
                 path: {}, median error / u {:.2}).",
                m.model,
                ratio_reading(m.intended.ratio_median),
                m.intended.ratio_median
            )
        })
        .collect();
    let _ = writeln!(md, "\n**Reading.** {}\n", readings.join(" "));
    for m in models {
        let _ = writeln!(
            md,
            "Calibration table against the noise-free recording, model *{}*:\n\n| u bin (m) | n | mean u | mean error | max error | share > u_trig |\n|---|---|---|---|---|---|",
            m.model
        );
        for b in &m.recorded.bins {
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

pub(super) fn executions_section(md: &mut String, data: &ReportData) {
    // Clusters for the intervals: E1's executions by run (the same library); E2's and
    // E3's come from the report's own seed, one cluster per movement.
    let mut groups: Vec<(&str, Vec<Vec<&Execution>>)> = Vec::new();
    if let Some(a) = &data.assembly {
        groups.push((
            "E1 assembly",
            a.runs
                .iter()
                .map(|r| r.executions.iter().collect())
                .collect(),
        ));
    }
    if let Some(c) = &data.contextual {
        groups.push((
            "E2 contextual",
            c.executions.iter().map(|e| vec![e]).collect(),
        ));
    }
    if let Some(c) = &data.coverage {
        groups.push((
            "E3 coverage",
            c.executions.iter().map(|e| vec![e]).collect(),
        ));
    }
    for (_, clusters) in &mut groups {
        clusters.retain(|c| !c.is_empty());
    }
    groups.retain(|(_, clusters)| !clusters.is_empty());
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
         arm and obstacles. These are against the intended path, not the recording: they are the whole system's \
         error — teaching interface, learner and the servos executing — as a user sees it. Brackets: 95% \
         percentile-bootstrap intervals of the medians, resampling E1's runs and E2's and E3's movements (the \
         report's own seed).\n"
    );
    let _ = writeln!(
        md,
        "| experiment | executions | final error, median (mm) | final error, max (mm) | path deviation, median (mm) | error raw, median (mm) | error time-aligned, median (mm) | with contacts | max contact force (N) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (name, clusters) in &groups {
        let metric = |of: fn(&Execution) -> f64| -> Vec<Vec<f64>> {
            clusters
                .iter()
                .map(|c| c.iter().map(|e| of(e) * 1000.0).collect())
                .collect()
        };
        let median_of = |of: fn(&Execution) -> f64, digits: usize| {
            interval(&stats::bootstrap(&metric(of), median), digits)
        };
        let executions: Vec<&Execution> = clusters.iter().flatten().copied().collect();
        let touching = executions.iter().filter(|e| !e.contacts.is_empty()).count();
        let force = executions
            .iter()
            .flat_map(|e| &e.contacts)
            .map(|c| c.normal_force_n)
            .fold(0.0, f64::max);
        let largest_final = executions
            .iter()
            .map(|e| e.final_error_m * 1000.0)
            .fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {largest_final:.2} | {} | {} | {} | {touching} | {force:.1} |",
            executions.len(),
            median_of(|e| e.final_error_m, 2),
            median_of(|e| e.path_deviation_m, 1),
            median_of(|e| e.time_error_m, 1),
            median_of(|e| e.aligned_error_m, 1)
        );
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::CalibrationPair;
    use crate::report::honesty;

    #[test]
    fn median_ratios_read_against_a_band_around_the_calibrated_ratio() {
        assert_eq!(ratio_reading(0.80), "calibrated");
        assert_eq!(ratio_reading(0.65), "calibrated");
        assert_eq!(ratio_reading(0.95), "calibrated");
        assert_eq!(ratio_reading(0.63), "underconfident");
        assert_eq!(ratio_reading(0.97), "overconfident");
        // The band the old unstated thresholds (0.5, 1.0) called "roughly calibrated".
        assert_eq!(ratio_reading(0.55), "underconfident");
    }

    #[test]
    fn each_scene_target_of_the_main_model_gets_a_row_and_a_reading() {
        let pair =
            |experiment: &str, model: &str, seed, target: &str, hits: [usize; 2]| CalibrationPair {
                experiment: experiment.into(),
                model: model.into(),
                seed,
                target: target.into(),
                demonstrations: 5,
                uncertainty: 0.03,
                confident: true,
                components: 300,
                recorded_within_1sigma: hits[0],
                recorded_within_2sigma: hits[1],
                ..CalibrationPair::default()
            };
        let pairs = [
            pair("E2", "main", 1, "test_pole", [150, 230]),
            pair("E2", "main", 2, "test_pole", [160, 240]),
            pair("E2", "main", 1, "test_table", [205, 286]),
            pair("E2", "variant", 1, "test_table", [10, 20]),
            pair("E3", "main", 1, "goal 1", [0, 0]),
        ];
        let mut md = String::new();
        headline_section(&mut md, &honesty::headlines(&pairs, 0.09), 0.09);
        assert!(
            md.contains("| E2 (*main*) | test_pole | 2 | 52% [50, 53] | 78% [77, 80] |"),
            "{md}"
        );
        assert!(
            md.contains("| E2 (*main*) | test_table | 1 | 68% [68, 68] | 95% [95, 95] |"),
            "{md}"
        );
        // Only the first model of each experiment, and no E3 goals.
        assert!(!md.contains("| E2 (*variant*) | test_table"), "{md}");
        assert!(!md.contains("| goal 1 |"), "{md}");
        assert!(
            md.contains(
                "**Reading.** E2 (*main*): test_pole (2 trajectories) overconfident at 1σ (52%), overconfident at 2σ (78%).\n"
            ),
            "{md}"
        );
    }
}
