//! The MAP fit of the shared hyperparameters ℓ and ρ (decision 2 in [`super`]): the
//! profile log posterior over the evenly spaced fit steps, its analytic gradient, and
//! a projected BFGS in log space.

use std::cell::RefCell;
use std::f64::consts::LN_10;

use faer::{Accum, Mat};
use nalgebra::Vector3;

use super::amplitude::AMPLITUDE_FLOOR;
use super::kernel::NoiseSharing;
use super::kernel::{GpSettings, LinearTerm, UnitKernel, kernel_matrix};
use super::step_noise::{STEP_NOISE_MAX_DEMOS, bridge_profile, profile_objective};
use super::trajectory::{mean_start, task_scale};
use super::{GpError, linalg};
use crate::demonstration::Demonstration;

/// Standard deviation, in natural-log units, of the log-normal priors on the length
/// scales and on the noise-to-signal ratio: a factor e ≈ 2.7 either way is one σ.
pub const PRIOR_LOG_STD: f64 = 1.0;

/// The same for ρ when it scales the bridge-shaped noise ([`NoiseSharing::Bridge`]):
/// a factor e² ≈ 7.4 either way is one σ. Every step's data inform that scale through
/// a shape the teacher's variability has, so the data may set it: on the tuning seeds
/// the fitted ρ followed a 1.7 times wider teacher's bow by 1.0-2.1 times with this
/// prior (docs/design.md §5). Tied to the amplitudes, the noise did not follow it, and
/// a weaker prior there changed nothing.
pub const BRIDGE_PRIOR_LOG_STD: f64 = 2.0;

/// Hard bounds in log space that keep the optimiser away from numerically degenerate
/// kernels: length scales in [1 mm, 100 m], noise ratio in [1e-3, 10] (demonstrations
/// repeatable to better than 0.1 % of their spread are not physical, and the bound
/// keeps the condition number of `K̃` below ~D·10⁶).
const LOG_LENGTH_BOUNDS: (f64, f64) = (-3.0 * LN_10, 2.0 * LN_10);
const LOG_RATIO_BOUNDS: (f64, f64) = (-3.0 * LN_10, LN_10);

/// The longest length scale the fit may take along an axis, as a multiple of the
/// demonstrations' contexts' range along it (but never below the prior median):
/// DiceKriging's default upper bound (Roustant, Ginsbourger & Deville 2012, J. Stat.
/// Softw. 51(1), `covParametersBounds`). A squared exponential much longer than the
/// data's extent is a near-polynomial trend the data cannot tell from one, and with
/// the linear term (decision 6) explaining the trend, the posterior drifts to such
/// lengths and turns confident everywhere inside the contexts' hull (docs/design.md §5).
pub const MAX_LENGTH_PER_RANGE: f64 = 2.0;

/// The data of the hyperparameter objective: contexts and the residuals against the
/// prior mean on the evenly spaced fit steps.
#[derive(Debug, Clone)]
pub(crate) struct FitProblem {
    contexts: Vec<Vector3<f64>>,
    /// D × 3·N_fit residuals `t_{n,a} − μ₀,a`.
    residuals: Mat<f64>,
    n_fit_steps: usize,
    prior_centre: [f64; 4],
    /// Bounds of θ in log space ([`LOG_LENGTH_BOUNDS`] narrowed by
    /// [`MAX_LENGTH_PER_RANGE`], [`LOG_RATIO_BOUNDS`]).
    bounds: [(f64, f64); 4],
    /// The kernel's linear term, held while ℓ and ρ are fitted (decision 6).
    linear: Option<LinearTerm>,
    /// ε at the task's scale (decision 5).
    amplitude_floor: f64,
    /// Outputs (adjacent columns) that share an amplitude.
    group_size: usize,
    /// A noise per step shared by its axes ([`GpSettings::noise_per_step`]), the
    /// model of the posterior up to [`STEP_NOISE_MAX_DEMOS`] demonstrations.
    noise_per_step: bool,
    /// With the bridge-shaped noise, its profile on the fit steps (N_fit).
    bridge: Option<Vec<f64>>,
    /// With a noise per step, the variances of the last evaluation: the next one's
    /// Newton starts there (the optimiser's θ moves little between evaluations).
    warm_variances: RefCell<Vec<f64>>,
}

