//! The report folder of one `gpdmp report` invocation: raw data (JSON, CSV), the
//! paper's figures redrawn (SVG, PNG), derived numbers (hull volumes, calibration)
//! and `report.md` tying them together.

pub mod calibration;
pub mod data;
pub mod figures;
pub mod honesty;
pub mod hull;
pub mod markdown;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use calibration::CalibrationSummary;
use data::{CoverageResult, CoverageVolumes, ExperimentPolicy, ReportData};
use figures::fig5::Fig5Run;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Data(#[from] data::DataError),
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    #[error("hull volume of the {set} trajectories: {source}")]
    Hull {
        set: &'static str,
        source: hull::HullError,
    },
    #[error("calibration of model {model}: {source}")]
    Calibration {
        model: String,
        source: calibration::CalibrationError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Choices about what the figures show.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// The assembly run drawn in Fig. 4 and Fig. 5; `None`: the first run.
    pub fig4_run: Option<(ExperimentPolicy, usize)>,
    /// The targets of Fig. 5 (the paper: the three screws).
    pub fig5_targets: Vec<usize>,
    /// Number of u bins of the calibration table.
    pub calibration_bins: usize,
}

/// The calibration of one model variant against both truths ([`data::Truth`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCalibration {
    pub model: String,
    /// Against the noise-free demonstration's recording.
    pub recorded: CalibrationSummary,
    /// Against the teacher's intended path.
    pub intended: CalibrationSummary,
}

/// Numbers derived from the data, written to `summary.json` and quoted in `report.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DerivedNumbers {
    pub coverage_volumes: Option<CoverageVolumes>,
    /// The E1 run Fig. 5 shows and its targets (see [`Fig5Run::choose`]).
    pub fig5_run: Option<Fig5Run>,
    /// Confident, never-demonstrated, one per (seed, run, target), per experiment.
    pub headlines: Vec<honesty::Headline>,
    /// All predictions of never-demonstrated targets pooled, per model.
    pub calibration: Vec<ModelCalibration>,
}

/// What [`write_report`] wrote, relative to the report folder.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFiles {
    pub markdown: PathBuf,
    pub data: Vec<PathBuf>,
    pub figures: Vec<PathBuf>,
}

/// The convex-hull volumes of Fig. 8's three trajectory sets (Sec. 4.3).
pub fn coverage_volumes(coverage: &CoverageResult) -> Result<CoverageVolumes, ReportError> {
    let volume = |set: &'static str, paths: Vec<&Vec<data::Point3>>| {
        hull::paths_hull_volume(paths).map_err(|source| ReportError::Hull { set, source })
    };
    Ok(CoverageVolumes {
        initial_m3: volume("initial", coverage.initial.iter().collect())?,
        generalised_m3: volume(
            "generalised",
            coverage.generalised().map(|g| &g.path).collect(),
        )?,
        added_m3: volume("added", coverage.added().map(|g| &g.path).collect())?,
    })
}

/// The calibration summary of every model variant in `data`, in order of appearance.
pub fn calibration_by_model(
    data: &ReportData,
    bins: usize,
) -> Result<Vec<ModelCalibration>, ReportError> {
    let mut models: Vec<&str> = Vec::new();
    for pair in &data.calibration {
        if !models.contains(&pair.model.as_str()) {
            models.push(&pair.model);
        }
    }
    models
        .into_iter()
        .map(|model| {
            let pairs: Vec<_> = data
                .calibration
                .iter()
                .filter(|p| p.model == model)
                .cloned()
                .collect();
            let summary = |truth| {
                calibration::summarise(&pairs, truth, data.u_trig, bins).map_err(|source| {
                    ReportError::Calibration {
                        model: model.to_owned(),
                        source,
                    }
                })
            };
            Ok(ModelCalibration {
                model: model.to_owned(),
                recorded: summary(data::Truth::Recorded)?,
                intended: summary(data::Truth::Intended)?,
            })
        })
        .collect()
}

/// Writes the whole report into the existing folder `dir`.
pub fn write_report(
    dir: &Path,
    data: &ReportData,
    options: &ReportOptions,
) -> Result<ReportFiles, ReportError> {
    // The raw data first: it stays even if a derived number cannot be computed.
    let mut data_files = data::write_data_files(dir, data)?;
    let derived = DerivedNumbers {
        coverage_volumes: data.coverage.as_ref().map(coverage_volumes).transpose()?,
        fig5_run: data.assembly.as_ref().and_then(|assembly| {
            Fig5Run::choose(assembly, &options.fig5_targets, options.fig4_run)
        }),
        headlines: honesty::headlines(&data.calibration, data.u_trig),
        calibration: calibration_by_model(data, options.calibration_bins)?,
    };
    data_files.push(data::write_json(
        dir,
        "summary.json",
        &derived,
        data::JsonLayout::Pretty,
    )?);
    let figures = figures::write_figures(
        dir,
        data,
        derived.coverage_volumes,
        options.fig4_run,
        derived.fig5_run.as_ref(),
    )?;
    let markdown_path = dir.join("report.md");
    let text = markdown::render(data, &derived, &figures, &data_files);
    std::fs::write(&markdown_path, text).map_err(|source| ReportError::Io {
        path: markdown_path,
        source,
    })?;
    Ok(ReportFiles {
        markdown: PathBuf::from("report.md"),
        data: data_files,
        figures,
    })
}
