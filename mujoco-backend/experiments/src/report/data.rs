//! What the experiments produce, as plain serialisable records.
//!
//! Everything a figure or a table of the report is drawn from lives here, so that
//! `data.json` (the whole [`ReportData`]) and the flat CSV files written by
//! [`write_data_files`] let anyone redraw any figure without rerunning MuJoCo.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::calibration::{IntervalHits, quarter_of};

/// A Cartesian point in the robot's base frame, metres.
pub type Point3 = [f64; 3];

/// A place the hand must reach: an object of a scene (the GP's context, Sec. 3.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    pub name: String,
    pub position: Point3,
}

/// An axis-aligned box obstacle of a scene (a table top, a pole), for drawing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxObstacle {
    pub name: String,
    pub center: Point3,
    pub half_size: Point3,
}

/// The learner's prediction for one context: the GP mean (Eq. 3) and the 1-σ
/// (square root of Eq. 4) per time step and axis, and its uncertainty u (Eq. 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    pub mean: Vec<Point3>,
    pub std: Vec<Point3>,
    pub uncertainty: f64,
    /// Half-widths, in units of `std`, of the central intervals holding a Gaussian's
    /// 1σ and 2σ probability under the predictive distribution actually used (the
    /// Student-t of the marginalised amplitudes: `gpdmp_core::gp::PredictiveShape`).
    pub interval_half_widths: [f64; 2],
}

/// Which demonstration the learner asks for next in an experiment: the FMU's
/// `RequestPolicy` or a baseline the host draws itself (docs/design.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ExperimentPolicy {
    /// The paper's criterion (Sec. 4.1): the most uncertain candidate.
    MostUncertain,
    /// The paper's baseline (Fig. 6b): uniformly random among all objects not yet
    /// demonstrated (drawn by the host from the run's seed).
    UniformRandom,
    /// A variant: uniformly random among the still-uncertain objects (the FMU's
    /// policy 2), which is barely slower than the most uncertain one.
    UniformRandomUncertain,
    /// Ours: the candidate whose demonstration lowers the total uncertainty most.
    ExpectedReduction,
}

impl ExperimentPolicy {
    pub const ALL: [ExperimentPolicy; 4] = [
        ExperimentPolicy::MostUncertain,
        ExperimentPolicy::UniformRandom,
        ExperimentPolicy::UniformRandomUncertain,
        ExperimentPolicy::ExpectedReduction,
    ];

    /// The value of the FMU's `policy` parameter. For the paper's random baseline the
    /// host draws the request itself and the FMU's ranking is not used.
    pub fn fmu_code(self) -> i32 {
        match self {
            ExperimentPolicy::MostUncertain => 1,
            ExperimentPolicy::UniformRandom | ExperimentPolicy::UniformRandomUncertain => 2,
            ExperimentPolicy::ExpectedReduction => 3,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            ExperimentPolicy::MostUncertain => "most uncertain",
            ExperimentPolicy::UniformRandom => "uniform random",
            ExperimentPolicy::UniformRandomUncertain => "uniform random among the uncertain",
            ExperimentPolicy::ExpectedReduction => "greatest expected reduction",
        }
    }

    /// A short name for file names and CSV cells.
    pub fn slug(self) -> &'static str {
        match self {
            ExperimentPolicy::MostUncertain => "most_uncertain",
            ExperimentPolicy::UniformRandom => "uniform_random",
            ExperimentPolicy::UniformRandomUncertain => "uniform_random_uncertain",
            ExperimentPolicy::ExpectedReduction => "expected_reduction",
        }
    }
}

/// A contact between the arm and an obstacle during an execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    pub arm_body: String,
    pub obstacle: String,
    pub time_s: f64,
    pub normal_force_n: f64,
}

