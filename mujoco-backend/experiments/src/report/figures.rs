//! The paper's figures redrawn from the experiments' data, each written as SVG and PNG.
//!
//! Fig. 4 (predictions with 1-σ ellipses), Fig. 5 (the screws' uncertainty), Fig. 6
//! (per-object uncertainty over the runs), Fig. 7 (the table scene), Fig. 8 (coverage
//! with hull volumes) and a calibration plot that the paper does not have.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::calibration::CALIBRATED_RATIO;
use super::data::{
    AssemblyResult, AssemblyRun, BoxObstacle, CalibrationPair, ContextualResult, CoverageResult,
    CoverageVolumes, Point3, Policy, Prediction, Target,
};

pub(super) const FONT: &str = "sans-serif";
pub(super) const CONFIDENT: RGBColor = RGBColor(31, 90, 200);
pub(super) const UNCERTAIN: RGBColor = RGBColor(210, 40, 40);
pub(super) const DEMONSTRATION: RGBColor = RGBColor(60, 60, 60);
const EXECUTED: RGBColor = RGBColor(20, 150, 60);
const OBSTACLE: RGBColor = RGBColor(170, 170, 170);
const LIGHT_GRID: RGBColor = RGBColor(245, 245, 245);
/// Colours of series that carry no confident/uncertain meaning.
const SERIES: [RGBColor; 4] = [
    RGBColor(230, 120, 0),
    RGBColor(120, 60, 170),
    RGBColor(0, 140, 140),
    RGBColor(90, 90, 90),
];
/// Ellipses are drawn every this many time steps along a trajectory.
const ELLIPSE_STRIDE: usize = 10;
/// Fig. 6 shows at most this many request panels.
const MAX_REQUEST_PANELS: usize = 8;

#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("cannot draw {stem}: {message}")]
    Draw { stem: String, message: String },
    #[error("nothing to draw for {0}")]
    NoData(String),
}

/// A figure that can be drawn on any plotters backend.
pub(super) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

pub(super) fn draw_error<E: std::fmt::Display>(error: E) -> String {
    error.to_string()
}

/// Writes `figure` as `<dir>/<stem>.svg` and `.png`; returns both paths relative to `dir`.
pub(super) fn save(
    dir: &Path,
    stem: &str,
    figure: &impl Figure,
) -> Result<Vec<PathBuf>, FigureError> {
    let failed = |message: String| FigureError::Draw {
        stem: stem.to_owned(),
        message,
    };
    let svg = PathBuf::from(format!("{stem}.svg"));
    let png = PathBuf::from(format!("{stem}.png"));
    let svg_path = dir.join(&svg);
    draw_on_white(
        SVGBackend::new(&svg_path, figure.size()).into_drawing_area(),
        figure,
    )
    .map_err(failed)?;
    let png_path = dir.join(&png);
    draw_on_white(
        BitMapBackend::new(&png_path, figure.size()).into_drawing_area(),
        figure,
    )
    .map_err(failed)?;
    Ok(vec![svg, png])
}

/// Draws `figure` on a white `root` and finishes the file.
fn draw_on_white<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &impl Figure,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(draw_error)?;
    figure.draw(&root)?;
    root.present().map_err(draw_error)
}

/// Pixel sizes of a chart's caption font, margin and axis label areas.
#[derive(Debug, Clone, Copy)]
struct ChartLayout {
    caption_size: u32,
    margin: u32,
    x_label_area: u32,
    y_label_area: u32,
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart on `area` with `caption` above it and the given axis ranges.
fn chart_on<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    layout: ChartLayout,
    x_range: Range<f64>,
    y_range: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    ChartBuilder::on(area)
        .caption(caption, (FONT, layout.caption_size))
        .margin(layout.margin)
        .x_label_area_size(layout.x_label_area)
        .y_label_area_size(layout.y_label_area)
        .build_cartesian_2d(x_range, y_range)
        .map_err(draw_error)
}

/// The legend of `chart`'s labelled series: a translucent white box at `position`.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .draw()
        .map_err(draw_error)
}

/// Axis descriptions, the light grid's style and the text sizes of a chart's mesh.
struct MeshLook<'s> {
    x_desc: &'s str,
    y_desc: &'s str,
    grid: ShapeStyle,
    label_size: u32,
    desc_size: u32,
}

