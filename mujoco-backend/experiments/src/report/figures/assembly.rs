//! The assembly experiment's figures (Sec. 4.1): Fig. 4 (predictions with 1-σ ellipses)
//! and Fig. 6 (per-object uncertainty over the runs of one policy); Fig. 5 is in
//! [`super::fig5`].

use super::plot::*;
use super::*;

/// Fig. 4: the predictions for every target after the steps of `run` that kept
/// their predictions, projected on XY with 1-σ ellipses.
pub(super) struct PredictionsFigure<'a> {
    pub(super) assembly: &'a AssemblyResult,
    pub(super) run: &'a AssemblyRun,
}

impl PredictionsFigure<'_> {
    fn snapshots(&self) -> Vec<(usize, &crate::report::data::RequestStep)> {
        self.run
            .steps
            .iter()
            .enumerate()
            .filter(|(_, step)| !step.predictions.is_empty())
            .collect()
    }
}

impl Figure for PredictionsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (560 * self.snapshots().len().max(1) as u32, 620)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let root = root
            .titled(
                &format!(
                    "Fig. 4 — predictions for the {} objects as demonstrations are added ({} policy, run {})",
                    self.assembly.targets.len(),
                    self.run.policy.label(),
                    self.run.run
                ),
                (FONT, 22),
            )
            .map_err(draw_error)?;
        let snapshots = self.snapshots();
        let plane = Plane::Xy;
        let mut extent: Vec<(f64, f64)> = extent_of(plane, &self.run.demonstrations);
        for (_, step) in &snapshots {
            for prediction in &step.predictions {
                extent.extend(prediction_extent(plane, prediction));
            }
        }
        extent.extend(
            self.assembly
                .targets
                .iter()
                .map(|t| plane.project(&t.position)),
        );
        let panels = root.split_evenly((1, snapshots.len()));
        for ((index, step), area) in snapshots.iter().zip(&panels) {
            let demos = index + 1;
            let confident = step
                .uncertainty
                .iter()
                .filter(|&&u| u < self.assembly.u_trig)
                .count();
            let panel = WorkspacePanel {
                title: format!(
                    "after {demos} demonstration{}: {confident}/{} confident",
                    if demos == 1 { "" } else { "s" },
                    step.uncertainty.len()
                ),
                plane,
                demonstrations: self.run.demonstrations.iter().take(demos).collect(),
                predictions: step.predictions.iter().collect(),
                paths: Vec::new(),
                targets: self
                    .assembly
                    .targets
                    .iter()
                    .zip(&step.uncertainty)
                    .map(|(t, &u)| (t, uncertainty_color(u, self.assembly.u_trig)))
                    .collect(),
                obstacles: &[],
                u_trig: self.assembly.u_trig,
                extent: &extent,
            };
            panel.draw(area)?;
        }
        Ok(())
    }
}

/// Mean and population standard deviation of `values`.
fn mean_std(values: &[f64]) -> (f64, f64) {
    (stats::mean(values), stats::std_dev(values))
}

/// Fig. 6: per object, mean ± std of u over the runs of one policy after each request.
pub(super) struct PolicyUncertaintyFigure<'a> {
    pub(super) assembly: &'a AssemblyResult,
    pub(super) policy: ExperimentPolicy,
}

impl PolicyUncertaintyFigure<'_> {
    fn panels(&self) -> usize {
        self.assembly
            .runs_of(self.policy)
            .map(AssemblyRun::requests)
            .max()
            .unwrap_or(0)
            .min(MAX_REQUEST_PANELS)
    }

    /// (mean, std) of every target's u after `request` demonstrations.
    fn statistics(&self, request: usize) -> Vec<(f64, f64)> {
        let per_run: Vec<&[f64]> = self
            .assembly
            .runs_of(self.policy)
            .filter_map(|run| run.uncertainty_after(request))
            .collect();
        (0..self.assembly.targets.len())
            .map(|target| mean_std(&per_run.iter().map(|u| u[target]).collect::<Vec<_>>()))
            .collect()
    }
}

impl Figure for PolicyUncertaintyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let columns = self.panels().clamp(1, 4) as u32;
        let rows = self.panels().div_ceil(4).max(1) as u32;
        (380 * columns, 330 * rows + 110)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let runs = self.assembly.runs_of(self.policy).count();
        let root = root
            .titled(
                &format!(
                    "Fig. 6 — uncertainty of each object after each request, mean ± 1 std over {runs} runs ({} policy)",
                    self.policy.label()
                ),
                (FONT, 20),
            )
            .map_err(draw_error)?;
        let (grid, key) = root.split_vertically(root.dim_in_pixel().1 - 60);
        let key_text = format!(
            "objects: {}; finished runs keep their final values",
            self.assembly
                .targets
                .iter()
                .enumerate()
                .map(|(i, t)| format!("{} {}", i + 1, t.name))
                .collect::<Vec<_>>()
                .join(", ")
        );
        key.draw(&Text::new(key_text, (10, 15), (FONT, 13)))
            .map_err(draw_error)?;
        let panels = self.panels();
        let columns = panels.clamp(1, 4);
        let areas = grid.split_evenly((panels.div_ceil(4).max(1), columns));
        let statistics: Vec<Vec<(f64, f64)>> = (1..=panels).map(|k| self.statistics(k)).collect();
        let y_max = statistics
            .iter()
            .flatten()
            .map(|(m, s)| m + s)
            .fold(self.assembly.u_trig, f64::max)
            * 1.1;
        let n_targets = self.assembly.targets.len();
        let u_trig = self.assembly.u_trig;
        for (k, (area, stats)) in areas.iter().zip(&statistics).enumerate() {
            let below = stats.iter().filter(|(m, _)| *m < u_trig).count();
            let caption = format!(
                "after request {}: {below}/{n_targets} means below u_trig",
                k + 1
            );
            let layout = ChartLayout {
                caption_size: 15,
                margin: 8,
                x_label_area: 35,
                y_label_area: 50,
            };
            let mut chart = chart_on(
                area,
                &caption,
                layout,
                0.5..n_targets as f64 + 0.5,
                0.0..y_max,
            )?;
            let object_label = |x: &f64| {
                if (x - x.round()).abs() < 1e-6 {
                    format!("{}", x.round() as usize)
                } else {
                    String::new()
                }
            };
            let look = MeshLook {
                x_desc: "object",
                y_desc: "u (m)",
                grid: LIGHT_GRID.into(),
                label_size: 12,
                desc_size: 13,
            };
            mesh(&mut chart, look)
                .disable_x_mesh()
                .x_labels(n_targets + 1)
                .x_label_formatter(&object_label)
                .draw()
                .map_err(draw_error)?;
            chart
                .draw_series(stats.iter().enumerate().map(|(i, (mean, _))| {
                    let x = (i + 1) as f64;
                    Rectangle::new(
                        [(x - 0.35, 0.0), (x + 0.35, *mean)],
                        uncertainty_color(*mean, u_trig).mix(0.8).filled(),
                    )
                }))
                .map_err(draw_error)?;
            chart
                .draw_series(stats.iter().enumerate().map(|(i, (mean, std))| {
                    ErrorBar::new_vertical(
                        (i + 1) as f64,
                        (mean - std).max(0.0),
                        *mean,
                        mean + std,
                        BLACK.stroke_width(1),
                        8,
                    )
                }))
                .map_err(draw_error)?;
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.5, u_trig), (n_targets as f64 + 0.5, u_trig)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(draw_error)?;
        }
        Ok(())
    }
}
