//! The protocols of the paper's three experiments (Sec. 4), written against
//! [`ClosedLoop`]: what a learner coupled with a robot and a teacher must offer. The
//! MuJoCo + FMU session implements it for the real runs; tests can drive the
//! protocols with any other implementation.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::report::calibration::{self, CalibrationError, IntervalHits};
use crate::report::data::{
    AssemblyResult, AssemblyRun, BoxObstacle, CalibrationPair, ContextualResult, CoverageGoal,
    CoverageResult, Execution, ExperimentPolicy, HeldOutRun, Point3, Prediction, RequestStep,
    SensitivityRow, Target, TruthErrors,
};

/// The learner's ranking of its candidate contexts (docs/design.md §3 outputs).
#[derive(Debug, Clone, PartialEq)]
pub struct Ranking {
    /// `candidate_u[k]`: u of every candidate (Eq. 5).
    pub uncertainty: Vec<f64>,
    /// `next_request`, 0-based; `None` when the policy asks for nothing.
    pub next_request: Option<usize>,
    /// `all_confident`.
    pub all_confident: bool,
}

/// What the learner did when asked to reach a target (Algorithm 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt {
    pub uncertainty: f64,
    pub confident: bool,
    /// The learner's Cartesian reference (the DMP rollout, Eq. 6) if it executed.
    pub generalised: Option<Vec<Point3>>,
    /// The executed movement as measured, if it executed.
    pub execution: Option<Execution>,
}

/// A learner coupled with a robot and a teacher, starting from an empty library.
pub trait ClosedLoop {
    type Error: std::error::Error + Send + Sync + 'static;

    /// Sets the candidate contexts that [`ClosedLoop::ranking`] ranks.
    fn set_candidates(&mut self, candidates: &[Target]) -> Result<(), Self::Error>;
    fn ranking(&mut self) -> Result<Ranking, Self::Error>;
    /// The teacher demonstrates `target` through the robot; returns the hand path the
    /// learner recorded.
    fn teach(&mut self, target: &Target) -> Result<Vec<Point3>, Self::Error>;
    /// Raises `execute` for `target`: the learner either executes or requests a
    /// demonstration (which is not given here).
    fn attempt(&mut self, target: &Target) -> Result<Attempt, Self::Error>;
    /// The learner's predicted trajectory distributions (Eq. 2-5) for `targets`.
    fn predict(&mut self, targets: &[Target]) -> Result<Vec<Prediction>, Self::Error>;
    /// The teacher's noise-free intended path to `target` from the start posture, on
    /// the learner's time base: trimmed of idle head and tail as the learner trims a
    /// recording, sampled at the control period.
    fn intended(&mut self, target: &Target) -> Result<Vec<Point3>, Self::Error>;
    /// What the learner would record of the teacher's noise-free demonstration of
    /// `target` from the start posture (the robot's tracking of the intended path
    /// included), trimmed as the learner trims a recording, sampled at the control
    /// period: the quantity its predictions estimate.
    fn noise_free_recording(&mut self, target: &Target) -> Result<Vec<Point3>, Self::Error>;
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("closed loop failed during {during}: {source}")]
    Loop {
        during: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error(
        "{policy:?} run {run}: the learner requested nothing after {step} demonstrations although not all candidates are confident"
    )]
    NoRequest {
        policy: ExperimentPolicy,
        run: usize,
        step: usize,
    },
    #[error("held-out target {index} is not one of the {count} targets")]
    HeldOutTarget { index: usize, count: usize },
    #[error("the learner asked for candidate {index}, but there are only {count}")]
    BadRequest { index: usize, count: usize },
    #[error("the learner returned {got} values for {expected} candidates")]
    WrongCount { expected: usize, got: usize },
    #[error("true error: {0}")]
    Calibration(#[from] CalibrationError),
    #[error("{0} needs at least one target")]
    NoTargets(&'static str),
}

fn step_error<E: std::error::Error + Send + Sync + 'static>(
    during: impl Into<String>,
) -> impl FnOnce(E) -> ExperimentError {
    let during = during.into();
    move |source| ExperimentError::Loop {
        during,
        source: Box::new(source),
    }
}