/// The mesh of `chart` styled by `look`; the caller adds what is particular and draws it.
fn mesh<'a, 'b, DB: DrawingBackend>(
    chart: &'b mut Chart<'a, DB>,
    look: MeshLook<'_>,
) -> MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(look.x_desc)
        .y_desc(look.y_desc)
        .light_line_style(look.grid)
        .label_style((FONT, look.label_size))
        .axis_desc_style((FONT, look.desc_size));
    mesh
}

/// A view of the workspace: which two axes a 3-D point is projected on.
#[derive(Debug, Clone, Copy)]
enum Plane {
    Xy,
    Xz,
}

impl Plane {
    fn project(self, p: &Point3) -> (f64, f64) {
        match self {
            Plane::Xy => (p[0], p[1]),
            Plane::Xz => (p[0], p[2]),
        }
    }

    fn axis_names(self) -> (&'static str, &'static str) {
        match self {
            Plane::Xy => ("x (m)", "y (m)"),
            Plane::Xz => ("x (m)", "z (m)"),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Plane::Xy => "top view (XY)",
            Plane::Xz => "side view (XZ)",
        }
    }
}

/// Axis ranges that contain `points` with a margin and give both axes the same
/// scale on a plot area of `pixels` (width, height).
fn equal_aspect_ranges(
    points: impl IntoIterator<Item = (f64, f64)>,
    pixels: (u32, u32),
) -> (Range<f64>, Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (-1.0..1.0, -1.0..1.0);
    }
    let margin = 0.05 * (x1 - x0).max(y1 - y0).max(0.1);
    let (w, h) = (x1 - x0 + 2.0 * margin, y1 - y0 + 2.0 * margin);
    let aspect = f64::from(pixels.0.max(1)) / f64::from(pixels.1.max(1));
    let (w, h) = if w / h > aspect {
        (w, w / aspect)
    } else {
        (h * aspect, h)
    };
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (cx - w / 2.0..cx + w / 2.0, cy - h / 2.0..cy + h / 2.0)
}

/// The projected 1-σ ellipse of a prediction at one time step (axis-aligned: the
/// per-axis GPs are independent, Sec. 3.1).
fn ellipse(plane: Plane, mean: &Point3, std: &Point3) -> Vec<(f64, f64)> {
    let (cx, cy) = plane.project(mean);
    let (rx, ry) = plane.project(std);
    (0..=36)
        .map(|k| {
            let angle = f64::from(k) / 36.0 * std::f64::consts::TAU;
            (cx + rx * angle.cos(), cy + ry * angle.sin())
        })
        .collect()
}

/// A tick label with at most two decimals and no "-0".
fn tick_label(value: &f64) -> String {
    let rounded = (value * 100.0).round() / 100.0;
    format!("{}", if rounded == 0.0 { 0.0 } else { rounded })
}

fn uncertainty_color(uncertainty: f64, u_trig: f64) -> RGBColor {
    if uncertainty < u_trig {
        CONFIDENT
    } else {
        UNCERTAIN
    }
}

/// Plot-area pixels of a chart on `area` with the label areas used below.
fn plot_pixels<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> (u32, u32) {
    let (w, h) = area.dim_in_pixel();
    (w.saturating_sub(85), h.saturating_sub(95))
}

/// What one workspace panel shows.
struct WorkspacePanel<'a> {
    title: String,
    plane: Plane,
    demonstrations: Vec<&'a Vec<Point3>>,
    predictions: Vec<&'a Prediction>,
    /// Paths drawn in one colour without ellipses (added demonstrations, executions).
    paths: Vec<(&'a Vec<Point3>, RGBColor, &'static str)>,
    targets: Vec<(&'a Target, RGBColor)>,
    obstacles: &'a [BoxObstacle],
    u_trig: f64,
    /// Points that must fit the panel, so that panels of one figure share ranges.
    extent: &'a [(f64, f64)],
}

