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
    CoverageVolumes, ExperimentPolicy, Point3, Prediction, Target,
};
use crate::stats;

mod assembly;
mod calibration_plot;
mod fig2;
pub mod fig5;
mod plot;
mod workspace;

use assembly::{PolicyUncertaintyFigure, PredictionsFigure};
use calibration_plot::CalibrationFigure;
use workspace::{ContextualFigure, CoverageFigure};

const FONT: &str = "sans-serif";
const CONFIDENT: RGBColor = RGBColor(31, 90, 200);
const UNCERTAIN: RGBColor = RGBColor(210, 40, 40);
const DEMONSTRATION: RGBColor = RGBColor(60, 60, 60);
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
    #[error("cannot draw {stem}: {source}")]
    Draw {
        stem: String,
        #[source]
        source: DrawError,
    },
    #[error("nothing to draw for {0}")]
    NoData(String),
}

/// A plotters drawing error of any backend, kept as the source of a [`FigureError`].
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct DrawError(Box<dyn std::error::Error + Send + Sync>);

fn draw_error<E: std::error::Error + Send + Sync + 'static>(error: E) -> DrawError {
    DrawError(Box::new(error))
}

/// A plotters backend whose errors can be kept as a source ([`DrawError`]).
trait Backend: DrawingBackend<ErrorType: 'static> {}

impl<B: DrawingBackend<ErrorType: 'static>> Backend for B {}

/// A figure that can be drawn on any plotters backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>;
}

/// Writes `figure` as `<dir>/<stem>.svg` and `.png`; returns both paths relative to `dir`.
fn save(dir: &Path, stem: &str, figure: &impl Figure) -> Result<Vec<PathBuf>, FigureError> {
    let failed = |source: DrawError| FigureError::Draw {
        stem: stem.to_owned(),
        source,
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
fn draw_on_white<DB: Backend>(
    root: DrawingArea<DB, Shift>,
    figure: &impl Figure,
) -> Result<(), DrawError> {
    root.fill(&WHITE).map_err(draw_error)?;
    figure.draw(&root)?;
    root.present().map_err(draw_error)
}

/// Draws every figure the data allows into `dir`; returns the files written
/// (relative to `dir`). `fig4_run` picks the assembly run that Fig. 4 shows, and
/// `fig5_run` the run and targets of Fig. 5 (see [`fig5::Fig5Run::choose`]).
pub fn write_figures(
    dir: &Path,
    data: &super::data::ReportData,
    volumes: Option<CoverageVolumes>,
    fig4_run: Option<(ExperimentPolicy, usize)>,
    fig5_run: Option<&fig5::Fig5Run>,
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
        if let Some(run) = chosen
            && run.steps.iter().any(|s| !s.predictions.is_empty())
        {
            written.extend(save(
                dir,
                "fig4_predictions",
                &PredictionsFigure { assembly, run },
            )?);
            written.extend(fig2::write(dir, assembly, run)?);
        }
        if let Some(choice) = fig5_run {
            written.extend(fig5::write(dir, assembly, choice)?);
        }
        for (policy, letter) in ExperimentPolicy::ALL.into_iter().zip(['a', 'b', 'c', 'd']) {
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