/// The teacher demonstrates `target` (Algorithm 1, line 8).
fn teach<L: ClosedLoop>(
    closed_loop: &mut L,
    target: &Target,
) -> Result<Vec<Point3>, ExperimentError> {
    closed_loop
        .teach(target)
        .map_err(step_error(format!("teaching {}", target.name)))
}

/// The teacher demonstrates every target in turn.
fn teach_all<L: ClosedLoop>(
    closed_loop: &mut L,
    targets: &[Target],
) -> Result<Vec<Vec<Point3>>, ExperimentError> {
    targets
        .iter()
        .map(|target| teach(closed_loop, target))
        .collect()
}

/// The learner attempts every target in turn (executing the confident ones); the
/// executions that happened. `during` names the step in errors.
fn executions_of<L: ClosedLoop>(
    closed_loop: &mut L,
    targets: &[Target],
    during: &str,
) -> Result<Vec<Execution>, ExperimentError> {
    let mut executions = Vec::new();
    for target in targets {
        let attempt = closed_loop
            .attempt(target)
            .map_err(step_error(format!("{during} {}", target.name)))?;
        executions.extend(attempt.execution);
    }
    Ok(executions)
}

/// A model variant: a name and the FMU parameters that make it (docs/design.md §3).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelVariant {
    pub name: String,
    pub parameters: Vec<(String, String)>,
}

impl ModelVariant {
    /// The name with every run of non-alphanumeric characters as one `_`, for file names.
    pub fn slug(&self) -> String {
        let mut slug = String::new();
        for c in self.name.chars() {
            if c.is_ascii_alphanumeric() {
                slug.push(c.to_ascii_lowercase());
            } else if !slug.ends_with('_') {
                slug.push('_');
            }
        }
        slug.trim_matches('_').to_owned()
    }
}

/// E1 settings (Sec. 4.1).
#[derive(Debug, Clone, PartialEq)]
pub struct AssemblySettings {
    /// Names the runs' library files (e.g. "E1").
    pub experiment: String,
    pub u_trig: f64,
    pub policies: Vec<ExperimentPolicy>,
    /// Runs per policy; run r starts from object r mod n, as in the paper's Fig. 6.
    pub runs: usize,
    /// A run stops after this many requests even if not all are confident.
    pub max_requests: usize,
    /// The first this-many runs of each policy keep their predictions for Fig. 4.
    pub runs_with_predictions: usize,
    /// The first this-many runs of each policy execute every object in the end.
    pub runs_executed: usize,
    /// Every run's first request is demonstrated twice, the second time counted as a
    /// request of its own ([`with_first_repeated`]).
    pub repeat_first: bool,
}

/// `targets` with the first one twice, if `repeat`: the teacher shows the first movement
/// again. Two demonstrations of one goal differ by the teacher's variability alone, so
/// the fit can measure it (the bridge-shaped noise's ρ, docs/design.md §5); at distinct
/// goals it cannot tell that variability from the task's.
pub fn with_first_repeated(mut targets: Vec<Target>, repeat: bool) -> Vec<Target> {
    if repeat && let Some(first) = targets.first().cloned() {
        targets.insert(0, first);
    }
    targets
}

/// Which experiment step a loop is created for (so that each gets a fresh library).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopRequest<'a> {
    /// The experiment and run, for naming the run's library file.
    pub experiment: &'a str,
    pub run: usize,
    pub policy: ExperimentPolicy,
    pub seed: u64,
    pub u_trig: f64,
    pub model: &'a ModelVariant,
}

/// Where a calibration pair comes from.
#[derive(Debug, Clone, Copy)]
pub struct PairSource<'a> {
    pub experiment: &'a str,
    pub model: &'a str,
    pub seed: u64,
    pub run: usize,
}

/// The two ground truths of a target (see [`CalibrationPair`]).
#[derive(Debug, Clone)]
struct Truths {
    recorded: Vec<Point3>,
    intended: Vec<Point3>,
}

