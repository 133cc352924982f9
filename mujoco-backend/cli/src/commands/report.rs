//! `gpdmp report`: runs the paper's experiments and the analyses beyond it in MuJoCo
//! with the FMU in the loop, and writes a new report folder.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use gpdmp_cli::demonstrable::demonstrable_goals;
use gpdmp_cli::mujoco_loop::{LOOP_PARAMETERS, MujocoLoop, scene_obstacles, scene_targets};
use gpdmp_cli::schedule;
use gpdmp_experiments::goal_region::GoalRegion;
use gpdmp_experiments::protocol::{
    AssemblySettings, CONDITIONS, ExperimentError, LoopRequest, ModelVariant, PairSource,
    model_variants, run_assembly, run_contextual, run_coverage, run_held_out, run_sensitivity,
    with_first_repeated,
};
use gpdmp_experiments::report::data::{
    AssemblyResult, AssemblyRun, CalibrationPair, ConditionResult, ContextualResult,
    CoverageResult, Execution, ExperimentPolicy, HeldOutRun, Point3, Render, ReportData,
    SeedOutcome, SensitivityRow, Setting, Target,
};
use gpdmp_experiments::report::{ReportOptions, coverage_volumes, write_report};
use gpdmp_models::scenes::{TABLE_FAR_TEST, TABLE_TRAINING};
use gpdmp_sim::artefacts::workspace_dir;
use gpdmp_sim::learner::GpDmpInstance;
use gpdmp_sim::render::render_png;
use gpdmp_sim::scene;
use gpdmp_sim::session::SessionConfig;
use gpdmp_sim::teacher::TeacherSettings;
use time::OffsetDateTime;

use crate::args::{LearnerFmu, parse_length, parse_param};
use crate::draw;
use crate::progress::{Running, bar};

const RENDER_SIZE: (u32, u32) = (960, 720);
/// Where the model's settings came from, for the report: the amplitude treatment, the
/// noise model, the priors and the kernel's linear weight were chosen in closed loop on
/// E1 seeds 1-10 and E2/E3 seeds 1-6 (the weight also on E2/E3 seeds 7-10 and
/// 101-120), the length-scale bound taken from the Kriging literature and checked on
/// the same seeds; the trim threshold from the minimum-jerk profile, not from data.
pub const TUNING_SEEDS: &str = "amplitude treatment, noise model, priors and the kernel's linear weight chosen on E1 seeds 1-10 and E2/E3 seeds 1-6 (the weight also on E2/E3 seeds 7-10 and 101-120), first teacher style, scale 1; the length scales at most twice the contexts' range (DiceKriging's default), checked on the same seeds; the bridge-shaped noise, its scale (a third of the reach) and its prior on E2/E3 seeds 1-6 and 101-120 and E1 seeds 1-10, with the first style's bow and a 2.5 cm bow (--teacher-bow 0.025); the priors scale with the demonstrations' reach (reference 0.45 m, the assembly objects' mean reach); demo.trim_speed = 0.02 from the minimum-jerk speed profile, not fitted; the second teacher style and the scales 0.3 and 0.5 only evaluate";

/// Which parts of the report to run.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// E1, Sec. 4.1: 10 objects, three request policies.
    Assembly,
    /// E2, Sec. 4.2: blocks on a table and on a pole.
    Contextual,
    /// E3, Sec. 4.3: coverage on demand in a free workspace.
    Coverage,
    /// Request counts against u_trig and the hyperparameter treatment.
    Sensitivity,
    /// E1 (most uncertain), E2 and E3 again at task scales 0.3 and 0.5 and with the
    /// second teacher style.
    Conditions,
}

