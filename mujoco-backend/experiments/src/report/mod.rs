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
    /// The E1 run Fig. 5 shows: the first in which none of its targets was
    /// demonstrated (the paper's point), most uncertain first, with `true`; or, when
    /// every run demonstrated one, Fig. 4's run with `false`.
    pub fig5_run: Option<(ExperimentPolicy, usize, bool)>,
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

/// See [`DerivedNumbers::fig5_run`].
fn fig5_run(data: &ReportData, options: &ReportOptions) -> Option<(ExperimentPolicy, usize, bool)> {
    let assembly = data.assembly.as_ref()?;
    if options.fig5_targets.is_empty() {
        return None;
    }
    let untouched = |run: &&data::AssemblyRun| {
        run.steps
            .iter()
            .all(|step| !options.fig5_targets.contains(&step.requested))
    };
    // The paper's policy first, then any other.
    let found = assembly
        .runs_of(ExperimentPolicy::MostUncertain)
        .find(untouched)
        .or_else(|| assembly.runs.iter().find(untouched));
    match found {
        Some(run) => Some((run.policy, run.run, true)),
        None => {
            let (policy, run) = options
                .fig4_run
                .unwrap_or((ExperimentPolicy::MostUncertain, 0));
            Some((policy, run, false))
        }
    }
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
        fig5_run: fig5_run(data, options),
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
        derived.fig5_run.map(|(policy, run, _)| (policy, run)),
        &options.fig5_targets,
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