/// One movement the FMU executed in MuJoCo, as measured by the host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Execution {
    pub target: String,
    pub goal: Point3,
    /// The hand's path in MuJoCo.
    pub executed: Vec<Point3>,
    /// The teacher's noise-free intended path to the same goal.
    pub intended: Vec<Point3>,
    pub final_error_m: f64,
    /// Largest distance of the executed path from the intended one.
    pub path_deviation_m: f64,
    /// Mean summed axis error against the intended path at equal normalised time,
    /// both trimmed of idle head and tail as the FMU trims recordings (raw).
    pub time_error_m: f64,
    /// The same at equal fractions of arc length (time-aligned).
    pub aligned_error_m: f64,
    pub contacts: Vec<Contact>,
}

/// One demonstration of an assembly run and what the learner predicted after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RequestStep {
    /// Index into [`AssemblyResult::targets`] of the object demonstrated at this step.
    pub requested: usize,
    /// u of every target after this demonstration was added.
    pub uncertainty: Vec<f64>,
    /// Predictions for every target after this demonstration; kept only for the
    /// steps that Fig. 4 draws (empty otherwise, to keep `data.json` small).
    pub predictions: Vec<Prediction>,
}

/// One run of the assembly experiment (Sec. 4.1): from an empty library until all
/// targets are below `u_trig` or the request budget is spent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssemblyRun {
    pub policy: ExperimentPolicy,
    pub run: usize,
    /// The index of the object demonstrated first.
    pub first: usize,
    pub steps: Vec<RequestStep>,
    pub all_confident: bool,
    /// The demonstrations the teacher gave, as the FMU recorded them (hand paths).
    pub demonstrations: Vec<Vec<Point3>>,
    pub executions: Vec<Execution>,
}

impl AssemblyRun {
    pub fn requests(&self) -> usize {
        self.steps.len()
    }

    /// Requests (after the first, random one) that went to a target already below
    /// `u_trig` before it was demonstrated: a policy should never make one.
    pub fn requests_to_confident_targets(&self, u_trig: f64) -> usize {
        self.steps
            .windows(2)
            .filter(|pair| pair[0].uncertainty[pair[1].requested] < u_trig)
            .count()
    }

    /// When `target`'s u fell below `u_trig` in this run.
    pub fn below_threshold(&self, target: usize, u_trig: f64) -> BelowThreshold {
        let u_of = |step: &RequestStep| step.uncertainty.get(target).copied();
        BelowThreshold {
            first_below: self
                .steps
                .iter()
                .position(|step| u_of(step).is_some_and(|u| u < u_trig))
                .map(|k| k + 1),
            last: self.steps.last().and_then(u_of).unwrap_or(f64::INFINITY),
        }
    }

    /// u of every target after `request` demonstrations (1-based); a run that had
    /// already finished keeps its final values, since its library no longer changes.
    pub fn uncertainty_after(&self, request: usize) -> Option<&[f64]> {
        if request == 0 {
            return None;
        }
        self.steps
            .get(request.min(self.steps.len()) - 1)
            .map(|step| step.uncertainty.as_slice())
    }
}

/// E1, the assembly scenario (Sec. 4.1, Figs. 3-6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssemblyResult {
    pub targets: Vec<Target>,
    pub u_trig: f64,
    /// The request budget after which a run stops even if not all confident.
    pub max_requests: usize,
    pub runs: Vec<AssemblyRun>,
    /// Fig. 5's dedicated run, whose policy never saw the held-out targets.
    #[serde(default)]
    pub held_out: Option<HeldOutRun>,
}

/// An E1 run of the most-uncertain policy with some targets (Fig. 5: the screws) left
/// out of the candidates, so that they are never requested, while the u of every
/// target is tracked after each demonstration (Sec. 4.1, Fig. 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldOutRun {
    /// Indices into [`AssemblyResult::targets`] that were never candidates.
    pub held_out: Vec<usize>,
    /// The seed of the run's teacher.
    pub seed: u64,
    /// `first` and every step's `requested` and `uncertainty` index all targets;
    /// `all_confident` is the candidates' (the run's stopping rule).
    pub run: AssemblyRun,
}