/// Run the paper's three experiments (Sec. 4) in MuJoCo with GpDmp.fmu in the loop,
/// measure what the paper did not (calibration of u, executed movements, sensitivity)
/// and write a report folder (report.md, figures as SVG and PNG, renders, raw data as
/// JSON and CSV). Its path is printed at the end. The same seed gives the same report.
#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    /// Seed of the teacher's variability, the random policy and E3's goals. The
    /// default keeps the reported seeds (11-20) apart from the seeds on which the
    /// model's settings were chosen (see [`TUNING_SEEDS`]).
    #[arg(long, default_value_t = 11)]
    pub seed: u64,
    /// E1 runs per policy; run r starts from object r (the paper: 10).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Uncertainty threshold u_trig, m (the paper: 0.09).
    #[arg(long, default_value_t = 0.09)]
    pub u_trig: f64,
    /// The parts to run, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "assembly,contextual,coverage,sensitivity,conditions"
    )]
    pub only: Vec<Experiment>,
    /// Folder in which the report folder (named by the UTC time) is created [default:
    /// `reports/` of the workspace the gpdmp executable was built in].
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub fmu: LearnerFmu,
    /// E1 request budget per run.
    #[arg(long, default_value_t = 20)]
    pub max_requests: usize,
    /// E1 runs per policy that execute every object in MuJoCo at the end.
    #[arg(long, default_value_t = 1)]
    pub executed_runs: usize,
    /// u_trig values of the sensitivity table, m, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.06,0.09,0.12")]
    pub sensitivity_u_trig: Vec<f64>,
    /// E1 runs (most-uncertain policy) per setting of the sensitivity table.
    #[arg(long, default_value_t = 3)]
    pub sensitivity_runs: usize,
    /// E3: initial demonstrations (the paper: 6).
    #[arg(long, default_value_t = 6)]
    pub initial: usize,
    /// E3: new goals (the paper: 18).
    #[arg(long, default_value_t = 18)]
    pub goals: usize,
    /// Duration of every demonstration and generated movement, s.
    #[arg(long, default_value_t = 4.0)]
    pub duration: f64,
    /// E2 and E3 run at this many seeds, `--seed` and the next ones; the figures show
    /// `--seed`'s run, every seed enters the calibration and the per-seed tables.
    #[arg(long, default_value_t = 10)]
    pub seeds: usize,
    /// Worker threads for the independent runs (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Skip the MuJoCo renders of the scenes.
    #[arg(long)]
    pub no_renders: bool,
    /// Standard deviation (m) of the first teacher style's sideways bow, in every run
    /// it teaches (the scaled conditions scale it): another teacher's variability, to
    /// check on the tuning seeds that a setting holds for it too [default: the style's
    /// own, 0.015].
    #[arg(long, value_parser = parse_length, allow_negative_numbers = true)]
    pub teacher_bow: Option<f64>,
    /// A start value of the learner FMU in every run, NAME=VALUE, repeatable (for
    /// example `gp.noise_std=0.01`, the teacher's repeatability). The report sets
    /// `u_trig`, `policy`, `seed`, `library_path` and `duration` itself, and the
    /// sensitivity table's model variants their own parameters over these.
    #[arg(long = "param", value_parser = parse_param)]
    pub params: Vec<(String, String)>,
    /// The teacher demonstrates the first goal of every run twice (E1: the first
    /// request, the repeat counted as a request; E2: the first training block; E3: the
    /// first initial goal), so that the fit measures the teacher's variability.
    #[arg(long)]
    pub repeat_first: bool,
}

/// The learner parameter the report sets in every session, beside the loop's own
/// ([`LOOP_PARAMETERS`]).
const DURATION: &str = "duration";

impl ReportArgs {
    /// The first `--param` that the report or its loop sets itself.
    fn reserved_parameter(&self) -> Option<&str> {
        self.params
            .iter()
            .map(|(name, _)| name.as_str())
            .find(|name| *name == DURATION || LOOP_PARAMETERS.contains(name))
    }

    /// The teacher of this report's runs, the first or the second style, with
    /// `--duration`; the first style with `--teacher-bow` if given.
    fn teacher(&self, second_style: bool) -> TeacherSettings {
        let style = if second_style {
            TeacherSettings::second_style()
        } else {
            TeacherSettings::default()
        };
        TeacherSettings {
            duration: self.duration,
            bow_std: match self.teacher_bow {
                Some(bow) if !second_style => bow,
                _ => style.bow_std,
            },
            ..style
        }
    }
}

/// `YYYYmmdd-HHMMSS` in UTC, the name of a report folder.
fn utc_stamp(time: OffsetDateTime) -> String {
    let t = time.to_offset(time::UtcOffset::UTC);
    format!(
        "{:04}{:02}{:02}-{:02}{:02}{:02}",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second()
    )
}

struct Runner<'a> {
    args: &'a ReportArgs,
    fmu: PathBuf,
    work: PathBuf,
    session: SessionConfig,
    /// u_trig of these runs: the report's, times the task's scale.
    u_trig: f64,
    /// Appended to the experiments' names in library files ("" for the main runs).
    suffix: String,
}

impl Runner<'_> {
    /// `experiment` named for these runs' library files.
    fn experiment(&self, experiment: &str) -> String {
        format!("{experiment}{}", self.suffix)
    }

    /// Opens `scene` with `seed` and the report's u_trig for `experiment`'s run 0.
    fn open_with(
        &self,
        scene: &str,
        experiment: &str,
        seed: u64,
        policy: ExperimentPolicy,
        model: &ModelVariant,
    ) -> Result<MujocoLoop, ExperimentError> {
        self.open(
            scene,
            &LoopRequest {
                experiment,
                run: 0,
                policy,
                seed,
                u_trig: self.u_trig,
                model,
            },
        )
    }

    fn open(&self, scene: &str, request: &LoopRequest) -> Result<MujocoLoop, ExperimentError> {
        MujocoLoop::new(
            &scene::scene_path(scene),
            &self.fmu,
            &self.work,
            request,
            &self.session,
        )
        .map_err(|e| ExperimentError::Loop {
            during: format!("opening the {scene} scene"),
            source: Box::new(e),
        })
    }
}