impl FitProblem {
    pub(crate) fn new(demos: &[Demonstration], settings: &GpSettings) -> FitProblem {
        let n = demos[0].n_samples();
        let n_fit = n.min(settings.max_fit_steps);
        let steps: Vec<usize> = (0..n_fit)
            .map(|j| ((j * (n - 1)) as f64 / (n_fit - 1) as f64).round() as usize)
            .collect();
        let mu = mean_start(demos);
        let scale = task_scale(demos);
        let contexts: Vec<Vector3<f64>> = demos.iter().map(Demonstration::context).collect();
        let prior_centre = settings.prior_kernel(scale).to_log();
        let bounds = std::array::from_fn(|j| match j {
            3 => LOG_RATIO_BOUNDS,
            axis => {
                let (lo, hi) = contexts
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                        (lo.min(c[axis]), hi.max(c[axis]))
                    });
                let longest = (MAX_LENGTH_PER_RANGE * (hi - lo))
                    .ln()
                    .max(prior_centre[axis]);
                (
                    LOG_LENGTH_BOUNDS.0,
                    longest.clamp(LOG_LENGTH_BOUNDS.0, LOG_LENGTH_BOUNDS.1),
                )
            }
        });
        let noise_per_step = settings.noise_per_step() && demos.len() <= STEP_NOISE_MAX_DEMOS;
        let bridge = (noise_per_step && settings.noise == NoiseSharing::Bridge).then(|| {
            let profile = bridge_profile(demos);
            steps.iter().map(|&step| profile[step]).collect()
        });
        FitProblem {
            contexts,
            residuals: Mat::from_fn(demos.len(), 3 * n_fit, |d, col| {
                demos[d].positions()[steps[col / 3]][col % 3] - mu[col % 3]
            }),
            n_fit_steps: n_fit,
            prior_centre,
            bounds,
            linear: settings.linear_term(demos),
            amplitude_floor: AMPLITUDE_FLOOR * scale,
            group_size: settings.sharing.group_size(),
            noise_per_step,
            bridge,
            warm_variances: RefCell::new(Vec::new()),
        }
    }

    /// The standard deviation of θ_j's log-normal prior: [`BRIDGE_PRIOR_LOG_STD`] for
    /// ρ when it scales the bridge, else [`PRIOR_LOG_STD`].
    fn prior_log_std(&self, j: usize) -> f64 {
        if j == 3 && self.bridge.is_some() {
            BRIDGE_PRIOR_LOG_STD
        } else {
            PRIOR_LOG_STD
        }
    }

    /// θ moved into the bounds.
    fn project(&self, theta: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| theta[i].clamp(self.bounds[i].0, self.bounds[i].1))
    }

    /// The negative log posterior in θ = (ln ℓ₁, ln ℓ₂, ln ℓ₃, ln ρ) and its gradient,
    /// or `None` where `K̃` is not positive definite.
    ///
    /// A group of g outputs sharing an amplitude (g = 1 or 3, [`super::AmplitudeSharing`])
    /// has `S = Σ r_mᵀ K̃⁻¹ r_m` over its outputs; with c = g D ε² its log likelihood
    /// plus amplitude prior at `σ̂² = (S + c)/(g D)` is
    /// `−g D/2 − (g D/2) ln σ̂² − (g/2) ln|K̃|`. Summed over the groups, divided by N_fit
    /// and without constants: `J = −(3/2) ln|K̃| − (g D / 2N_fit) Σ_groups ln(S + c)`,
    /// and `∂J/∂θ_j = ½ tr(B ∂K̃/∂θ_j)` with
    /// `B = L⁻ᵀ [(g D/N_fit) β diag(1/(S+c)) βᵀ − 3I] L⁻¹` (each column weighted by its
    /// group's S), β = L⁻¹ R. `∂K̃/∂ln ℓ_j = k_SE ⊙ (Δ_j/ℓ_j)²` (the linear term has no
    /// ℓ), `∂K̃/∂ln ρ = 2ρ² I`.
    /// With a noise per step the data term is [`profile_objective`].
    pub(crate) fn negative_log_posterior(&self, theta: &[f64; 4]) -> Option<(f64, [f64; 4])> {
        let kernel = UnitKernel::from_log(theta, self.linear);
        let (j_data, mut grad) = if self.noise_per_step {
            let mut warm = self.warm_variances.borrow_mut();
            let start = (!warm.is_empty()).then_some(warm.as_slice());
            let (value, gradient, variances) = profile_objective(
                &kernel,
                &self.contexts,
                &self.residuals,
                self.amplitude_floor,
                start,
                self.bridge.as_deref(),
            )?;
            *warm = variances;
            (value, gradient)
        } else {
            self.per_output_objective(&kernel)?
        };
        let mut log_prior = 0.0;
        for j in 0..4 {
            let std = self.prior_log_std(j);
            let var = std * std;
            let dev = theta[j] - self.prior_centre[j];
            log_prior -= dev * dev / (2.0 * var);
            grad[j] -= dev / var;
        }
        let value = -(j_data + log_prior);
        Some((value, grad.map(|g| -g)))
    }

    /// The data term of [`FitProblem::negative_log_posterior`] with a noise per
    /// output, and its gradient.
    fn per_output_objective(&self, kernel: &UnitKernel) -> Option<(f64, [f64; 4])> {
        let d = self.contexts.len();
        let k = kernel_matrix(kernel, &self.contexts);
        let l = linalg::cholesky_of(&k)?;
        let mut beta = self.residuals.clone();
        linalg::solve_lower_in_place(l.as_ref(), beta.as_mut());
        let g = self.group_size;
        let observations = (g * d) as f64;
        let floor = observations * self.amplitude_floor * self.amplitude_floor;
        let n_fit = self.n_fit_steps as f64;
        let mut log_sum = 0.0;
        let mut weighted = beta.clone();
        for group in 0..beta.ncols() / g {
            let columns = group * g..(group + 1) * g;
            let s: f64 = columns
                .clone()
                .map(|col| beta.col_as_slice(col).iter().map(|x| x * x).sum::<f64>())
                .sum();
            log_sum += (s + floor).ln();
            let w = (observations / n_fit) / (s + floor);
            for col in columns {
                for i in 0..d {
                    weighted[(i, col)] *= w;
                }
            }
        }
        let log_det: f64 = (0..d).map(|i| 2.0 * l[(i, i)].ln()).sum();
        let j_data = -1.5 * log_det - observations / (2.0 * n_fit) * log_sum;

        let mut inner = Mat::zeros(d, d);
        linalg::multiply(
            inner.as_mut(),
            Accum::Replace,
            weighted.as_ref(),
            beta.transpose(),
            1.0,
        );
        for i in 0..d {
            inner[(i, i)] -= 3.0;
        }
        linalg::solve_upper_in_place(l.transpose(), inner.as_mut());
        let mut b = inner.transpose().to_owned();
        linalg::solve_upper_in_place(l.transpose(), b.as_mut());

        let mut grad = [0.0; 4];
        for i in 0..d {
            for jj in 0..d {
                let bij = 0.5 * b[(i, jj)];
                let corr = kernel.squared_exponential(&self.contexts[i], &self.contexts[jj]);
                for (axis, g) in grad.iter_mut().take(3).enumerate() {
                    let delta = (self.contexts[i][axis] - self.contexts[jj][axis])
                        / kernel.length_scales[axis];
                    *g += bij * corr * delta * delta;
                }
            }
            grad[3] += b[(i, i)] * kernel.noise_ratio.powi(2);
        }
        Some((j_data, grad))
    }
}