fn truths_of<L: ClosedLoop>(
    closed_loop: &mut L,
    target: &Target,
) -> Result<Truths, ExperimentError> {
    Ok(Truths {
        recorded: closed_loop
            .noise_free_recording(target)
            .map_err(step_error(format!(
                "the noise-free recording of {}",
                target.name
            )))?,
        intended: closed_loop
            .intended(target)
            .map_err(step_error(format!("the intended path to {}", target.name)))?,
    })
}

/// A prediction's errors against one truth, given as sampled and `resampled` at the
/// prediction's N normalised times: raw, time-aligned and interval hits (also by part
/// of the path).
fn against(
    prediction: &Prediction,
    truth: &[Point3],
    resampled: &[Point3],
) -> Result<(TruthErrors, IntervalHits), ExperimentError> {
    let hits = calibration::interval_hits(
        &prediction.mean,
        &prediction.std,
        resampled,
        prediction.interval_half_widths,
    )?;
    let errors = TruthErrors {
        error: calibration::trajectory_error(&prediction.mean, resampled)?,
        aligned_error: calibration::aligned_error(&prediction.mean, truth, resampled.len())?,
        within_1sigma: hits.total[0],
        within_2sigma: hits.total[1],
    };
    Ok((errors, hits))
}

/// True error of each prediction whose target was not demonstrated yet, beside its u,
/// against both truths: raw and time-aligned (see [`calibration`]), and how many of its
/// (step, axis) errors fall within the predictive 1σ and 2σ intervals; and the gap
/// between the two truths. `truths` caches them per target index across calls.
#[allow(clippy::too_many_arguments)]
fn calibration_pairs<L: ClosedLoop>(
    closed_loop: &mut L,
    source: PairSource,
    targets: &[Target],
    predictions: &[Prediction],
    demonstrated: &[bool],
    n_demos: usize,
    u_trig: f64,
    truths: &mut Vec<Option<Truths>>,
) -> Result<Vec<CalibrationPair>, ExperimentError> {
    let mut pairs = Vec::new();
    truths.resize(targets.len(), None);
    for (index, (target, prediction)) in targets.iter().zip(predictions).enumerate() {
        if demonstrated[index] {
            continue;
        }
        let truth = match &mut truths[index] {
            Some(truth) => truth,
            empty => empty.insert(truths_of(closed_loop, target)?),
        };
        let n = prediction.mean.len();
        let recorded_n = calibration::resample(&truth.recorded, n)?;
        let intended_n = calibration::resample(&truth.intended, n)?;
        let (recorded, recorded_hits) = against(prediction, &truth.recorded, &recorded_n)?;
        let (intended, _) = against(prediction, &truth.intended, &intended_n)?;
        let (gap_mean, gap_max) = calibration::step_distances(&recorded_n, &intended_n)?;
        let mut pair = CalibrationPair {
            experiment: source.experiment.to_owned(),
            model: source.model.to_owned(),
            seed: source.seed,
            run: source.run,
            target: target.name.clone(),
            demonstrations: n_demos,
            uncertainty: prediction.uncertainty,
            confident: prediction.uncertainty < u_trig,
            recorded_error: recorded.error,
            recorded_aligned_error: recorded.aligned_error,
            intended_error: intended.error,
            intended_aligned_error: intended.aligned_error,
            intended_within_1sigma: intended.within_1sigma,
            intended_within_2sigma: intended.within_2sigma,
            components: 3 * n,
            recording_gap_mean: gap_mean,
            recording_gap_max: gap_max,
            ..CalibrationPair::default()
        };
        pair.set_recorded_hits(&recorded_hits);
        pairs.push(pair);
    }
    Ok(pairs)
}

fn ranking_of<L: ClosedLoop>(
    closed_loop: &mut L,
    count: usize,
) -> Result<Ranking, ExperimentError> {
    let ranking = closed_loop.ranking().map_err(step_error("ranking"))?;
    if ranking.uncertainty.len() != count {
        return Err(ExperimentError::WrongCount {
            expected: count,
            got: ranking.uncertainty.len(),
        });
    }
    if let Some(index) = ranking.next_request.filter(|&i| i >= count) {
        return Err(ExperimentError::BadRequest { index, count });
    }
    Ok(ranking)
}

