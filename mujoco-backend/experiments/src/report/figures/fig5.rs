//! Fig. 5 (Sec. 4.1): the screws' uncertainty over the requests of one E1 run, and
//! which run that is. The paper's point is a run in which no screw was demonstrated
//! (they became confident from their neighbours' demonstrations); when no run of the
//! main E1 is one, the dedicated run with the screws held out of the candidates is.

use serde::{Deserialize, Serialize};

use super::plot::*;
use super::*;

/// Where Fig. 5's run comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fig5Source {
    /// A most-uncertain run of the main E1 that never requested a shown target.
    Untouched { run: usize },
    /// [`AssemblyResult::held_out`]: the shown targets were never candidates.
    HeldOut,
    /// Neither exists: Fig. 4's run, in which a shown target was demonstrated.
    Demonstrated {
        policy: ExperimentPolicy,
        run: usize,
    },
}

/// The run Fig. 5 draws and the targets it shows (indices into E1's targets).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fig5Run {
    pub source: Fig5Source,
    pub shown: Vec<usize>,
}

impl Fig5Run {
    /// A main most-uncertain run without a shown target first (the paper's protocol),
    /// else the held-out run if it held out exactly `shown`, else `fallback` (Fig. 4's
    /// run; `None`: the first most-uncertain run). `None` when nothing is shown.
    pub fn choose(
        assembly: &AssemblyResult,
        shown: &[usize],
        fallback: Option<(ExperimentPolicy, usize)>,
    ) -> Option<Self> {
        if shown.is_empty() {
            return None;
        }
        let untouched = assembly
            .runs_of(ExperimentPolicy::MostUncertain)
            .find(|run| {
                !run.steps.is_empty()
                    && run
                        .steps
                        .iter()
                        .all(|step| !shown.contains(&step.requested))
            })
            .map(|run| Fig5Source::Untouched { run: run.run });
        let held_out = assembly
            .held_out
            .as_ref()
            .filter(|h| {
                !h.run.steps.is_empty()
                    && h.held_out.len() == shown.len()
                    && shown.iter().all(|t| h.held_out.contains(t))
            })
            .map(|_| Fig5Source::HeldOut);
        let (policy, run) = fallback.unwrap_or((ExperimentPolicy::MostUncertain, 0));
        let source = untouched
            .or(held_out)
            .unwrap_or(Fig5Source::Demonstrated { policy, run });
        Some(Self {
            source,
            shown: shown.to_vec(),
        })
    }

    /// The run itself; `None` if `assembly` has no such run.
    pub fn run<'a>(&self, assembly: &'a AssemblyResult) -> Option<&'a AssemblyRun> {
        match self.source {
            Fig5Source::Untouched { run } => assembly
                .runs_of(ExperimentPolicy::MostUncertain)
                .find(|r| r.run == run),
            Fig5Source::HeldOut => assembly.held_out.as_ref().map(|h| &h.run),
            Fig5Source::Demonstrated { policy, run } => {
                assembly.runs_of(policy).find(|r| r.run == run)
            }
        }
    }

    /// The figure's title: which run, and how it was made.
    fn title(&self, assembly: &AssemblyResult, run: &AssemblyRun) -> String {
        let shown = self.shown.len();
        let policy = run.policy.label();
        match self.source {
            Fig5Source::Untouched { .. } => format!(
                "Fig. 5 — u of {shown} objects never demonstrated ({policy} run {})",
                run.run
            ),
            Fig5Source::HeldOut => format!(
                "Fig. 5 — u of {shown} objects held out of the candidates ({policy} among the other {}, run {})",
                assembly.targets.len() - shown,
                run.run
            ),
            Fig5Source::Demonstrated { .. } => format!(
                "Fig. 5 — u of {shown} objects over the requests ({policy} run {})",
                run.run
            ),
        }
    }
}

/// Draws Fig. 5 for `choice` into `dir`; nothing when its run has no steps.
pub(super) fn write(
    dir: &Path,
    assembly: &AssemblyResult,
    choice: &Fig5Run,
) -> Result<Vec<PathBuf>, FigureError> {
    let Some(run) = choice.run(assembly).filter(|r| !r.steps.is_empty()) else {
        return Ok(Vec::new());
    };
    if let Some(&bad) = choice.shown.iter().find(|&&t| t >= assembly.targets.len()) {
        return Err(FigureError::NoData(format!("Fig. 5 target {bad}")));
    }
    save(
        dir,
        "fig5_screws_uncertainty",
        &TargetUncertaintyFigure {
            assembly,
            run,
            shown: &choice.shown,
            caption: choice.title(assembly, run),
        },
    )
}

/// Fig. 5: the uncertainty of some targets (the paper: the three screws) over the
/// requests of one run, with the threshold.
struct TargetUncertaintyFigure<'a> {
    assembly: &'a AssemblyResult,
    run: &'a AssemblyRun,
    shown: &'a [usize],
    caption: String,
}