pub(super) fn fit_kernel(
    demos: &[Demonstration],
    settings: &GpSettings,
) -> Result<UnitKernel, GpError> {
    let problem = FitProblem::new(demos, settings);
    let start = problem.prior_centre;
    let theta = maximise_posterior(&problem, start).ok_or(GpError::NotPositiveDefinite {
        index: demos.len() - 1,
    })?;
    Ok(UnitKernel::from_log(&theta, problem.linear))
}

/// Projected BFGS on the 4 log-hyperparameters: a parameter sitting on a bound whose
/// gradient pushes it outward is held (active set), the rest take a quasi-Newton step
/// with a backtracking (Armijo) line search. Hand-written rather than taken from a
/// crate: four parameters need a dense 4×4 inverse-Hessian update of a few lines, the
/// objective dominates the cost, and an optimiser crate (argmin and its math
/// backends) would add compile weight to the FMU for no accuracy gain. Stops when
/// the free gradient or the step in log space is negligible (1e-6: a relative change
/// of the hyperparameters of one part in a million). `None` if the start is
/// infeasible (`K̃` not positive definite).
fn maximise_posterior(problem: &FitProblem, start: [f64; 4]) -> Option<[f64; 4]> {
    const MAX_ITERATIONS: usize = 100;
    const MAX_STEP: f64 = 2.0;
    const TOLERANCE: f64 = 1e-6;
    let identity = || {
        std::array::from_fn::<[f64; 4], 4, _>(|i| {
            std::array::from_fn(|j| f64::from(u8::from(i == j)))
        })
    };
    let dot = |a: &[f64; 4], b: &[f64; 4]| (0..4).map(|i| a[i] * b[i]).sum::<f64>();
    let mut x = problem.project(start);
    let (mut f, mut g) = problem.negative_log_posterior(&x)?;
    let mut h = identity();
    let mut scaled = false;
    for _ in 0..MAX_ITERATIONS {
        let held: [bool; 4] = std::array::from_fn(|i| {
            let (lo, hi) = problem.bounds[i];
            (x[i] <= lo && g[i] > 0.0) || (x[i] >= hi && g[i] < 0.0)
        });
        let free_g: [f64; 4] = std::array::from_fn(|i| if held[i] { 0.0 } else { g[i] });
        if free_g.iter().all(|v| v.abs() < TOLERANCE) {
            break;
        }
        let mut p: [f64; 4] =
            std::array::from_fn(|i| if held[i] { 0.0 } else { -dot(&h[i], &free_g) });
        let mut slope = dot(&p, &g);
        if slope >= 0.0 {
            h = identity();
            p = free_g.map(|v| -v);
            slope = -dot(&free_g, &free_g);
        }
        let longest = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut step = (MAX_STEP / longest).min(1.0);
        let mut accepted = None;
        for _ in 0..40 {
            let candidate = problem.project(std::array::from_fn(|i| x[i] + step * p[i]));
            if let Some((fc, gc)) = problem.negative_log_posterior(&candidate)
                && fc <= f + 1e-4 * step * slope
            {
                accepted = Some((candidate, fc, gc));
                break;
            }
            step *= 0.5;
        }
        let Some((x_new, f_new, g_new)) = accepted else {
            break;
        };
        let s: [f64; 4] = std::array::from_fn(|i| x_new[i] - x[i]);
        let y: [f64; 4] = std::array::from_fn(|i| if held[i] { 0.0 } else { g_new[i] - g[i] });
        x = x_new;
        f = f_new;
        g = g_new;
        let sy = dot(&s, &y);
        if sy > 1e-12 {
            if !scaled {
                // Nocedal & Wright (6.20): scale the initial inverse Hessian to the
                // curvature seen along the first step.
                let gamma = sy / dot(&y, &y);
                h = h.map(|row| row.map(|v| v * gamma));
                scaled = true;
            }
            // H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ
            let rho = 1.0 / sy;
            let hy: [f64; 4] = std::array::from_fn(|i| dot(&h[i], &y));
            let yhy = dot(&y, &hy);
            for i in 0..4 {
                for j in 0..4 {
                    h[i][j] += -rho * (hy[i] * s[j] + s[i] * hy[j])
                        + (rho * rho * yhy + rho) * s[i] * s[j];
                }
            }
        }
        if s.iter().all(|v| v.abs() < TOLERANCE) {
            break;
        }
    }
    Some(x)
}
