//! The calibration sections: the headline numbers that cannot flatter, calibration of u
//! against the true error per model variant, and the executed movements.

use super::*;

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

pub(super) fn executions_section(md: &mut String, data: &ReportData) {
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