impl Figure for TargetUncertaintyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (800, 520)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let steps = &self.run.steps;
        let u_max = steps
            .iter()
            .flat_map(|s| self.shown.iter().map(|&i| s.uncertainty[i]))
            .fold(self.assembly.u_trig, f64::max);
        let order: Vec<&str> = steps
            .iter()
            .map(|s| self.assembly.targets[s.requested].name.as_str())
            .collect();
        let layout = ChartLayout {
            caption_size: 18,
            margin: 15,
            x_label_area: 50,
            y_label_area: 60,
        };
        let mut chart = chart_on(
            root,
            &self.caption,
            layout,
            0.5..steps.len() as f64 + 0.5,
            0.0..u_max * 1.1,
        )?;
        let label_of = |x: &f64| {
            let k = x.round() as usize;
            if (x - x.round()).abs() < 1e-6 && (1..=order.len()).contains(&k) {
                format!("{k}: {}", order[k - 1])
            } else {
                String::new()
            }
        };
        let look = MeshLook {
            x_desc: "request number: object demonstrated",
            y_desc: "uncertainty u, Eq. 5 (m)",
            grid: LIGHT_GRID.into(),
            label_size: 12,
            desc_size: 14,
        };
        mesh(&mut chart, look)
            .x_labels(steps.len() + 1)
            .x_label_formatter(&label_of)
            .draw()
            .map_err(draw_error)?;
        for (series_index, &target) in self.shown.iter().enumerate() {
            let color = SERIES[series_index % SERIES.len()];
            chart
                .draw_series(LineSeries::new(
                    steps
                        .iter()
                        .enumerate()
                        .map(|(k, s)| ((k + 1) as f64, s.uncertainty[target])),
                    color.stroke_width(3),
                ))
                .map_err(draw_error)?
                .label(&self.assembly.targets[target].name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], color.stroke_width(3))
                });
            chart
                .draw_series(steps.iter().enumerate().map(|(k, s)| {
                    Circle::new(((k + 1) as f64, s.uncertainty[target]), 4, color.filled())
                }))
                .map_err(draw_error)?;
        }
        let u_trig = self.assembly.u_trig;
        chart
            .draw_series(DashedLineSeries::new(
                [(0.5, u_trig), (steps.len() as f64 + 0.5, u_trig)],
                8,
                5,
                BLACK.stroke_width(2),
            ))
            .map_err(draw_error)?
            .label(format!("u_trig = {:.0} cm", u_trig * 100.0))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::{HeldOutRun, RequestStep};

    fn run(policy: ExperimentPolicy, number: usize, requested: &[usize]) -> AssemblyRun {
        AssemblyRun {
            policy,
            run: number,
            first: requested[0],
            steps: requested
                .iter()
                .map(|&r| RequestStep {
                    requested: r,
                    uncertainty: vec![0.05; 4],
                    predictions: Vec::new(),
                })
                .collect(),
            all_confident: true,
            demonstrations: Vec::new(),
            executions: Vec::new(),
        }
    }

    fn assembly(runs: Vec<AssemblyRun>, held_out: Option<Vec<usize>>) -> AssemblyResult {
        AssemblyResult {
            targets: ["a", "b", "screw_1", "screw_2"]
                .iter()
                .map(|n| Target {
                    name: (*n).into(),
                    position: [0.0; 3],
                })
                .collect(),
            u_trig: 0.09,
            max_requests: 10,
            runs,
            held_out: held_out.map(|held_out| HeldOutRun {
                held_out,
                seed: 11,
                run: run(ExperimentPolicy::MostUncertain, 0, &[0, 1]),
            }),
        }
    }

    const SCREWS: [usize; 2] = [2, 3];
    const MU: ExperimentPolicy = ExperimentPolicy::MostUncertain;

    #[test]
    fn a_main_run_without_a_shown_target_comes_first() {
        let runs = vec![
            run(MU, 0, &[0, 2]),
            run(ExperimentPolicy::UniformRandom, 0, &[0, 1]),
            run(MU, 1, &[1, 0]),
        ];
        let data = assembly(runs, Some(SCREWS.to_vec()));
        let choice = Fig5Run::choose(&data, &SCREWS, Some((MU, 0))).unwrap();
        assert_eq!(choice.source, Fig5Source::Untouched { run: 1 });
        assert_eq!(choice.run(&data).unwrap().steps[0].requested, 1);
    }

    #[test]
    fn the_held_out_run_when_every_main_run_demonstrated_a_shown_target() {
        // Only the paper's policy counts: the random run without a screw does not.
        let runs = vec![
            run(MU, 0, &[0, 2]),
            run(ExperimentPolicy::UniformRandom, 0, &[0, 1]),
            run(MU, 1, &[1, 3]),
        ];
        let data = assembly(runs.clone(), Some(vec![3, 2]));
        let choice = Fig5Run::choose(&data, &SCREWS, Some((MU, 0))).unwrap();
        assert_eq!(choice.source, Fig5Source::HeldOut);
        assert_eq!(choice.run(&data), data.held_out.as_ref().map(|h| &h.run));
        // A run that held out other targets is not Fig. 5's; nor is a missing one.
        for held_out in [Some(vec![2]), None] {
            let data = assembly(runs.clone(), held_out);
            let choice = Fig5Run::choose(&data, &SCREWS, Some((MU, 1))).unwrap();
            assert_eq!(
                choice.source,
                Fig5Source::Demonstrated { policy: MU, run: 1 }
            );
            assert_eq!(choice.run(&data).unwrap().run, 1);
        }
        assert!(Fig5Run::choose(&data, &[], None).is_none());
    }
}