/// When a target's u fell below u_trig in a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BelowThreshold {
    /// The first request (1-based) after which u < u_trig; `None`: never.
    pub first_below: Option<usize>,
    /// u after the run's last request.
    pub last: f64,
}

impl BelowThreshold {
    /// Below u_trig after the last request.
    pub fn ends_below(&self, u_trig: f64) -> bool {
        self.last < u_trig
    }
}

impl AssemblyResult {
    pub fn runs_of(&self, policy: ExperimentPolicy) -> impl Iterator<Item = &AssemblyRun> {
        self.runs.iter().filter(move |run| run.policy == policy)
    }
}

/// E2, contextual primitives around a table and a pole (Sec. 4.2, Fig. 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContextualResult {
    pub u_trig: f64,
    pub obstacles: Vec<BoxObstacle>,
    pub training: Vec<Target>,
    pub demonstrations: Vec<Vec<Point3>>,
    pub tests: Vec<Target>,
    /// One prediction per test target.
    pub predictions: Vec<Prediction>,
    /// Index into `tests` of the block the scene places far from the training data.
    pub far_test: Option<usize>,
    pub executions: Vec<Execution>,
}

/// One new goal of the coverage experiment and what the robot did for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverageGoal {
    pub goal: Point3,
    pub uncertainty: f64,
    /// True when u ≥ `u_trig` and a demonstration was requested (Algorithm 1, line 8).
    pub requested: bool,
    /// The generalised trajectory if confident, the added demonstration otherwise.
    pub path: Vec<Point3>,
}

/// E3, increasing coverage on demand (Sec. 4.3, Fig. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverageResult {
    pub u_trig: f64,
    pub initial: Vec<Vec<Point3>>,
    pub goals: Vec<CoverageGoal>,
    pub executions: Vec<Execution>,
}

impl CoverageResult {
    pub fn generalised(&self) -> impl Iterator<Item = &CoverageGoal> {
        self.goals.iter().filter(|goal| !goal.requested)
    }

    pub fn added(&self) -> impl Iterator<Item = &CoverageGoal> {
        self.goals.iter().filter(|goal| goal.requested)
    }
}

/// Convex-hull volumes of the coverage experiment's three trajectory sets (Fig. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoverageVolumes {
    pub initial_m3: f64,
    pub generalised_m3: f64,
    pub added_m3: f64,
}

/// A generalised trajectory's uncertainty beside its true errors, for a target that was
/// not demonstrated yet, against two ground truths (see [`Truth`]): errors as
/// [`super::calibration::trajectory_error`] (raw: equal normalised time, both paths
/// trimmed of idle head and tail) and [`super::calibration::aligned_error`]
/// (time-aligned: equal fractions of arc length), and per-step interval hits.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPair {
    pub experiment: String,
    /// The model variant (e.g. the paper's recipe, or the improved one).
    pub model: String,
    /// The seed of the closed loop (teacher's variability, random policy).
    pub seed: u64,
    /// The run within the experiment (E1: run r starts from object r; else 0).
    pub run: usize,
    pub target: String,
    /// Demonstrations in the library when the prediction was made.
    pub demonstrations: usize,
    pub uncertainty: f64,
    pub confident: bool,
    /// Against the noise-free demonstration's recording: raw error (m).
    pub recorded_error: f64,
    /// Against the noise-free demonstration's recording: time-aligned error (m).
    pub recorded_aligned_error: f64,
    /// (step, axis) errors against the recording within the predictive 1σ-probability
    /// interval.
    pub recorded_within_1sigma: usize,
    /// (step, axis) errors against the recording within the predictive 2σ-probability
    /// interval.
    pub recorded_within_2sigma: usize,
    /// The recording's interval hits by part of the path, at the 1σ and 2σ
    /// probabilities: in each quarter of the steps (q1 starts at the hand's start, q4
    /// ends on the goal) and on each axis ([`CalibrationPair::recorded_hits`]). Flat
    /// fields, so that calibration.csv keeps one column each.
    pub recorded_1sigma_q1: usize,
    pub recorded_1sigma_q2: usize,
    pub recorded_1sigma_q3: usize,
    pub recorded_1sigma_q4: usize,
    pub recorded_2sigma_q1: usize,
    pub recorded_2sigma_q2: usize,
    pub recorded_2sigma_q3: usize,
    pub recorded_2sigma_q4: usize,
    pub recorded_1sigma_x: usize,
    pub recorded_1sigma_y: usize,
    pub recorded_1sigma_z: usize,
    pub recorded_2sigma_x: usize,
    pub recorded_2sigma_y: usize,
    pub recorded_2sigma_z: usize,
    /// Against the teacher's intended path: raw error (m).
    pub intended_error: f64,
    /// Against the teacher's intended path: time-aligned error (m).
    pub intended_aligned_error: f64,
    /// (step, axis) errors against the intended path within the 1σ-probability interval.
    pub intended_within_1sigma: usize,
    /// (step, axis) errors against the intended path within the 2σ-probability interval.
    pub intended_within_2sigma: usize,
    /// (step, axis) errors in all, per truth: 3·N.
    pub components: usize,
    /// The teaching interface's own gap, the noise-free recording against the intended
    /// path at the prediction's N normalised times: mean summed axis distance per step (m).
    pub recording_gap_mean: f64,
    /// The same gap's largest summed axis distance of a step (m).
    pub recording_gap_max: f64,
}