impl WorkspacePanel<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (x_range, y_range) =
            equal_aspect_ranges(self.extent.iter().copied(), plot_pixels(area));
        let layout = ChartLayout {
            caption_size: 18,
            margin: 10,
            x_label_area: 40,
            y_label_area: 55,
        };
        let mut chart = chart_on(area, &self.title, layout, x_range, y_range)?;
        let (x_desc, y_desc) = self.plane.axis_names();
        let look = MeshLook {
            x_desc,
            y_desc,
            grid: WHITE.mix(0.0).into(),
            label_size: 13,
            desc_size: 14,
        };
        mesh(&mut chart, look)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(draw_error)?;
        let plane = self.plane;
        for obstacle in self.obstacles {
            let lo = [0, 1, 2].map(|a| obstacle.center[a] - obstacle.half_size[a]);
            let hi = [0, 1, 2].map(|a| obstacle.center[a] + obstacle.half_size[a]);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [plane.project(&lo), plane.project(&hi)],
                    OBSTACLE.mix(0.5).filled(),
                )))
                .map_err(draw_error)?;
        }
        // Demonstrations first, so that the predictions along them stay visible.
        for (index, demonstration) in self.demonstrations.iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(
                    demonstration.iter().map(|p| plane.project(p)),
                    DEMONSTRATION.stroke_width(2),
                ))
                .map_err(draw_error)?;
            if index == 0 {
                series.label("demonstration").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], DEMONSTRATION.stroke_width(2))
                });
            }
        }
        let mut legend_confident = true;
        let mut legend_uncertain = true;
        for prediction in &self.predictions {
            let color = uncertainty_color(prediction.uncertainty, self.u_trig);
            for (mean, std) in prediction
                .mean
                .iter()
                .zip(&prediction.std)
                .step_by(ELLIPSE_STRIDE)
            {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ellipse(plane, mean, std),
                        color.mix(0.35),
                    )))
                    .map_err(draw_error)?;
            }
            let series = chart
                .draw_series(LineSeries::new(
                    prediction.mean.iter().map(|p| plane.project(p)),
                    color.stroke_width(2),
                ))
                .map_err(draw_error)?;
            let confident = prediction.uncertainty < self.u_trig;
            let (unlabelled, relation) = if confident {
                (&mut legend_confident, "<")
            } else {
                (&mut legend_uncertain, "≥")
            };
            if *unlabelled {
                *unlabelled = false;
                series
                    .label(format!(
                        "prediction, u {relation} {:.0} cm (±1σ)",
                        self.u_trig * 100.0
                    ))
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
        }
        let mut labelled: Vec<&str> = Vec::new();
        for (path, color, label) in &self.paths {
            let series = chart
                .draw_series(LineSeries::new(
                    path.iter().map(|p| plane.project(p)),
                    color.stroke_width(2),
                ))
                .map_err(draw_error)?;
            if !labelled.contains(label) {
                labelled.push(label);
                let color = *color;
                series.label(*label).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                });
            }
        }
        for (target, color) in &self.targets {
            let at = plane.project(&target.position);
            chart
                .draw_series(std::iter::once(Cross::new(at, 5, color.stroke_width(2))))
                .map_err(draw_error)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        Ok(())
    }
}

fn extent_of<'a>(
    plane: Plane,
    paths: impl IntoIterator<Item = &'a Vec<Point3>>,
) -> Vec<(f64, f64)> {
    paths
        .into_iter()
        .flatten()
        .map(|p| plane.project(p))
        .collect()
}

fn prediction_extent(plane: Plane, prediction: &Prediction) -> Vec<(f64, f64)> {
    prediction
        .mean
        .iter()
        .zip(&prediction.std)
        .flat_map(|(m, s)| {
            let (cx, cy) = plane.project(m);
            let (rx, ry) = plane.project(s);
            [(cx - rx, cy - ry), (cx + rx, cy + ry)]
        })
        .collect()
}

/// Fig. 4: the predictions for every target after the steps of `run` that kept
/// their predictions, projected on XY with 1-σ ellipses.
struct PredictionsFigure<'a> {
    assembly: &'a AssemblyResult,
    run: &'a AssemblyRun,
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

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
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

/// Fig. 5: the uncertainty of some targets (the paper: the three screws) over the
/// requests of one run, with the threshold.
struct TargetUncertaintyFigure<'a> {
    assembly: &'a AssemblyResult,
    run: &'a AssemblyRun,
    shown: Vec<usize>,
}

