//! Fig. 2 of the paper redrawn: the GP's mean trajectory (Eq. 3) for a context, and the
//! DMP (Eq. 6) trained on it with the goal set exactly, which corrects the mean's end
//! onto the goal. Drawn for a near and a far context of an E1 run: near, the object
//! not yet demonstrated with the lowest u of any kept step (a confident one, once the
//! run has one), whose mean already ends close to the goal; far, the object of highest
//! u after the first demonstration, whose mean falls back towards the start (the prior
//! mean, docs/design.md §2) so that the DMP's attractor pulls the movement's end to the
//! goal.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;

use gpdmp_core::dmp::{CartesianDmp, DmpError, DmpSettings};

use super::super::data::{AssemblyResult, AssemblyRun, Point3};
use super::plot::{ChartLayout, MeshLook, chart_on, draw_legend, emptiest_corner, mesh};
use super::{
    Backend, CONFIDENT, DEMONSTRATION, DrawError, Figure, FigureError, LIGHT_GRID, UNCERTAIN,
    draw_error, save,
};

/// One panel column: a context's GP mean, the DMP rollout and the goal.
struct Panel {
    title: String,
    mean: Vec<Point3>,
    dmp: Vec<Point3>,
    goal: Point3,
}

struct DmpEndFigure {
    panels: Vec<Panel>,
}

/// Samples of the DMP trained on `mean` and rolled out to `goal` over normalised time,
/// as many as the mean has.
fn dmp_of(mean: &[Point3], goal: Point3) -> Result<Vec<Point3>, DmpError> {
    let trajectory: Vec<Vector3<f64>> = mean.iter().map(|p| Vector3::from(*p)).collect();
    let dmp = CartesianDmp::fit(&trajectory, DmpSettings::default())?;
    let n = mean.len();
    let rollout = dmp.rollout(trajectory[0], Vector3::from(goal), 1.0)?;
    let samples = rollout.sample(1.0 / (n - 1) as f64)?;
    Ok(samples.iter().take(n).map(|p| [p.x, p.y, p.z]).collect())
}

/// A (step, target) of a run: the prediction for the target after the step's
/// demonstration.
type Choice = (usize, usize);

/// Fig. 2's near and far contexts among the steps of `run` that kept predictions and
/// the targets not demonstrated up to them: near has the lowest u of all, far the
/// highest u after the first demonstration. `None` when the first step kept none.
fn near_and_far(run: &AssemblyRun) -> Option<(Choice, Choice)> {
    run.steps.first().filter(|s| !s.predictions.is_empty())?;
    let open = |k: usize| {
        let step = &run.steps[k];
        (0..step.predictions.len())
            .filter(move |t| run.steps[..=k].iter().all(|s| s.requested != *t))
            .map(move |t| ((k, t), step.predictions[t].uncertainty))
    };
    let far = open(0).max_by(|a, b| a.1.total_cmp(&b.1))?.0;
    let near = (0..run.steps.len())
        .flat_map(open)
        .min_by(|a, b| a.1.total_cmp(&b.1))?
        .0;
    Some((near, far))
}

/// Writes `fig2_dmp_end` for `run` ([`near_and_far`]). Nothing when its first step
/// kept no predictions.
pub fn write(
    dir: &Path,
    assembly: &AssemblyResult,
    run: &AssemblyRun,
) -> Result<Vec<PathBuf>, FigureError> {
    let Some((near, far)) = near_and_far(run) else {
        return Ok(Vec::new());
    };
    let panel = |(k, t): Choice, kind: &str| -> Result<Panel, FigureError> {
        let target = &assembly.targets[t];
        let prediction = &run.steps[k].predictions[t];
        let mean = prediction.mean.clone();
        let dmp = dmp_of(&mean, target.position).map_err(|e| FigureError::Draw {
            stem: "fig2_dmp_end".into(),
            source: draw_error(e),
        })?;
        Ok(Panel {
            title: format!(
                "{kind}: {} after {} demonstration{} (u = {:.3} m)",
                target.name,
                k + 1,
                if k == 0 { "" } else { "s" },
                prediction.uncertainty
            ),
            mean,
            dmp,
            goal: target.position,
        })
    };
    let figure = DmpEndFigure {
        panels: vec![panel(near, "near")?, panel(far, "far")?],
    };
    save(dir, "fig2_dmp_end", &figure)
}

