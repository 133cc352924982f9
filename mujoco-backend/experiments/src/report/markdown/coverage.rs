//! The coverage experiment's section (E3, Sec. 4.3: executed, requested, hull volumes)
//! and E2/E3 at every seed.

use super::*;

pub(super) fn coverage_section(
    md: &mut String,
    c: &CoverageResult,
    v: CoverageVolumes,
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
pub(super) fn seeds_section(md: &mut String, data: &ReportData) {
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