impl Figure for TargetUncertaintyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (800, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let steps = &self.run.steps;
        let u_max = steps
            .iter()
            .flat_map(|s| self.shown.iter().map(|&i| s.uncertainty[i]))
            .fold(self.assembly.u_trig, f64::max);
        let order: Vec<&str> = steps
            .iter()
            .map(|s| self.assembly.targets[s.requested].name.as_str())
            .collect();
        let caption = format!(
            "Fig. 5 — uncertainty of {} objects over the requests ({} policy, run {})",
            self.shown.len(),
            self.run.policy.label(),
            self.run.run
        );
        let layout = ChartLayout {
            caption_size: 18,
            margin: 15,
            x_label_area: 50,
            y_label_area: 60,
        };
        let mut chart = chart_on(
            root,
            &caption,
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

/// Mean and standard deviation (population) of `values`.
fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Fig. 6: per object, mean ± std of u over the runs of one policy after each request.
struct PolicyUncertaintyFigure<'a> {
    assembly: &'a AssemblyResult,
    policy: Policy,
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

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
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

/// Fig. 7: demonstrations and generalisations around the table and pole, in a side
/// and a top view, with the executed paths.
struct ContextualFigure<'a> {
    contextual: &'a ContextualResult,
}

impl Figure for ContextualFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 620)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let c = self.contextual;
        let uncertain = c
            .predictions
            .iter()
            .filter(|p| p.uncertainty >= c.u_trig)
            .count();
        let root = root
            .titled(
                &format!(
                    "Fig. 7 — {} demonstrations (black), generalisations to {} test blocks: {uncertain} uncertain (red)",
                    c.demonstrations.len(),
                    c.tests.len()
                ),
                (FONT, 20),
            )
            .map_err(draw_error)?;
        let panels = root.split_evenly((1, 2));
        for (plane, area) in [Plane::Xz, Plane::Xy].into_iter().zip(&panels) {
            let mut extent = extent_of(plane, &c.demonstrations);
            for prediction in &c.predictions {
                extent.extend(prediction_extent(plane, prediction));
            }
            for obstacle in &c.obstacles {
                for sign in [-1.0, 1.0] {
                    let corner =
                        [0, 1, 2].map(|a| obstacle.center[a] + sign * obstacle.half_size[a]);
                    extent.push(plane.project(&corner));
                }
            }
            let panel = WorkspacePanel {
                title: plane.name().to_owned(),
                plane,
                demonstrations: c.demonstrations.iter().collect(),
                predictions: c.predictions.iter().collect(),
                paths: c
                    .executions
                    .iter()
                    .map(|e| (&e.executed, EXECUTED, "executed in MuJoCo"))
                    .collect(),
                targets: c
                    .training
                    .iter()
                    .map(|t| (t, DEMONSTRATION))
                    .chain(
                        c.tests
                            .iter()
                            .zip(&c.predictions)
                            .map(|(t, p)| (t, uncertainty_color(p.uncertainty, c.u_trig))),
                    )
                    .collect(),
                obstacles: &c.obstacles,
                u_trig: c.u_trig,
                extent: &extent,
            };
            panel.draw(area)?;
        }
        Ok(())
    }
}

/// Fig. 8: initial demonstrations, confident generalisations and added
/// demonstrations, in a top and a side view, with their hull volumes.
struct CoverageFigure<'a> {
    coverage: &'a CoverageResult,
    volumes: CoverageVolumes,
}

