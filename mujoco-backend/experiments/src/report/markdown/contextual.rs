//! The contextual experiment's section (E2, Sec. 4.2: which test blocks are flagged).

use super::*;

pub(super) fn contextual_section(md: &mut String, c: &ContextualResult, figures: &[PathBuf]) {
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
