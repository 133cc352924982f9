//! Why E1's most-uncertain policy asks more often than the paper's 5 (Sec. 4.1): for
//! every run that needed more than [`PAPER_REQUESTS`], the objects still at or above
//! u_trig after that many demonstrations, with their u against u_trig, generated from
//! the runs' own per-step uncertainties.

use super::super::data::{AssemblyResult, ExperimentPolicy};
use super::*;

/// The paper's request count for the most-uncertain policy (Fig. 6a).
pub const PAPER_REQUESTS: usize = 5;

/// Writes the explanation of the gap into `md`; nothing without most-uncertain runs.
pub fn section(md: &mut String, assembly: &AssemblyResult) {
    let runs: Vec<_> = assembly.runs_of(ExperimentPolicy::MostUncertain).collect();
    if runs.is_empty() {
        return;
    }
    let u_trig = assembly.u_trig;
    let longer: Vec<_> = runs
        .iter()
        .filter(|r| r.requests() > PAPER_REQUESTS)
        .collect();
    let mut left: Vec<(String, f64)> = Vec::new();
    for run in &longer {
        if let Some(after) = run.uncertainty_after(PAPER_REQUESTS) {
            left.extend(
                after
                    .iter()
                    .enumerate()
                    .filter(|(_, u)| **u >= u_trig)
                    .map(|(t, u)| (assembly.targets[t].name.clone(), *u / u_trig)),
            );
        }
    }
    let _ = write!(
        md,
        "**The gap to the paper's {PAPER_REQUESTS} requests.** {} of {} most-uncertain runs needed more than {PAPER_REQUESTS}.",
        longer.len(),
        runs.len()
    );
    if left.is_empty() {
        md.push_str("\n\n");
        return;
    }
    left.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut names: Vec<(String, usize)> = Vec::new();
    for (name, _) in &left {
        match names.iter_mut().find(|(n, _)| n == name) {
            Some((_, count)) => *count += 1,
            None => names.push((name.clone(), 1)),
        }
    }
    names.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    let largest = left.last().map_or(0.0, |l| l.1);
    let _ = writeln!(
        md,
        " After their {PAPER_REQUESTS}th demonstration, {} object(s) were still at or above u_trig ({}), at u = {:.2}-{:.2} × u_trig: the extra request goes to an object just over the threshold. The policy's order does not depend on u_trig, so with u_trig {:.0}% higher every such run would have stopped after at most {PAPER_REQUESTS} (compare the sensitivity table below at u_trig = 0.12 m). The paper's count depends on how close its objects' u came to its threshold, which it does not report.\n",
        left.len(),
        names
            .iter()
            .map(|(n, c)| format!("{n} ×{c}"))
            .collect::<Vec<_>>()
            .join(", "),
        left[0].1,
        largest,
        (largest - 1.0) * 100.0 + 1.0
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::{AssemblyRun, RequestStep, Target};

    fn run(run: usize, uncertainties: &[[f64; 3]]) -> AssemblyRun {
        AssemblyRun {
            policy: ExperimentPolicy::MostUncertain,
            run,
            first: 0,
            steps: uncertainties
                .iter()
                .enumerate()
                .map(|(k, u)| RequestStep {
                    requested: k % 3,
                    uncertainty: u.to_vec(),
                    predictions: Vec::new(),
                })
                .collect(),
            all_confident: true,
            demonstrations: Vec::new(),
            executions: Vec::new(),
        }
    }

    #[test]
    fn the_objects_left_after_five_requests_are_named_with_their_margin() {
        let high = [0.3, 0.3, 0.3];
        let assembly = AssemblyResult {
            targets: ["a", "b", "c"]
                .iter()
                .map(|n| Target {
                    name: (*n).into(),
                    position: [0.0; 3],
                })
                .collect(),
            u_trig: 0.1,
            max_requests: 20,
            runs: vec![
                run(0, &[high, high, high, high, [0.05, 0.11, 0.02], [0.0; 3]]),
                run(1, &[high, high, high, high, [0.0; 3]]),
            ],
            held_out: None,
        };
        let mut md = String::new();
        section(&mut md, &assembly);
        assert!(
            md.contains("1 of 2 most-uncertain runs needed more than 5"),
            "{md}"
        );
        assert!(md.contains("(b ×1), at u = 1.10-1.10 × u_trig"), "{md}");
        assert!(md.contains("u_trig 11% higher"), "{md}");
    }
}