/// The learner's predictions of `targets`, one each.
fn predictions_of<L: ClosedLoop>(
    closed_loop: &mut L,
    targets: &[Target],
) -> Result<Vec<Prediction>, ExperimentError> {
    let predictions = closed_loop
        .predict(targets)
        .map_err(step_error("predicting"))?;
    if predictions.len() != targets.len() {
        return Err(ExperimentError::WrongCount {
            expected: targets.len(),
            got: predictions.len(),
        });
    }
    Ok(predictions)
}

/// One E1 run: the first object, then the learner's `next_request` until
/// `all_confident` or the budget is spent; calibration pairs of every step.
#[allow(clippy::too_many_arguments)]
pub fn assembly_run<L: ClosedLoop>(
    closed_loop: &mut L,
    targets: &[Target],
    settings: &AssemblySettings,
    policy: ExperimentPolicy,
    source: PairSource,
    keep_predictions: bool,
    execute: bool,
) -> Result<(AssemblyRun, Vec<CalibrationPair>), ExperimentError> {
    let run = source.run;
    if targets.is_empty() {
        return Err(ExperimentError::NoTargets("the assembly experiment"));
    }
    closed_loop
        .set_candidates(targets)
        .map_err(step_error("setting the candidates"))?;
    let first = run % targets.len();
    let mut request = first;
    let mut steps: Vec<RequestStep> = Vec::new();
    let mut demonstrations = Vec::new();
    let mut demonstrated = vec![false; targets.len()];
    let mut pairs = Vec::new();
    let mut truths = Vec::new();
    let mut draw = ChaCha8Rng::seed_from_u64(source.seed);
    let all_confident = loop {
        demonstrations.push(teach(closed_loop, &targets[request])?);
        demonstrated[request] = true;
        let ranking = ranking_of(closed_loop, targets.len())?;
        let predictions = predictions_of(closed_loop, targets)?;
        pairs.extend(calibration_pairs(
            closed_loop,
            source,
            targets,
            &predictions,
            &demonstrated,
            demonstrations.len(),
            settings.u_trig,
            &mut truths,
        )?);
        let finished = ranking.all_confident || steps.len() + 1 >= settings.max_requests;
        // Fig. 4 shows the predictions after one, two and the final number of demonstrations.
        let snapshot = keep_predictions && (steps.len() < 2 || finished);
        steps.push(RequestStep {
            requested: request,
            uncertainty: ranking.uncertainty.clone(),
            predictions: if snapshot { predictions } else { Vec::new() },
        });
        if finished {
            break ranking.all_confident;
        }
        request = match policy {
            // The first request again (`repeat_first`).
            _ if settings.repeat_first && steps.len() == 1 => first,
            // The paper's baseline: uniform among all objects not demonstrated yet,
            // drawn here (the FMU's policy 2 draws among the still-uncertain ones).
            ExperimentPolicy::UniformRandom => {
                let open: Vec<usize> = (0..targets.len()).filter(|&i| !demonstrated[i]).collect();
                if open.is_empty() {
                    return Err(ExperimentError::NoRequest {
                        policy,
                        run,
                        step: steps.len(),
                    });
                }
                open[draw.random_range(0..open.len())]
            }
            _ => ranking.next_request.ok_or(ExperimentError::NoRequest {
                policy,
                run,
                step: steps.len(),
            })?,
        };
    };
    let executions = if execute {
        executions_of(closed_loop, targets, "executing")?
    } else {
        Vec::new()
    };
    Ok((
        AssemblyRun {
            policy,
            run,
            first,
            steps,
            all_confident,
            demonstrations,
            executions,
        },
        pairs,
    ))
}

/// Makes a fresh closed loop for a run; called from several threads at once.
pub type NewLoop<'a, L> = dyn Fn(LoopRequest) -> Result<L, ExperimentError> + Sync + 'a;