/// A picture of a run for the report: its scene with the demonstrations (red) and
/// the executed paths (blue).
struct RenderRequest<'a> {
    scene: &'a str,
    seed: u64,
    policy: ExperimentPolicy,
    demonstrations: &'a [Vec<Point3>],
    executions: &'a [Execution],
    file: &'a str,
    caption: String,
}

impl Runner<'_> {
    /// Renders `request` into `dir`; returns the report's entry for it.
    fn render(&self, request: RenderRequest, model: &ModelVariant, dir: &Path) -> Result<Render> {
        let mut closed_loop =
            self.open_with(request.scene, "render", request.seed, request.policy, model)?;
        let points = |path: &[Point3]| {
            path.iter()
                .map(|&p| nalgebra::Vector3::from(p))
                .collect::<Vec<_>>()
        };
        let paths: Vec<_> = request
            .demonstrations
            .iter()
            .map(|p| draw::demonstration(points(p)))
            .chain(
                request
                    .executions
                    .iter()
                    .map(|e| draw::execution(points(&e.executed))),
            )
            .collect();
        let out = dir.join(request.file);
        render_png(
            closed_loop.session_mut().sim_mut(),
            None,
            &paths,
            &[],
            RENDER_SIZE,
            &out,
        )
        .with_context(|| format!("rendering {}", out.display()))?;
        Ok(Render {
            caption: request.caption,
            file: PathBuf::from(request.file),
        })
    }
}

/// E2 at one seed: the five training blocks taught, every test block attempted.
fn contextual_for_seed(
    context: &Runner,
    seed: u64,
    model: &ModelVariant,
) -> Result<(ContextualResult, Vec<CalibrationPair>)> {
    let mut closed_loop = context.open_with(
        "table",
        &context.experiment("E2"),
        seed,
        ExperimentPolicy::MostUncertain,
        model,
    )?;
    let goals = scene_targets(closed_loop.session());
    let (training, tests): (Vec<Target>, Vec<Target>) = goals
        .into_iter()
        .partition(|t| TABLE_TRAINING.contains(&t.name.as_str()));
    let training = with_first_repeated(training, context.args.repeat_first);
    let far_test = tests.iter().position(|t| t.name == TABLE_FAR_TEST);
    let obstacles = scene_obstacles(closed_loop.session());
    Ok(run_contextual(
        &mut closed_loop,
        &training,
        &tests,
        far_test,
        obstacles,
        context.u_trig,
        PairSource {
            experiment: "E2",
            model: &model.name,
            seed,
            run: 0,
        },
    )?)
}

/// E3 at one seed: its own initial and new goals, each rehearsed to be demonstrable.
fn coverage_for_seed(
    context: &Runner,
    seed: u64,
    model: &ModelVariant,
) -> Result<(CoverageResult, Vec<CalibrationPair>)> {
    let args = context.args;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let initial = with_first_repeated(
        demonstrable_goals(
            "initial",
            args.initial,
            GoalRegion::E3_INITIAL,
            &mut rng,
            &context.session,
        )?,
        args.repeat_first,
    );
    let goals = demonstrable_goals(
        "goal",
        args.goals,
        GoalRegion::E3_QUERIES,
        &mut rng,
        &context.session,
    )?;
    let mut closed_loop = context.open_with(
        "free",
        &context.experiment("E3"),
        seed,
        ExperimentPolicy::MostUncertain,
        model,
    )?;
    Ok(run_coverage(
        &mut closed_loop,
        &initial,
        &goals,
        context.u_trig,
        PairSource {
            experiment: "E3",
            model: &model.name,
            seed,
            run: 0,
        },
    )?)
}

fn contextual_outcome(seed: u64, contextual: &ContextualResult) -> SeedOutcome {
    let flagged: Vec<String> = contextual
        .tests
        .iter()
        .zip(&contextual.predictions)
        .filter(|(_, p)| p.uncertainty >= contextual.u_trig)
        .map(|(t, _)| t.name.clone())
        .collect();
    SeedOutcome {
        experiment: "E2".into(),
        seed,
        executed: contextual.executions.len(),
        requested: flagged.len(),
        flagged,
        volumes: None,
    }
}

fn coverage_outcome(seed: u64, coverage: &CoverageResult) -> Result<SeedOutcome> {
    Ok(SeedOutcome {
        experiment: "E3".into(),
        seed,
        executed: coverage.generalised().count(),
        requested: coverage.added().count(),
        flagged: Vec::new(),
        volumes: Some(
            coverage_volumes(coverage)
                .with_context(|| format!("E3 hull volumes at seed {seed}"))?,
        ),
    })
}