/// The ground truth a prediction is compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Truth {
    /// What the learner would record of the teacher's noise-free demonstration: the
    /// intended motion played through the robot's servos. The learner is trained on
    /// recordings and predicts them, so this is the matched comparison.
    Recorded,
    /// The teacher's noise-free intended path: the recording without the robot's
    /// tracking lag, which no recording shows the learner.
    Intended,
}

impl Truth {
    /// Both, the headline's first.
    pub const BOTH: [Truth; 2] = [Truth::Recorded, Truth::Intended];

    /// How the report names it.
    pub fn label(self) -> &'static str {
        match self {
            Truth::Recorded => "noise-free recording",
            Truth::Intended => "intended path",
        }
    }
}

/// A prediction's errors against one truth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TruthErrors {
    /// Raw error (m).
    pub error: f64,
    /// Time-aligned error (m).
    pub aligned_error: f64,
    pub within_1sigma: usize,
    pub within_2sigma: usize,
}

impl CalibrationPair {
    /// Sets the recording's hits.
    pub fn set_recorded_hits(&mut self, hits: &IntervalHits) {
        [self.recorded_within_1sigma, self.recorded_within_2sigma] = hits.total;
        [self.recorded_1sigma_q1, self.recorded_2sigma_q1] = hits.quarters[0];
        [self.recorded_1sigma_q2, self.recorded_2sigma_q2] = hits.quarters[1];
        [self.recorded_1sigma_q3, self.recorded_2sigma_q3] = hits.quarters[2];
        [self.recorded_1sigma_q4, self.recorded_2sigma_q4] = hits.quarters[3];
        [self.recorded_1sigma_x, self.recorded_2sigma_x] = hits.axes[0];
        [self.recorded_1sigma_y, self.recorded_2sigma_y] = hits.axes[1];
        [self.recorded_1sigma_z, self.recorded_2sigma_z] = hits.axes[2];
    }

    /// The recording's hits, in all, by quarter of the path and by axis.
    pub fn recorded_hits(&self) -> IntervalHits {
        IntervalHits {
            total: [self.recorded_within_1sigma, self.recorded_within_2sigma],
            quarters: [
                [self.recorded_1sigma_q1, self.recorded_2sigma_q1],
                [self.recorded_1sigma_q2, self.recorded_2sigma_q2],
                [self.recorded_1sigma_q3, self.recorded_2sigma_q3],
                [self.recorded_1sigma_q4, self.recorded_2sigma_q4],
            ],
            axes: [
                [self.recorded_1sigma_x, self.recorded_2sigma_x],
                [self.recorded_1sigma_y, self.recorded_2sigma_y],
                [self.recorded_1sigma_z, self.recorded_2sigma_z],
            ],
        }
    }