/// Fig. 5's run (Sec. 4.1): E1 run `run` of the most-uncertain policy with the targets
/// `held_out` left out of the candidates, so the policy can never request them; the
/// u of every target (held out or not) is predicted after each demonstration from the
/// library as it is then. The run starts from candidate `run` mod the candidates and
/// stops when every candidate is confident or the budget is spent, as E1's runs do.
/// No calibration pairs: the situations are those of E1's own runs.
pub fn run_held_out<L: ClosedLoop>(
    new_loop: &NewLoop<L>,
    targets: &[Target],
    held_out: &[usize],
    settings: &AssemblySettings,
    model: &ModelVariant,
    seed: u64,
    run: usize,
) -> Result<HeldOutRun, ExperimentError> {
    if let Some(&index) = held_out.iter().find(|&&i| i >= targets.len()) {
        return Err(ExperimentError::HeldOutTarget {
            index,
            count: targets.len(),
        });
    }
    // Indices of the candidates among all targets.
    let offered: Vec<usize> = (0..targets.len())
        .filter(|i| !held_out.contains(i))
        .collect();
    if offered.is_empty() {
        return Err(ExperimentError::NoTargets("the held-out run's candidates"));
    }
    let policy = ExperimentPolicy::MostUncertain;
    let experiment = format!("{}-fig5", settings.experiment);
    let mut closed_loop = new_loop(LoopRequest {
        experiment: &experiment,
        run,
        policy,
        seed,
        u_trig: settings.u_trig,
        model,
    })?;
    let candidates: Vec<Target> = offered.iter().map(|&i| targets[i].clone()).collect();
    closed_loop
        .set_candidates(&candidates)
        .map_err(step_error("setting the candidates"))?;
    let first = offered[run % offered.len()];
    let mut request = first;
    let mut steps = Vec::new();
    let mut demonstrations = Vec::new();
    let all_confident = loop {
        demonstrations.push(teach(&mut closed_loop, &targets[request])?);
        let ranking = ranking_of(&mut closed_loop, candidates.len())?;
        let predictions = predictions_of(&mut closed_loop, targets)?;
        steps.push(RequestStep {
            requested: request,
            uncertainty: predictions.iter().map(|p| p.uncertainty).collect(),
            predictions: Vec::new(),
        });
        if ranking.all_confident || steps.len() >= settings.max_requests {
            break ranking.all_confident;
        }
        request = if settings.repeat_first && steps.len() == 1 {
            first
        } else {
            let next = ranking.next_request.ok_or(ExperimentError::NoRequest {
                policy,
                run,
                step: steps.len(),
            })?;
            offered[next]
        };
    };
    Ok(HeldOutRun {
        held_out: held_out.to_vec(),
        seed,
        run: AssemblyRun {
            policy,
            run,
            first,
            steps,
            all_confident,
            demonstrations,
            executions: Vec::new(),
        },
    })
}