/// The runs of `CONDITIONS[c]`: the task scaled by `scale` about the hand's start and
/// u_trig with it, taught by the first or the second teacher style (docs/design.md §4).
fn condition_runner<'a>(main: &Runner<'a>, scale: f64, second_style: bool) -> Runner<'a> {
    let args = main.args;
    Runner {
        args,
        fmu: main.fmu.clone(),
        work: main.work.clone(),
        session: SessionConfig {
            scene_scale: scale,
            teacher: args.teacher(second_style),
            ..main.session.clone()
        },
        u_trig: args.u_trig * scale,
        suffix: format!("-x{scale}{}", if second_style { "-style2" } else { "" }),
    }
}

/// E1 of a condition: the most-uncertain policy, `--runs` runs, on its scene's goals.
fn condition_assembly(
    context: &Runner,
    model: &ModelVariant,
    on_run: &(dyn Fn(&AssemblyRun) + Sync),
) -> Result<(AssemblyResult, Vec<CalibrationPair>)> {
    let args = context.args;
    let probe = context.open_with(
        "assembly",
        &context.experiment("probe"),
        args.seed,
        ExperimentPolicy::MostUncertain,
        model,
    )?;
    let targets = scene_targets(probe.session());
    drop(probe);
    let new_loop = |request: LoopRequest| context.open("assembly", &request);
    Ok(run_assembly(
        &new_loop,
        &targets,
        &AssemblySettings {
            experiment: context.experiment("E1"),
            u_trig: context.u_trig,
            policies: vec![ExperimentPolicy::MostUncertain],
            runs: args.runs,
            max_requests: args.max_requests,
            runs_with_predictions: 0,
            runs_executed: 0,
            repeat_first: args.repeat_first,
        },
        model,
        args.seed,
        on_run,
    )?)
}

/// Whose runs a job does: the main ones or those of `CONDITIONS[c]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Runs {
    Main,
    Condition(usize),
}

impl Runs {
    /// Index into [`Results`]' per-runs slots: the main runs first, then the conditions.
    fn slot(self) -> usize {
        match self {
            Runs::Main => 0,
            Runs::Condition(c) => 1 + c,
        }
    }
}

/// One independent unit of the report's work. The report is a flat list of these, run
/// at once on rayon's pool (`schedule::run_in_order`); each writes its own slot of
/// [`Results`], which are assembled afterwards in a fixed order, so the output is the
/// same whatever the thread count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Job {
    /// E1 with every policy, then the render of its executed run.
    Assembly,
    /// Fig. 5's run: E1 run 0 (most uncertain) with the screws never candidates.
    HeldOut,
    /// The sensitivity table's E1 runs.
    Sensitivity,
    /// E1 (most uncertain) of `CONDITIONS[c]`.
    ConditionAssembly(usize),
    /// E2 at the k-th seed; the main runs' first seed then renders the table scene.
    Contextual(Runs, usize),
    /// E3 at the k-th seed; the main runs' first seed then renders the free workspace.
    Coverage(Runs, usize),
}

impl Job {
    /// Place in the schedule: longest first, so that the many short ones (E2 seeds) fill
    /// the cores while the last long ones end (CPU per job: docs/design.md §5, "The
    /// report's speed").
    fn rank(self) -> u8 {
        match self {
            Job::Assembly => 0,
            Job::Sensitivity => 1,
            Job::Coverage(..) => 2,
            Job::ConditionAssembly(_) => 3,
            Job::HeldOut => 4,
            Job::Contextual(..) => 5,
        }
    }
}

type Pairs = Vec<CalibrationPair>;
/// One seed of E2: its result (a condition's may fail) and the render of its scene.
type ContextualDone = (Result<(ContextualResult, Pairs)>, Option<Render>);
/// One seed of E3 and the render of its scene.
type CoverageDone = (CoverageResult, Pairs, Option<Render>);
/// A slot per seed.
type PerSeed<T> = Vec<OnceLock<T>>;

/// Every job's result, each in the slot its job sets once.
struct Results {
    assembly: OnceLock<(AssemblyResult, Pairs, Option<Render>)>,
    held_out: OnceLock<HeldOutRun>,
    sensitivity: OnceLock<(Vec<SensitivityRow>, Pairs)>,
    condition_assembly: Vec<OnceLock<(AssemblyResult, Pairs)>>,
    /// Per runs ([`Runs::slot`]) and seed. A condition's E2 may fail: a finding about
    /// the task at that size, kept for the report (the main runs' failure fails it).
    contextual: Vec<PerSeed<ContextualDone>>,
    coverage: Vec<PerSeed<CoverageDone>>,
}

/// `n` empty slots.
fn slots<T>(n: usize) -> Vec<OnceLock<T>> {
    (0..n).map(|_| OnceLock::new()).collect()
}

/// Takes a job's result out of its slot.
fn take<T>(slot: OnceLock<T>) -> Result<T> {
    slot.into_inner().context("a job of the report did not run")
}

/// Sets a job's slot.
fn set<T>(slot: &OnceLock<T>, value: T) -> Result<()> {
    slot.set(value)
        .map_err(|_| anyhow::anyhow!("a job of the report ran twice"))
}