    /// The (step, axis) errors in each part, in the order of [`IntervalHits::parts`]
    /// (the quarters of the path, [`quarter_of`], then the axes): their denominators.
    pub fn part_components(&self) -> [usize; 7] {
        let n = self.components / 3;
        let mut parts = [n; 7];
        parts[..4].fill(0);
        for step in 0..n {
            parts[quarter_of(step, n)] += 3;
        }
        parts
    }

    /// The errors against `truth`.
    pub fn against(&self, truth: Truth) -> TruthErrors {
        match truth {
            Truth::Recorded => TruthErrors {
                error: self.recorded_error,
                aligned_error: self.recorded_aligned_error,
                within_1sigma: self.recorded_within_1sigma,
                within_2sigma: self.recorded_within_2sigma,
            },
            Truth::Intended => TruthErrors {
                error: self.intended_error,
                aligned_error: self.intended_aligned_error,
                within_1sigma: self.intended_within_1sigma,
                within_2sigma: self.intended_within_2sigma,
            },
        }
    }
}

/// Request counts of the assembly experiment for one setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    pub model: String,
    pub u_trig: f64,
    pub policy: ExperimentPolicy,
    /// Number of requests of each run.
    pub requests: Vec<usize>,
    pub runs_all_confident: usize,
}

/// A named setting of the invocation, for the report's settings table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    pub name: String,
    pub value: String,
}

/// A MuJoCo render of a scene, stored in the report folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Render {
    pub caption: String,
    /// Path relative to the report folder.
    pub file: PathBuf,
}

/// Everything one `gpdmp report` invocation measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportData {
    pub command: String,
    pub seed: u64,
    pub u_trig: f64,
    pub settings: Vec<Setting>,
    pub elapsed_s: f64,
    pub assembly: Option<AssemblyResult>,
    pub contextual: Option<ContextualResult>,
    pub coverage: Option<CoverageResult>,
    pub calibration: Vec<CalibrationPair>,
    /// What E2 and E3 decided at every seed (`contextual` and `coverage` hold the
    /// first seed's run in full, for the figures).
    pub seed_outcomes: Vec<SeedOutcome>,
    pub sensitivity: Vec<SensitivityRow>,
    pub renders: Vec<Render>,
    /// The evaluation repeated at other task sizes and with the second teacher style.
    #[serde(default)]
    pub conditions: Vec<ConditionResult>,
}

/// The evaluation (E1 most uncertain, E2, E3) under one task size and teacher style
/// (docs/design.md §4): nothing of the learner was chosen on these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionResult {
    pub label: String,
    /// The task's scale about the hand's start (scene, goals, teacher's lengths).
    pub scale: f64,
    /// "first" (the one the settings were chosen with) or "second" (evaluation only).
    pub teacher_style: String,
    /// u_trig of this condition: the report's u_trig times the scale.
    pub u_trig: f64,
    /// E1, most-uncertain policy: requests of every run, and how many ended all-confident.
    pub e1_requests: Vec<usize>,
    pub e1_all_confident: usize,
    /// E1, E2 and E3's calibration pairs (experiment names without the condition).
    pub calibration: Vec<CalibrationPair>,
    /// Runs that could not be done under this condition, and why.
    pub not_run: Vec<String>,
}

/// What one seed of E2 or E3 decided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedOutcome {
    pub experiment: String,
    pub seed: u64,
    /// Targets executed with confidence.
    pub executed: usize,
    /// Targets for which the learner asked for a demonstration (E2: flagged uncertain).
    pub requested: usize,
    /// E2: the test blocks flagged uncertain.
    pub flagged: Vec<String>,
    /// E3: the convex-hull volumes of Fig. 8's trajectory sets.
    pub volumes: Option<CoverageVolumes>,
}