/// E1 (Sec. 4.1): every policy, `settings.runs` runs each, a fresh loop per run from
/// `new_loop`; `progress` is called after each run. The runs are independent (own
/// loop, own seed, own library file) and run in parallel on rayon's pool; the results
/// are in (policy, run) order whatever the thread count, so the output is the same
/// with one thread or many.
pub fn run_assembly<L: ClosedLoop>(
    new_loop: &NewLoop<L>,
    targets: &[Target],
    settings: &AssemblySettings,
    model: &ModelVariant,
    seed: u64,
    progress: &(dyn Fn(&AssemblyRun) + Sync),
) -> Result<(AssemblyResult, Vec<CalibrationPair>), ExperimentError> {
    let jobs: Vec<(ExperimentPolicy, usize)> = settings
        .policies
        .iter()
        .flat_map(|&policy| (0..settings.runs).map(move |run| (policy, run)))
        .collect();
    let results = jobs
        .par_iter()
        .map(|&(policy, run)| {
            let run_seed = seed.wrapping_add(run as u64);
            let mut closed_loop = new_loop(LoopRequest {
                experiment: &settings.experiment,
                run,
                policy,
                seed: run_seed,
                u_trig: settings.u_trig,
                model,
            })?;
            let result = assembly_run(
                &mut closed_loop,
                targets,
                settings,
                policy,
                PairSource {
                    experiment: "E1",
                    model: &model.name,
                    seed: run_seed,
                    run,
                },
                run < settings.runs_with_predictions,
                run < settings.runs_executed,
            )?;
            progress(&result.0);
            Ok(result)
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let mut runs = Vec::new();
    let mut pairs = Vec::new();
    for (result, run_pairs) in results {
        // Only the paper's policy feeds the calibration: the others ask for the same
        // kind of predictions and would count the same situations again.
        if result.policy == ExperimentPolicy::MostUncertain {
            pairs.extend(run_pairs);
        }
        runs.push(result);
    }
    Ok((
        AssemblyResult {
            targets: targets.to_vec(),
            u_trig: settings.u_trig,
            max_requests: settings.max_requests,
            runs,
            held_out: None,
        },
        pairs,
    ))
}

/// Request counts of the most-uncertain policy for each model variant and `u_trig`,
/// and the calibration pairs of the runs at `calibrate_at` (the report's u_trig).
#[allow(clippy::too_many_arguments)]
pub fn run_sensitivity<L: ClosedLoop>(
    new_loop: &NewLoop<L>,
    targets: &[Target],
    base: &AssemblySettings,
    models: &[ModelVariant],
    thresholds: &[f64],
    seed: u64,
    calibrate_at: f64,
    progress: &(dyn Fn(&AssemblyRun) + Sync),
) -> Result<(Vec<SensitivityRow>, Vec<CalibrationPair>), ExperimentError> {
    // Every (model, u_trig) in parallel too; results in that order.
    let settings_of: Vec<(&ModelVariant, f64)> = models
        .iter()
        .flat_map(|model| thresholds.iter().map(move |&u_trig| (model, u_trig)))
        .collect();
    let results = settings_of
        .par_iter()
        .map(|&(model, u_trig)| {
            let settings = AssemblySettings {
                experiment: format!("{}-{}-u{u_trig}", base.experiment, model.slug()),
                u_trig,
                policies: vec![ExperimentPolicy::MostUncertain],
                runs_with_predictions: 0,
                runs_executed: 0,
                ..base.clone()
            };
            run_assembly(new_loop, targets, &settings, model, seed, progress)
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let mut rows = Vec::new();
    let mut calibration = Vec::new();
    for (&(model, u_trig), (result, pairs)) in settings_of.iter().zip(results) {
        if u_trig == calibrate_at {
            calibration.extend(pairs);
        }
        rows.push(SensitivityRow {
            model: model.name.clone(),
            u_trig,
            policy: ExperimentPolicy::MostUncertain,
            requests: result.runs.iter().map(AssemblyRun::requests).collect(),
            runs_all_confident: result.runs.iter().filter(|r| r.all_confident).count(),
        });
    }
    Ok((rows, calibration))
}

/// E2 (Sec. 4.2): demonstrations for the training blocks, then an attempt at every
/// test block (executed when confident, never taught).
pub fn run_contextual<L: ClosedLoop>(
    closed_loop: &mut L,
    training: &[Target],
    tests: &[Target],
    far_test: Option<usize>,
    obstacles: Vec<BoxObstacle>,
    u_trig: f64,
    source: PairSource,
) -> Result<(ContextualResult, Vec<CalibrationPair>), ExperimentError> {
    if training.is_empty() || tests.is_empty() {
        return Err(ExperimentError::NoTargets("the contextual experiment"));
    }
    let demonstrations = teach_all(closed_loop, training)?;
    let predictions = predictions_of(closed_loop, tests)?;
    let pairs = calibration_pairs(
        closed_loop,
        source,
        tests,
        &predictions,
        &vec![false; tests.len()],
        training.len(),
        u_trig,
        &mut Vec::new(),
    )?;
    let executions = executions_of(closed_loop, tests, "attempting")?;
    Ok((
        ContextualResult {
            u_trig,
            obstacles,
            training: training.to_vec(),
            demonstrations,
            tests: tests.to_vec(),
            predictions,
            far_test,
            executions,
        },
        pairs,
    ))
}

/// E3 (Sec. 4.3): initial demonstrations, then for each new goal either the learner
/// executes (confident) or the teacher demonstrates it (Algorithm 1, line 8).
pub fn run_coverage<L: ClosedLoop>(
    closed_loop: &mut L,
    initial: &[Target],
    goals: &[Target],
    u_trig: f64,
    source: PairSource,
) -> Result<(CoverageResult, Vec<CalibrationPair>), ExperimentError> {
    if initial.is_empty() || goals.is_empty() {
        return Err(ExperimentError::NoTargets("the coverage experiment"));
    }
    let initial_paths = teach_all(closed_loop, initial)?;
    let mut records = Vec::new();
    let mut executions = Vec::new();
    let mut pairs = Vec::new();
    for goal in goals {
        let predictions = closed_loop
            .predict(std::slice::from_ref(goal))
            .map_err(step_error(format!("predicting {}", goal.name)))?;
        let n_demos = initial.len()
            + records
                .iter()
                .filter(|g: &&CoverageGoal| g.requested)
                .count();
        pairs.extend(calibration_pairs(
            closed_loop,
            source,
            std::slice::from_ref(goal),
            &predictions,
            &[false],
            n_demos,
            u_trig,
            &mut Vec::new(),
        )?);
        let attempt = closed_loop
            .attempt(goal)
            .map_err(step_error(format!("attempting {}", goal.name)))?;
        let (requested, path) = match (attempt.confident, attempt.generalised) {
            (true, Some(path)) => (false, path),
            _ => (true, teach(closed_loop, goal)?),
        };
        executions.extend(attempt.execution);
        records.push(CoverageGoal {
            goal: goal.position,
            uncertainty: attempt.uncertainty,
            requested,
            path,
        });
    }
    Ok((
        CoverageResult {
            u_trig,
            initial: initial_paths,
            goals: records,
            executions,
        },
        pairs,
    ))
}

/// The model variants compared: the FMU's default (fitted hyperparameters, per-step
/// and per-axis amplitudes marginalised: Student-t predictions, a bridge-shaped noise
/// per step), the same fit with
/// plug-in maximum-likelihood amplitudes (the treatment before calibration,
/// `gp.treatment = 1`), the fixed initial hyperparameters (docs/design.md §2,
/// `gp.optimize`), the default with one amplitude shared by the three axes of a step
/// (`gp.amplitude_sharing = 2`), the default with a noise per step and axis rather
/// than per step (`gp.noise_sharing = 1`, the model before the noise was shared), the
/// default with the noise of a step tied to its amplitudes (`gp.noise_sharing = 2`, the
/// model before the bridge), and the default without the kernel's linear term
/// (`gp.linear_weight = 0`, Eq. 1's squared exponential alone, the model before the
/// term).
pub fn model_variants() -> [ModelVariant; 7] {
    let variant = |name: &str, parameters: &[(&str, &str)]| ModelVariant {
        name: name.into(),
        parameters: parameters
            .iter()
            .map(|(k, v)| ((*k).into(), (*v).into()))
            .collect(),
    };
    // The default's fit and treatment, and one more parameter.
    let fitted = |name: &str, changed: (&str, &str)| {
        variant(
            name,
            &[("gp.optimize", "true"), ("gp.treatment", "2"), changed],
        )
    };
    [
        variant(
            "fitted, marginalised amplitudes",
            &[("gp.optimize", "true"), ("gp.treatment", "2")],
        ),
        variant(
            "fitted, plug-in amplitudes",
            &[("gp.optimize", "true"), ("gp.treatment", "1")],
        ),
        variant("fixed hyperparameters", &[("gp.optimize", "false")]),
        fitted(
            "fitted, amplitude shared by a step's axes",
            ("gp.amplitude_sharing", "2"),
        ),
        fitted(
            "fitted, a noise per step and axis",
            ("gp.noise_sharing", "1"),
        ),
        fitted(
            "fitted, a step's noise tied to its amplitudes",
            ("gp.noise_sharing", "2"),
        ),
        fitted(
            "fitted, squared exponential alone",
            ("gp.linear_weight", "0"),
        ),
    ]
}

/// The conditions of the `conditions` part: (label, task scale, second teacher style).
pub const CONDITIONS: [(&str, f64, bool); 3] = [
    ("task x0.3", 0.3, false),
    ("task x0.5", 0.5, false),
    ("second teacher style", 1.0, true),
];