impl Figure for DmpEndFigure {
    fn size(&self) -> (u32, u32) {
        (1200, 900)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let columns = root.split_evenly((3, self.panels.len()));
        for (c, panel) in self.panels.iter().enumerate() {
            for axis in 0..3 {
                let area = &columns[axis * self.panels.len() + c];
                let values = panel
                    .mean
                    .iter()
                    .chain(&panel.dmp)
                    .map(|p| p[axis])
                    .chain([panel.goal[axis]]);
                let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
                let pad = ((hi - lo) * 0.1).max(0.005);
                let caption = if axis == 0 {
                    panel.title.clone()
                } else {
                    String::new()
                };
                let layout = ChartLayout {
                    caption_size: 18,
                    margin: 8,
                    x_label_area: 40,
                    y_label_area: 60,
                };
                let mut chart = chart_on(area, &caption, layout, 0.0..1.0, (lo - pad)..(hi + pad))?;
                let y_desc = format!("{} (m)", ["x", "y", "z"][axis]);
                let look = MeshLook {
                    x_desc: "normalised time",
                    y_desc: &y_desc,
                    grid: LIGHT_GRID.into(),
                    label_size: 13,
                    desc_size: 13,
                };
                mesh(&mut chart, look).draw().map_err(draw_error)?;
                let n = panel.mean.len();
                let time = |k: usize| k as f64 / (n - 1) as f64;
                chart
                    .draw_series(LineSeries::new(
                        panel
                            .mean
                            .iter()
                            .enumerate()
                            .map(|(k, p)| (time(k), p[axis])),
                        DEMONSTRATION.stroke_width(2),
                    ))
                    .map_err(draw_error)?
                    .label("GP mean (Eq. 3)")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], DEMONSTRATION));
                chart
                    .draw_series(LineSeries::new(
                        panel
                            .dmp
                            .iter()
                            .enumerate()
                            .map(|(k, p)| (time(k), p[axis])),
                        CONFIDENT.stroke_width(2),
                    ))
                    .map_err(draw_error)?
                    .label("DMP to the goal (Eq. 6)")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], CONFIDENT));
                chart
                    .draw_series([Circle::new((1.0, panel.goal[axis]), 5, UNCERTAIN.filled())])
                    .map_err(draw_error)?
                    .label("goal")
                    .legend(|(x, y)| Circle::new((x + 10, y), 4, UNCERTAIN.filled()));
                if axis == 0 {
                    let samples = panel
                        .mean
                        .iter()
                        .chain(&panel.dmp)
                        .enumerate()
                        .map(|(k, p)| (time(k % n), p[axis]))
                        .chain([(1.0, panel.goal[axis])]);
                    let corner = emptiest_corner(samples, (0.0, 1.0), (lo - pad, hi + pad));
                    draw_legend(&mut chart, corner, 13)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::data::{ExperimentPolicy, Prediction, RequestStep};

    fn step(requested: usize, uncertainties: &[f64], keep: bool) -> RequestStep {
        let prediction = |u: f64| Prediction {
            mean: vec![[0.0; 3]; 2],
            std: vec![[0.0; 3]; 2],
            uncertainty: u,
            interval_half_widths: [1.0, 2.0],
        };
        RequestStep {
            requested,
            uncertainty: uncertainties.to_vec(),
            predictions: if keep {
                uncertainties.iter().map(|u| prediction(*u)).collect()
            } else {
                Vec::new()
            },
        }
    }

    fn run(steps: Vec<RequestStep>) -> AssemblyRun {
        AssemblyRun {
            policy: ExperimentPolicy::MostUncertain,
            run: 0,
            first: steps[0].requested,
            steps,
            all_confident: true,
            demonstrations: Vec::new(),
            executions: Vec::new(),
        }
    }

    #[test]
    fn near_is_the_lowest_u_not_yet_demonstrated_and_far_the_highest_after_one() {
        let run = run(vec![
            step(0, &[0.01, 0.30, 0.50, 0.20], true),
            step(2, &[0.01, 0.20, 0.02, 0.15], false),
            // Target 0 and 2 are demonstrated by now: the lowest u of the rest is 3.
            step(1, &[0.001, 0.002, 0.003, 0.05], true),
        ]);
        assert_eq!(near_and_far(&run), Some(((2, 3), (0, 2))));
    }

    #[test]
    fn nothing_without_the_first_steps_predictions() {
        let run = run(vec![
            step(0, &[0.01, 0.3], false),
            step(1, &[0.0, 0.0], true),
        ]);
        assert_eq!(near_and_far(&run), None);
    }
}