#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write JSON to {path}: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("cannot write CSV to {path}: {source}")]
    Csv { path: PathBuf, source: csv::Error },
}

#[derive(Serialize)]
struct UncertaintyRow<'a> {
    policy: &'static str,
    run: usize,
    request: usize,
    requested: &'a str,
    target: &'a str,
    uncertainty_m: f64,
    confident: bool,
}

#[derive(Serialize)]
struct RunRow {
    policy: &'static str,
    run: usize,
    first: String,
    requests: usize,
    all_confident: bool,
    requests_to_confident_targets: usize,
    order: String,
}

#[derive(Serialize)]
struct ExecutionRow<'a> {
    experiment: &'a str,
    run: String,
    target: &'a str,
    goal_x: f64,
    goal_y: f64,
    goal_z: f64,
    final_error_m: f64,
    path_deviation_m: f64,
    time_error_m: f64,
    aligned_error_m: f64,
    contacts: usize,
    max_normal_force_n: f64,
    contact_bodies: String,
}

#[derive(Serialize)]
struct PredictionRow<'a> {
    target: &'a str,
    uncertainty_m: f64,
    confident: bool,
}

#[derive(Serialize)]
struct CoverageRow {
    goal: usize,
    x: f64,
    y: f64,
    z: f64,
    uncertainty_m: f64,
    decision: &'static str,
}

#[derive(Serialize)]
struct SensitivityCsvRow<'a> {
    model: &'a str,
    u_trig_m: f64,
    policy: &'static str,
    runs: usize,
    runs_all_confident: usize,
    requests: String,
}

/// Writes `data.json` (everything) and the flat CSV files into `dir`; returns the
/// paths written, relative to `dir`.
pub fn write_data_files(dir: &Path, data: &ReportData) -> Result<Vec<PathBuf>, DataError> {
    let mut written = vec![write_json(dir, "data.json", data, JsonLayout::Compact)?];

    let mut executions = Vec::new();
    if let Some(assembly) = &data.assembly {
        let name = |index: usize| assembly.targets[index].name.as_str();
        let mut rows = Vec::new();
        for run in &assembly.runs {
            for (step_index, step) in run.steps.iter().enumerate() {
                for (target, &u) in step.uncertainty.iter().enumerate() {
                    rows.push(UncertaintyRow {
                        policy: run.policy.slug(),
                        run: run.run,
                        request: step_index + 1,
                        requested: name(step.requested),
                        target: name(target),
                        uncertainty_m: u,
                        confident: u < assembly.u_trig,
                    });
                }
            }
        }
        written.push(write_csv(dir, "e1_uncertainty.csv", &rows)?);
        let runs: Vec<RunRow> = assembly
            .runs
            .iter()
            .map(|run| RunRow {
                policy: run.policy.slug(),
                run: run.run,
                first: name(run.first).to_owned(),
                requests: run.requests(),
                all_confident: run.all_confident,
                requests_to_confident_targets: run.requests_to_confident_targets(assembly.u_trig),
                order: run
                    .steps
                    .iter()
                    .map(|step| name(step.requested))
                    .collect::<Vec<_>>()
                    .join(";"),
            })
            .collect();
        written.push(write_csv(dir, "e1_runs.csv", &runs)?);
        for run in &assembly.runs {
            let label = format!("{} #{}", run.policy.slug(), run.run);
            executions.extend(
                run.executions
                    .iter()
                    .map(|e| execution_row("E1", &label, e)),
            );
        }
    }
    if let Some(contextual) = &data.contextual {
        let rows: Vec<PredictionRow> = contextual
            .tests
            .iter()
            .zip(&contextual.predictions)
            .map(|(target, prediction)| PredictionRow {
                target: &target.name,
                uncertainty_m: prediction.uncertainty,
                confident: prediction.uncertainty < contextual.u_trig,
            })
            .collect();
        written.push(write_csv(dir, "e2_tests.csv", &rows)?);
        executions.extend(
            contextual
                .executions
                .iter()
                .map(|e| execution_row("E2", "", e)),
        );
    }
    if let Some(coverage) = &data.coverage {
        let rows: Vec<CoverageRow> = coverage
            .goals
            .iter()
            .enumerate()
            .map(|(index, goal)| CoverageRow {
                goal: index + 1,
                x: goal.goal[0],
                y: goal.goal[1],
                z: goal.goal[2],
                uncertainty_m: goal.uncertainty,
                decision: if goal.requested {
                    "requested"
                } else {
                    "executed"
                },
            })
            .collect();
        written.push(write_csv(dir, "e3_goals.csv", &rows)?);
        executions.extend(
            coverage
                .executions
                .iter()
                .map(|e| execution_row("E3", "", e)),
        );
    }
    if !executions.is_empty() {
        written.push(write_csv(dir, "executions.csv", &executions)?);
    }
    if !data.calibration.is_empty() {
        written.push(write_csv(dir, "calibration.csv", &data.calibration)?);
    }
    if !data.sensitivity.is_empty() {
        let rows: Vec<SensitivityCsvRow> = data
            .sensitivity
            .iter()
            .map(|row| SensitivityCsvRow {
                model: &row.model,
                u_trig_m: row.u_trig,
                policy: row.policy.slug(),
                runs: row.requests.len(),
                runs_all_confident: row.runs_all_confident,
                requests: row
                    .requests
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(";"),
            })
            .collect();
        written.push(write_csv(dir, "sensitivity.csv", &rows)?);
    }
    Ok(written)
}