impl Figure for CoverageFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1500, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let c = self.coverage;
        let generalised: Vec<&Vec<Point3>> = c.generalised().map(|g| &g.path).collect();
        let added: Vec<&Vec<Point3>> = c.added().map(|g| &g.path).collect();
        let root = root
            .titled(
                &format!(
                    "Fig. 8 — coverage on demand: {} new goals, {} executed with confidence, {} demonstrations requested",
                    c.goals.len(),
                    generalised.len(),
                    added.len()
                ),
                (FONT, 22),
            )
            .map_err(draw_error)?;
        let areas = root.split_evenly((2, 3));
        let v = self.volumes;
        let columns: [(String, Vec<&Vec<Point3>>, RGBColor, &'static str); 3] = [
            (
                format!(
                    "(a) initial: {} demos, hull {:.3} m³",
                    c.initial.len(),
                    v.initial_m3
                ),
                c.initial.iter().collect(),
                DEMONSTRATION,
                "initial demonstration",
            ),
            (
                format!(
                    "(b) generalised: {}, hull {:.3} m³",
                    generalised.len(),
                    v.generalised_m3
                ),
                generalised,
                CONFIDENT,
                "confident generalisation",
            ),
            (
                format!(
                    "(c) added: {} demos, hull {:.3} m³",
                    added.len(),
                    v.added_m3
                ),
                added,
                UNCERTAIN,
                "requested demonstration",
            ),
        ];
        for (row, plane) in [Plane::Xy, Plane::Xz].into_iter().enumerate() {
            let extent = extent_of(
                plane,
                c.initial.iter().chain(c.goals.iter().map(|g| &g.path)),
            );
            for (column, (title, paths, color, label)) in columns.iter().enumerate() {
                let panel = WorkspacePanel {
                    title: format!("{title} — {}", plane.name()),
                    plane,
                    demonstrations: Vec::new(),
                    predictions: Vec::new(),
                    paths: paths.iter().map(|p| (*p, *color, *label)).collect(),
                    targets: Vec::new(),
                    obstacles: &[],
                    u_trig: c.u_trig,
                    extent: &extent,
                };
                panel.draw(&areas[row * 3 + column])?;
            }
        }
        Ok(())
    }
}

/// True error against u for every generalised trajectory, per model variant.
struct CalibrationFigure<'a> {
    pairs: &'a [CalibrationPair],
    u_trig: f64,
}

impl Figure for CalibrationFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (820, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let limit = self
            .pairs
            .iter()
            .flat_map(|p| [p.uncertainty, p.true_error])
            .fold(self.u_trig, f64::max)
            * 1.08;
        let layout = ChartLayout {
            caption_size: 20,
            margin: 15,
            x_label_area: 50,
            y_label_area: 65,
        };
        let mut chart = chart_on(
            root,
            "Calibration — true error against predicted uncertainty",
            layout,
            0.0..limit,
            0.0..limit,
        )?;
        let look = MeshLook {
            x_desc: "uncertainty u, Eq. 5 (m)",
            y_desc: "true error vs. intended path (m)",
            grid: LIGHT_GRID.into(),
            label_size: 13,
            desc_size: 15,
        };
        mesh(&mut chart, look).draw().map_err(draw_error)?;
        let grey = RGBColor(110, 110, 110);
        chart
            .draw_series(LineSeries::new(
                [(0.0, 0.0), (limit, limit)],
                grey.stroke_width(1),
            ))
            .map_err(draw_error)?
            .label("error = u")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(1)));
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, 0.0), (limit, limit * CALIBRATED_RATIO)],
                3,
                3,
                grey.stroke_width(2),
            ))
            .map_err(draw_error)?
            .label(format!(
                "calibrated Gaussian: error = {CALIBRATED_RATIO:.2}·u"
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(2)));
        for line in [
            [(self.u_trig, 0.0), (self.u_trig, limit)],
            [(0.0, self.u_trig), (limit, self.u_trig)],
        ] {
            let series = chart
                .draw_series(DashedLineSeries::new(line, 8, 5, BLACK.stroke_width(2)))
                .map_err(draw_error)?;
            if line[0].0 > 0.0 {
                series
                    .label(format!(
                        "u_trig = {:.0} cm (on u and on error)",
                        self.u_trig * 100.0
                    ))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2))
                    });
            }
        }
        let mut models: Vec<&str> = Vec::new();
        for pair in self.pairs {
            if !models.contains(&pair.model.as_str()) {
                models.push(&pair.model);
            }
        }
        for (index, model) in models.iter().enumerate() {
            let color = SERIES[index % SERIES.len()];
            let members: Vec<&CalibrationPair> =
                self.pairs.iter().filter(|p| p.model == *model).collect();
            let beyond = members
                .iter()
                .filter(|p| p.confident && p.true_error > self.u_trig)
                .count();
            let confident = members.iter().filter(|p| p.confident).count();
            chart
                .draw_series(members.iter().map(|p| {
                    Circle::new((p.uncertainty, p.true_error), 4, color.mix(0.7).filled())
                }))
                .map_err(draw_error)?
                .label(format!(
                    "{model}: {} trajectories, {beyond}/{confident} confident ones off by > u_trig",
                    members.len()
                ))
                .legend(move |(x, y)| Circle::new((x + 9, y), 4, color.filled()));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        Ok(())
    }
}

