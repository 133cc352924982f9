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
/// The family that "sans-serif" means in the PNGs (the package `fonts-dejavu-core`,
/// installed by `packaging/setup.sh`).
const SANS_SERIF_FAMILY: &str = "DejaVu Sans";
const CONFIDENT: RGBColor = RGBColor(31, 90, 200);
const UNCERTAIN: RGBColor = RGBColor(210, 40, 40);
const DEMONSTRATION: RGBColor = RGBColor(60, 60, 60);
const EXECUTED: RGBColor = RGBColor(20, 150, 60);
const OBSTACLE: RGBColor = RGBColor(170, 170, 170);
const LIGHT_GRID: RGBColor = RGBColor(245, 245, 245);
/// Colours of series that carry no confident/uncertain meaning: at least one per model
/// variant, which the calibration plot draws side by side.
const SERIES: [RGBColor; 7] = [
    RGBColor(230, 120, 0),
    RGBColor(120, 60, 170),
    RGBColor(0, 140, 140),
    RGBColor(90, 90, 90),
    RGBColor(150, 150, 20),
    RGBColor(200, 50, 120),
    RGBColor(60, 110, 200),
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
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot turn {stem}.svg into a PNG: {reason}")]
    Rasterise { stem: String, reason: String },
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
/// The PNG is the SVG rasterised by resvg, so the two are the same picture (plotters'
/// own bitmap text clips glyphs that reach left of their origin, such as "j").
fn save(dir: &Path, stem: &str, figure: &impl Figure) -> Result<Vec<PathBuf>, FigureError> {
    let mut svg_text = String::new();
    draw_on_white(
        SVGBackend::with_string(&mut svg_text, figure.size()).into_drawing_area(),
        figure,
    )
    .map_err(|source| FigureError::Draw {
        stem: stem.to_owned(),
        source,
    })?;
    let svg = PathBuf::from(format!("{stem}.svg"));
    let png = PathBuf::from(format!("{stem}.png"));
    let write = |path: PathBuf, bytes: &[u8]| {
        std::fs::write(&path, bytes).map_err(|source| FigureError::Write { path, source })
    };
    let png_bytes = rasterise(&svg_text).map_err(|reason| FigureError::Rasterise {
        stem: stem.to_owned(),
        reason,
    })?;
    write(dir.join(&svg), svg_text.as_bytes())?;
    write(dir.join(&png), &png_bytes)?;
    Ok(vec![svg, png])
}

/// The system's fonts, loaded once; plotters writes text as the generic "sans-serif".
fn fonts() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static FONTS: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut fonts = resvg::usvg::fontdb::Database::new();
            fonts.load_system_fonts();
            fonts.set_sans_serif_family(SANS_SERIF_FAMILY);
            std::sync::Arc::new(fonts)
        })
        .clone()
}

/// `svg` as PNG bytes at its own size.
fn rasterise(svg: &str) -> Result<Vec<u8>, String> {
    let options = resvg::usvg::Options {
        fontdb: fonts(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options).map_err(|e| e.to_string())?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| format!("empty size {}x{}", size.width(), size.height()))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(|e| e.to_string())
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

#[cfg(test)]
mod tests {
    use super::{SERIES, rasterise};

    #[test]
    fn every_model_variant_has_a_colour_of_its_own() {
        assert!(SERIES.len() >= crate::protocol::model_variants().len());
    }

    fn inked(text: &str) -> usize {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="60" height="40"><rect width="60" height="40" fill="white"/><text x="20" y="28" font-family="sans-serif" font-size="24">{text}</text></svg>"#
        );
        let png = rasterise(&svg).unwrap();
        let image = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (60, 40));
        image.pixels().filter(|p| p.0[0] < 128).count()
    }

    #[test]
    fn the_png_draws_the_svgs_text_glyph_for_glyph() {
        assert_eq!(inked(""), 0);
        // plotters' bitmap text drew 1 dark pixel of a 12 px "j" against 6 of an "i".
        let (j, i) = (inked("j"), inked("i"));
        assert!(j >= i, "j {j} dark pixels, i {i}");
        assert!(inked("jj") > j);
    }

    #[test]
    fn a_broken_svg_is_an_error() {
        assert!(rasterise("<svg").is_err());
    }
}