/// What the jobs of one report share.
struct Plan<'a> {
    args: &'a ReportArgs,
    main: Runner<'a>,
    /// One per entry of [`CONDITIONS`].
    conditions: Vec<Runner<'a>>,
    fitted: ModelVariant,
    variants: Vec<ModelVariant>,
    /// The assembly scene's goals (E1 and sensitivity).
    targets: Vec<Target>,
    /// Indices into `targets` of the screws, never candidates in Fig. 5's run.
    fig5_targets: Vec<usize>,
    settings: AssemblySettings,
    seeds: Vec<u64>,
    dir: PathBuf,
    progress: ProgressBar,
    running: Running,
}

impl Plan<'_> {
    fn runner(&self, runs: Runs) -> &Runner<'_> {
        match runs {
            Runs::Main => &self.main,
            Runs::Condition(c) => &self.conditions[c],
        }
    }

    /// What the progress bar shows while `job` runs.
    fn label(&self, job: Job) -> String {
        let of = |runs| match runs {
            Runs::Main => String::new(),
            Runs::Condition(c) => format!(" ({})", CONDITIONS[c].0),
        };
        match job {
            Job::Assembly => "E1, every policy".into(),
            Job::HeldOut => "E1, Fig. 5's run".into(),
            Job::Sensitivity => "E1, sensitivity".into(),
            Job::ConditionAssembly(c) => format!("E1{}", of(Runs::Condition(c))),
            Job::Contextual(runs, k) => format!("E2 seed {}{}", self.seeds[k], of(runs)),
            Job::Coverage(runs, k) => format!("E3 seed {}{}", self.seeds[k], of(runs)),
        }
    }

    fn on_run(&self) -> impl Fn(&AssemblyRun) + Sync + '_ {
        |_| self.progress.inc(1)
    }

    /// Runs `job` and stores its result in `results`.
    fn run_job(&self, job: Job, results: &Results) -> Result<()> {
        let _shown = self.running.start(self.label(job));
        let args = self.args;
        let renders = !args.no_renders;
        let new_assembly_loop = |request: LoopRequest| self.main.open("assembly", &request);
        match job {
            Job::Assembly => {
                let (assembly, pairs) = run_assembly(
                    &new_assembly_loop,
                    &self.targets,
                    &self.settings,
                    &self.fitted,
                    args.seed,
                    &self.on_run(),
                )?;
                let executed = assembly.runs.iter().find(|r| !r.executions.is_empty());
                let render = match executed.filter(|_| renders) {
                    Some(run) => Some(self.render(RenderRequest {
                        scene: "assembly",
                        seed: args.seed,
                        policy: run.policy,
                        demonstrations: &run.demonstrations,
                        executions: &run.executions,
                        file: "render_assembly.png",
                        caption: format!(
                            "Assembly scene: the demonstrations of {} run {} (red) and the executed primitives (blue)",
                            run.policy.label(),
                            run.run
                        ),
                    })?),
                    None => None,
                };
                set(&results.assembly, (assembly, pairs, render))
            }
            Job::HeldOut => {
                let run = run_held_out(
                    &new_assembly_loop,
                    &self.targets,
                    &self.fig5_targets,
                    &self.settings,
                    &self.fitted,
                    args.seed,
                    0,
                )?;
                self.progress.inc(1);
                set(&results.held_out, run)
            }
            Job::Sensitivity => set(
                &results.sensitivity,
                run_sensitivity(
                    &new_assembly_loop,
                    &self.targets,
                    &AssemblySettings {
                        experiment: "sensitivity".into(),
                        runs: args.sensitivity_runs,
                        ..self.settings.clone()
                    },
                    &self.variants,
                    &args.sensitivity_u_trig,
                    args.seed,
                    args.u_trig,
                    &self.on_run(),
                )?,
            ),
            Job::ConditionAssembly(c) => set(
                &results.condition_assembly[c],
                condition_assembly(&self.conditions[c], &self.fitted, &self.on_run())?,
            ),
            Job::Contextual(runs, k) => {
                let seed = self.seeds[k];
                let result = contextual_for_seed(self.runner(runs), seed, &self.fitted);
                self.progress.inc(1);
                let render = match (&result, runs) {
                    (Err(_), Runs::Main) => return result.map(|_| ()),
                    (Ok((contextual, _)), Runs::Main) if k == 0 && renders => {
                        Some(self.render(RenderRequest {
                            scene: "table",
                            seed,
                            policy: ExperimentPolicy::MostUncertain,
                            demonstrations: &contextual.demonstrations,
                            executions: &contextual.executions,
                            file: "render_table.png",
                            caption: "Table scene: demonstrations (red) and executed generalisations (blue)"
                                .into(),
                        })?)
                    }
                    _ => None,
                };
                set(&results.contextual[runs.slot()][k], (result, render))
            }
            Job::Coverage(runs, k) => {
                let seed = self.seeds[k];
                let (coverage, pairs) = coverage_for_seed(self.runner(runs), seed, &self.fitted)?;
                self.progress.inc(1);
                let render = if runs == Runs::Main && k == 0 && renders {
                    let taught: Vec<Vec<Point3>> = coverage
                        .initial
                        .iter()
                        .cloned()
                        .chain(coverage.added().map(|g| g.path.clone()))
                        .collect();
                    Some(self.render(RenderRequest {
                        scene: "free",
                        seed,
                        policy: ExperimentPolicy::MostUncertain,
                        demonstrations: &taught,
                        executions: &coverage.executions,
                        file: "render_free.png",
                        caption: "Free workspace: initial and requested demonstrations (red), confident executions (blue)".into(),
                    })?)
                } else {
                    None
                };
                set(&results.coverage[runs.slot()][k], (coverage, pairs, render))
            }
        }
    }

    /// Renders `request` into the report folder (with the main runs' model).
    fn render(&self, request: RenderRequest) -> Result<Render> {
        let render = self.main.render(request, &self.fitted, &self.dir);
        self.progress.inc(1);
        render
    }
}