fn execution_row<'a>(experiment: &'a str, run: &str, execution: &'a Execution) -> ExecutionRow<'a> {
    let mut bodies: Vec<&str> = execution
        .contacts
        .iter()
        .map(|c| c.obstacle.as_str())
        .collect();
    bodies.sort_unstable();
    bodies.dedup();
    ExecutionRow {
        experiment,
        run: run.to_owned(),
        target: &execution.target,
        goal_x: execution.goal[0],
        goal_y: execution.goal[1],
        goal_z: execution.goal[2],
        final_error_m: execution.final_error_m,
        path_deviation_m: execution.path_deviation_m,
        time_error_m: execution.time_error_m,
        aligned_error_m: execution.aligned_error_m,
        contacts: execution.contacts.len(),
        max_normal_force_n: execution
            .contacts
            .iter()
            .map(|c| c.normal_force_n)
            .fold(0.0, f64::max),
        contact_bodies: bodies.join(";"),
    }
}

/// Whitespace of a JSON file: compact for the bulky raw data, indented for short summaries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JsonLayout {
    Compact,
    Pretty,
}

/// Writes `value` as `<dir>/<name>`; returns `name`.
pub fn write_json<T: Serialize>(
    dir: &Path,
    name: &str,
    value: &T,
    layout: JsonLayout,
) -> Result<PathBuf, DataError> {
    let path = dir.join(name);
    let file = File::create(&path).map_err(|source| DataError::Io {
        path: path.clone(),
        source,
    })?;
    let writer = BufWriter::new(file);
    match layout {
        JsonLayout::Compact => serde_json::to_writer(writer, value),
        JsonLayout::Pretty => serde_json::to_writer_pretty(writer, value),
    }
    .map_err(|source| DataError::Json { path, source })?;
    Ok(PathBuf::from(name))
}

fn write_csv<T: Serialize>(dir: &Path, name: &str, rows: &[T]) -> Result<PathBuf, DataError> {
    let path = dir.join(name);
    let csv_error = |source| DataError::Csv {
        path: path.clone(),
        source,
    };
    let mut writer = csv::Writer::from_path(&path).map_err(csv_error)?;
    for row in rows {
        writer.serialize(row).map_err(csv_error)?;
    }
    writer.flush().map_err(|source| DataError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(PathBuf::from(name))
}