/// Draws every figure the data allows into `dir`; returns the files written
/// (relative to `dir`). `fig4_run` picks the assembly run that Fig. 4 shows, and
/// `fig5_run` the one Fig. 5 shows (`None`: Fig. 4's); `fig5_targets` the targets
/// of Fig. 5 (the paper: the three screws).
pub fn write_figures(
    dir: &Path,
    data: &super::data::ReportData,
    volumes: Option<CoverageVolumes>,
    fig4_run: Option<(Policy, usize)>,
    fig5_run: Option<(Policy, usize)>,
    fig5_targets: &[usize],
) -> Result<Vec<PathBuf>, FigureError> {
    let mut written = Vec::new();
    if let Some(assembly) = &data.assembly {
        let chosen = fig4_run
            .and_then(|(policy, run)| {
                assembly
                    .runs
                    .iter()
                    .find(|r| r.policy == policy && r.run == run)
            })
            .or_else(|| assembly.runs.first());
        if let Some(run) = chosen {
            if run.steps.iter().any(|s| !s.predictions.is_empty()) {
                written.extend(save(
                    dir,
                    "fig4_predictions",
                    &PredictionsFigure { assembly, run },
                )?);
                written.extend(super::fig2::write(dir, assembly, run)?);
            }
            let run = fig5_run
                .and_then(|(policy, number)| {
                    assembly
                        .runs
                        .iter()
                        .find(|r| r.policy == policy && r.run == number)
                })
                .unwrap_or(run);
            if !fig5_targets.is_empty() && !run.steps.is_empty() {
                if let Some(&bad) = fig5_targets.iter().find(|&&t| t >= assembly.targets.len()) {
                    return Err(FigureError::NoData(format!("Fig. 5 target {bad}")));
                }
                written.extend(save(
                    dir,
                    "fig5_screws_uncertainty",
                    &TargetUncertaintyFigure {
                        assembly,
                        run,
                        shown: fig5_targets.to_vec(),
                    },
                )?);
            }
        }
        for (policy, letter) in Policy::ALL.into_iter().zip(['a', 'b', 'c', 'd']) {
            if assembly.runs_of(policy).any(|r| !r.steps.is_empty()) {
                written.extend(save(
                    dir,
                    &format!("fig6{letter}_{}", policy.slug()),
                    &PolicyUncertaintyFigure { assembly, policy },
                )?);
            }
        }
    }
    if let Some(contextual) = &data.contextual {
        written.extend(save(
            dir,
            "fig7_contextual",
            &ContextualFigure { contextual },
        )?);
    }
    if let (Some(coverage), Some(volumes)) = (&data.coverage, volumes) {
        written.extend(save(
            dir,
            "fig8_coverage",
            &CoverageFigure { coverage, volumes },
        )?);
    }
    if !data.calibration.is_empty() {
        written.extend(save(
            dir,
            "calibration",
            &CalibrationFigure {
                pairs: &data.calibration,
                u_trig: data.u_trig,
            },
        )?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_aspect_ranges_contain_the_points_at_one_scale() {
        let points = [(0.0, 0.0), (1.0, 0.2)];
        let (x, y) = equal_aspect_ranges(points, (400, 200));
        assert!(x.start < 0.0 && x.end > 1.0);
        assert!(y.start < 0.0 && y.end > 0.2);
        let x_scale = (x.end - x.start) / 400.0;
        let y_scale = (y.end - y.start) / 200.0;
        assert!((x_scale - y_scale).abs() < 1e-12);
    }

    #[test]
    fn ellipse_has_the_projected_radii() {
        let points = ellipse(Plane::Xz, &[1.0, 2.0, 3.0], &[0.1, 0.5, 0.2]);
        let x_max = points.iter().map(|p| p.0).fold(f64::MIN, f64::max);
        let y_min = points.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert!((x_max - 1.1).abs() < 1e-12);
        assert!((y_min - 2.8).abs() < 1e-9);
    }

    #[test]
    fn mean_std_is_the_population_statistic() {
        let (mean, std) = mean_std(&[1.0, 3.0]);
        assert_eq!((mean, std), (2.0, 1.0));
    }
}