/// Runs everything `args` asks for and writes the report; returns its folder.
pub fn run(args: &ReportArgs) -> Result<PathBuf> {
    let fmu = args.fmu.path()?;
    if !(args.u_trig.is_finite() && args.u_trig > 0.0) {
        bail!("--u-trig must be positive, got {}", args.u_trig);
    }
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if let Some(name) = args.reserved_parameter() {
        bail!("--param {name}: the report sets it in every run (see --help)");
    }
    if !args.params.is_empty() {
        // The FMU itself checks the names and values before anything is written.
        GpDmpInstance::load(&fmu, "gpdmp-report-check", &args.params, 0.0)
            .context("the learner FMU refuses --param")?;
    }
    // The global pool can be built once per process; a second report in the same
    // process keeps the first one's thread count.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build_global();
    let began = Instant::now();
    let out = match &args.out {
        Some(out) => out.clone(),
        None => workspace_dir()
            .context("the default report folder")?
            .join("reports"),
    };
    let dir = out.join(utc_stamp(OffsetDateTime::now_utc()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let dir = dir.canonicalize().unwrap_or(dir);
    let work = dir.join("libraries");
    std::fs::create_dir_all(&work)?;
    let context = Runner {
        args,
        fmu,
        work,
        session: SessionConfig {
            seed: args.seed,
            teacher: args.teacher(false),
            parameters: std::iter::once((DURATION.into(), args.duration.to_string()))
                .chain(args.params.iter().cloned())
                .collect(),
            ..SessionConfig::default()
        },
        u_trig: args.u_trig,
        suffix: String::new(),
    };
    let wants = |e: Experiment| args.only.contains(&e);
    let variants = model_variants().to_vec();
    let fitted = variants[0].clone();
    let seeds: Vec<u64> = (0..args.seeds as u64).map(|k| args.seed + k).collect();

    // The flat list of jobs in the report's order, then stable-sorted longest first.
    let mut jobs = Vec::new();
    if wants(Experiment::Assembly) {
        jobs.extend([Job::Assembly, Job::HeldOut]);
    }
    if wants(Experiment::Sensitivity) {
        jobs.push(Job::Sensitivity);
    }
    let every_seed = |runs: Runs, jobs: &mut Vec<Job>, what: fn(Runs, usize) -> Job| {
        jobs.extend((0..seeds.len()).map(|k| what(runs, k)));
    };
    if wants(Experiment::Contextual) {
        every_seed(Runs::Main, &mut jobs, Job::Contextual);
    }
    if wants(Experiment::Coverage) {
        every_seed(Runs::Main, &mut jobs, Job::Coverage);
    }
    if wants(Experiment::Conditions) {
        for c in 0..CONDITIONS.len() {
            jobs.push(Job::ConditionAssembly(c));
            every_seed(Runs::Condition(c), &mut jobs, Job::Contextual);
            every_seed(Runs::Condition(c), &mut jobs, Job::Coverage);
        }
    }
    let e1_runs = |job: &Job| match job {
        Job::Assembly => ExperimentPolicy::ALL.len() * args.runs,
        Job::Sensitivity => variants.len() * args.sensitivity_u_trig.len() * args.sensitivity_runs,
        Job::ConditionAssembly(_) => args.runs,
        Job::HeldOut | Job::Contextual(..) | Job::Coverage(..) => 1,
    };
    // The bar counts E1 runs (Fig. 5's among them), E2 and E3 seeds and renders.
    let renders_total = if args.no_renders {
        0
    } else {
        usize::from(wants(Experiment::Assembly) && args.executed_runs > 0 && args.runs > 0)
            + usize::from(wants(Experiment::Contextual))
            + usize::from(wants(Experiment::Coverage))
    };
    let steps = jobs.iter().map(e1_runs).sum::<usize>() + renders_total;
    let progress = bar(steps as u64, "report");
    let mut data = ReportData {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        seed: args.seed,
        u_trig: args.u_trig,
        settings: vec![
            Setting {
                name: "FMU".into(),
                value: context.fmu.display().to_string(),
            },
            Setting {
                name: "E1 runs per policy".into(),
                value: args.runs.to_string(),
            },
            Setting {
                name: "where the settings come from".into(),
                value: TUNING_SEEDS.into(),
            },
            Setting {
                name: "E2 and E3 seeds".into(),
                value: format!("{}-{}", args.seed, args.seed + args.seeds as u64 - 1),
            },
            Setting {
                name: "E1 request budget".into(),
                value: args.max_requests.to_string(),
            },
            Setting {
                name: "movement duration (s)".into(),
                value: args.duration.to_string(),
            },
            Setting {
                name: "learner parameters set by --param".into(),
                value: if args.params.is_empty() {
                    "none".into()
                } else {
                    let set: Vec<String> = args
                        .params
                        .iter()
                        .map(|(n, v)| format!("{n}={v}"))
                        .collect();
                    set.join(", ")
                },
            },
            Setting {
                name: "first goal demonstrated twice (--repeat-first)".into(),
                value: if args.repeat_first { "yes" } else { "no" }.into(),
            },
            Setting {
                name: "first teacher style's bow (m)".into(),
                value: context.session.teacher.bow_std.to_string(),
            },
            Setting {
                name: "control period (s)".into(),
                value: context.session.control_period.to_string(),
            },
            Setting {
                name: "hyperparameters (main runs)".into(),
                value: fitted.name.clone(),
            },
        ],
        elapsed_s: 0.0,
        assembly: None,
        contextual: None,
        coverage: None,
        calibration: Vec::new(),
        seed_outcomes: Vec::new(),
        sensitivity: Vec::new(),
        renders: Vec::new(),
        conditions: Vec::new(),
    };

    let targets = if wants(Experiment::Assembly) || wants(Experiment::Sensitivity) {
        // The scene's goals are the candidates; a probe session reads them.
        let probe = context.open_with(
            "assembly",
            "probe",
            args.seed,
            ExperimentPolicy::MostUncertain,
            &fitted,
        )?;
        scene_targets(probe.session())
    } else {
        Vec::new()
    };
    let fig5_targets: Vec<usize> = targets
        .iter()
        .enumerate()
        .filter(|(_, t)| t.name.starts_with("screw_"))
        .map(|(i, _)| i)
        .collect();
    let plan = Plan {
        args,
        conditions: CONDITIONS
            .iter()
            .map(|&(_, scale, second_style)| condition_runner(&context, scale, second_style))
            .collect(),
        main: context,
        fitted,
        variants,
        targets,
        fig5_targets: fig5_targets.clone(),
        settings: AssemblySettings {
            experiment: "E1".into(),
            u_trig: args.u_trig,
            policies: ExperimentPolicy::ALL.to_vec(),
            runs: args.runs,
            max_requests: args.max_requests,
            runs_with_predictions: 1,
            runs_executed: args.executed_runs,
            repeat_first: args.repeat_first,
        },
        seeds,
        dir,
        running: Running::new(&progress),
        progress,
    };
    let results = Results {
        assembly: OnceLock::new(),
        held_out: OnceLock::new(),
        sensitivity: OnceLock::new(),
        condition_assembly: slots(CONDITIONS.len()),
        contextual: (0..=CONDITIONS.len()).map(|_| slots(args.seeds)).collect(),
        coverage: (0..=CONDITIONS.len()).map(|_| slots(args.seeds)).collect(),
    };
    jobs.sort_by_key(|job| job.rank());
    schedule::run_in_order(&jobs, |&job| plan.run_job(job, &results))?;

    let Results {
        assembly,
        held_out,
        sensitivity,
        condition_assembly,
        mut contextual,
        mut coverage,
    } = results;
    if wants(Experiment::Assembly) {
        let (mut assembly, pairs, render) = take(assembly)?;
        assembly.held_out = Some(take(held_out)?);
        data.calibration.extend(pairs);
        data.renders.extend(render);
        data.assembly = Some(assembly);
    }
    if wants(Experiment::Sensitivity) {
        let (rows, pairs) = take(sensitivity)?;
        data.sensitivity = rows;
        // The default variant's pairs are already in from E1 when it ran.
        data.calibration.extend(
            pairs
                .into_iter()
                .filter(|p| p.model != plan.fitted.name || !wants(Experiment::Assembly)),
        );
    }
    let main_contextual = std::mem::take(&mut contextual[Runs::Main.slot()]);
    if wants(Experiment::Contextual) {
        for (k, (&seed, slot)) in plan.seeds.iter().zip(main_contextual).enumerate() {
            let (result, render) = take(slot)?;
            let (contextual, pairs) = result?;
            data.calibration.extend(pairs);
            data.seed_outcomes
                .push(contextual_outcome(seed, &contextual));
            // The figures and the render show the first seed's run.
            if k == 0 {
                data.renders.extend(render);
                data.contextual = Some(contextual);
            }
        }
    }
    let main_coverage = std::mem::take(&mut coverage[Runs::Main.slot()]);
    if wants(Experiment::Coverage) {
        for (k, (&seed, slot)) in plan.seeds.iter().zip(main_coverage).enumerate() {
            let (coverage, pairs, render) = take(slot)?;
            data.calibration.extend(pairs);
            data.seed_outcomes.push(coverage_outcome(seed, &coverage)?);
            if k == 0 {
                data.renders.extend(render);
                data.coverage = Some(coverage);
            }
        }
    }
    if wants(Experiment::Conditions) {
        for (c, e1) in condition_assembly.into_iter().enumerate() {
            let (label, scale, second_style) = CONDITIONS[c];
            let runs = Runs::Condition(c);
            let (assembly, mut calibration) = take(e1)?;
            let mut not_run = Vec::new();
            let e2 = std::mem::take(&mut contextual[runs.slot()]);
            for (&seed, slot) in plan.seeds.iter().zip(e2) {
                match take(slot)?.0 {
                    Ok((_, pairs)) => calibration.extend(pairs),
                    Err(e) => not_run.push(format!("E2 at seed {seed}: {e}")),
                }
            }
            for slot in std::mem::take(&mut coverage[runs.slot()]) {
                calibration.extend(take(slot)?.1);
            }
            data.conditions.push(ConditionResult {
                label: label.into(),
                scale,
                teacher_style: if second_style { "second" } else { "first" }.into(),
                u_trig: plan.conditions[c].u_trig,
                e1_requests: assembly.runs.iter().map(|r| r.requests()).collect(),
                e1_all_confident: assembly.runs.iter().filter(|r| r.all_confident).count(),
                calibration,
                not_run,
            });
        }
    }
    plan.progress
        .finish_with_message("experiments done, writing the report");

    data.elapsed_s = began.elapsed().as_secs_f64();
    let options = ReportOptions {
        fig4_run: Some((ExperimentPolicy::MostUncertain, 0)),
        fig5_targets,
        calibration_bins: 8,
    };
    write_report(&plan.dir, &data, &options).context("writing the report")?;
    println!("report written to {}", plan.dir.display());
    Ok(plan.dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        report: ReportArgs,
    }

    fn parsed(args: &[&str]) -> Result<ReportArgs, clap::Error> {
        use clap::Parser;
        Cli::try_parse_from(std::iter::once("report").chain(args.iter().copied()))
            .map(|cli| cli.report)
    }

    #[test]
    fn the_teacher_bow_sets_the_first_style_and_must_be_a_length() {
        let own = TeacherSettings::default();
        let default = parsed(&["--duration", "3"]).unwrap().teacher(false);
        assert_eq!((default.bow_std, default.duration), (own.bow_std, 3.0));
        let args = parsed(&["--teacher-bow", "0.025", "--duration", "3"]).unwrap();
        let wider = args.teacher(false);
        assert_eq!(wider.bow_std, 0.025);
        assert_eq!(wider.lift, own.lift);
        let second = args.teacher(true);
        let second_own = TeacherSettings::second_style();
        assert_eq!((second.bow_std, second.duration), (second_own.bow_std, 3.0));
        for bad in ["-0.01", "nan"] {
            let error = parsed(&["--teacher-bow", bad]).unwrap_err().to_string();
            assert!(error.contains("--teacher-bow"), "{error}");
        }
    }

    #[test]
    fn parameters_the_report_sets_itself_are_refused() {
        let ours = parsed(&["--param", "gp.noise_std=0.01", "--param", "gp.treatment=1"]).unwrap();
        assert_eq!(ours.params[0], ("gp.noise_std".into(), "0.01".into()));
        assert_eq!(ours.reserved_parameter(), None);
        for name in LOOP_PARAMETERS.into_iter().chain([DURATION]) {
            let args = parsed(&[
                "--param",
                "gp.noise_std=0.01",
                "--param",
                &format!("{name}=1"),
            ]);
            assert_eq!(args.unwrap().reserved_parameter(), Some(name));
        }
        assert!(parsed(&["--param", "gp.noise_std"]).is_err());
    }

    #[test]
    fn utc_stamps_name_the_utc_time() {
        let at = |seconds| OffsetDateTime::from_unix_timestamp(seconds).unwrap();
        assert_eq!(utc_stamp(at(0)), "19700101-000000");
        // 2000-02-29 12:34:56 UTC, a leap day.
        assert_eq!(utc_stamp(at(951_827_696)), "20000229-123456");
        // The same instant written in another offset.
        let plus_two = at(951_827_696).to_offset(time::UtcOffset::from_hms(2, 0, 0).unwrap());
        assert_eq!(utc_stamp(plus_two), "20000229-123456");
    }
}
