//! Gaussian processes per time step and axis (paper, Sec. 3.1, Eq. 1-4).
//!
//! For every time step `n` and axis `a` a GP maps the 3-D context (the final hand
//! position) to the hand position at step `n`. All 3·N GPs share the inputs (the D
//! demonstrations' contexts) and, by design, the *shape* of their covariance:
//!
//! `cov(t_{n,a}(x_i), t_{n,a}(x_j)) = σ²_{n,a} · K̃_ij`, with the unit-amplitude kernel
//! `K̃_ij = exp(-½ (x_i - x_j)ᵀ W (x_i - x_j)) + ρ² δ_ij` (Eq. 1 with σ_f = 1),
//! `W = diag(1/ℓ²)` (ARD length scales) and ρ the noise-to-signal ratio.
//!
//! **Decision 1 — shared hyperparameters, per-output amplitudes.** The length scales ℓ
//! and the ratio ρ are shared by all steps and axes, so ONE Cholesky factor `L` of the
//! D×D matrix `K̃` serves all 3·N outputs, and the posterior variance of every output
//! is its amplitude times one number per context: `σ²_{n,a}(x*) = σ²_{n,a} (1 - vᵀv)`,
//! `v = L⁻¹ k̃(X, x*)` (Eq. 4). Only the amplitudes σ²_{n,a} differ between outputs. With
//! [`GpSettings::optimize`] they take, in closed form, their maximum-likelihood value
//! given ℓ and ρ plus a floor: `σ̂²_{n,a} = r_{n,a}ᵀ K̃⁻¹ r_{n,a} / D + ε²` (`r` are the
//! residuals against the prior mean, ε = [`AMPLITUDE_FLOOR`]). That is exactly the
//! maximiser of the likelihood times the prior `p(σ²) ∝ exp(−D ε² / (2σ²))`; the floor
//! keeps outputs with zero residual — every demonstration's start — well defined.
//! Sharing ℓ and ρ across time steps is what keeps the mean trajectories smooth:
//! per-step hyperparameters were measured to give jagged means (docs/design.md §5). The
//! noise is `ρ σ_{n,a}`: demonstrations are equally reproducible relative to how much
//! the outputs vary.
//!
//! **Decision 2 — fitting.** ℓ and ρ maximise the log posterior with the amplitudes at
//! their maximising values (a profile over σ²), summed over the outputs and divided
//! by N, plus log-normal priors centred on [`GpSettings::initial`] (MAP). Dividing by
//! N: the N time steps are a resampling of one continuous movement, not N independent
//! observations, and counting them N-fold would let the resampling resolution
//! overwhelm the priors. The priors make the fit well posed with one or two
//! demonstrations (with one, the data say nothing about ℓ and the fit returns the
//! prior median). The objective is evaluated on at most [`GpSettings::max_fit_steps`]
//! time steps evenly spaced along the trajectory — a quadrature of the same per-step
//! mean — which bounds the cost for large N. The gradient is analytic; the optimiser
//! is a small projected BFGS in log space (4 parameters, `maximise_posterior`).
//!
//! **Decision 3 — the prior mean** is constant: the mean START position of the
//! demonstrations (the robot's home hand position). This is the paper's zero mean
//! written in a frame at the hand's start: far from the data the prediction falls
//! back to "stay at the start", so the residuals — and hence the ML amplitudes — grow
//! along the reach, and one demonstration already gives a large uncertainty far from
//! its context (Fig. 4a). It does not depend on where the robot frame's origin is
//! (a zero mean in the robot frame does), and unlike a per-step empirical mean it
//! does not collapse the uncertainty to zero with a single demonstration.
//!
//! **Decision 4 — the amplitudes' uncertainty** ([`GpSettings::treatment`], FMU
//! parameter `gp.treatment`). Plugging the ML amplitude into Eq. 4
//! ([`AmplitudeTreatment::MaximumLikelihood`]) ignores that σ̂² is estimated from D
//! residuals — with D = 1-3 it is as likely to be far too small as right. The default,
//! [`AmplitudeTreatment::Marginalised`], integrates each σ²_{n,a} out under a weak
//! scaled-inverse-χ² prior (ν₀ = [`MARGINAL_PRIOR_DOF`] pseudo-demonstration of
//! amplitude σ₀ = [`MARGINAL_PRIOR_STD`]): the prediction becomes Student-t with
//! ν₀ + D degrees of freedom, heavier-tailed the fewer the demonstrations. It is
//! reported as the Gaussian σ with the same expected absolute error, so Eq. 5 still
//! reads as "expected summed error / √(2/π)" and u_trig keeps its meaning; with one
//! demonstration that is exactly √(π/2) ≈ 1.25 times the ML σ, and the factor falls
//! to 1 as D grows. The hyperparameter fit (decision 2) is the same for both.
//! Measured in closed loop (`gpdmp report --no-renders --executed-runs 0`, E1 with
//! 10 runs × 3 policies at seed 1, E2 and E3 at seeds 1-6 where the host's teacher
//! could demonstrate every goal; true error against the teacher's noise-free
//! intended path): neither treatment had a confident trajectory more than u_trig off
//! (0 of 85/80 in E1, 0 of 15 in E2, 0 of 69 in E3); marginalising lowered the tail
//! of error/u (E1 90th percentile 1.00 → 0.89, E2 median 1.42 → 1.35) for +0.1
//! requests per E1 run (most uncertain 5.6 → 5.7). A stronger prior that pulls every
//! amplitude towards 3 cm (ν₀ = 3, σ₀ = 0.03 m) asked less (5.2) but shrank the
//! large amplitudes, so the tail grew (E1 error/u median 0.78, 90th percentile 1.25);
//! the weak prior keeps the bulk slightly conservative (median 0.61-0.76 against the
//! calibrated 0.80) and the tail short.
//!
//! **Decision 5 — priors in the task's own units.** Everything metric in the fit —
//! the length-scale prior medians, the amplitude floor ε and σ₀ of the marginal prior
//! — is multiplied by [`task_scale`]: the demonstrations' mean reach (straight distance
//! from start to context) over [`REFERENCE_TASK_LENGTH`]. The whole model is then
//! equivariant under scaling the task about its start: demonstrations scaled by s give
//! means scaled by s and every σ and u scaled by s (a test), so the same task at 30 cm
//! or 1 m is equally calibrated without retuning; only `u_trig`, a metric tolerance
//! the user sets for the task (FMU parameter), has to follow the task's size (u_trig ∝
//! s). The reach, not the spread of the contexts, sets the scale because it is defined
//! from the first demonstration on and barely moves as more arrive. What stays metric:
//! the fixed hyperparameters (`optimize = false`, the user's own numbers), the empty
//! GP's prior (no demonstration, no task size yet), and the noise-to-signal ratio,
//! which is dimensionless.
//!
//! **Fixed hyperparameters** (`optimize = false`): a plain GP per step and axis, with
//! `signal_std` and `noise_std` absolute for every output (ρ = noise/signal). This is
//! the case the independent numpy implementation in `tests/reference/` checks.
//!
//! **No demonstrations**: the prediction is the prior — mean at the origin of the
//! frame (there is no start yet to anchor it), standard deviation
//! `initial.signal_std` for every step and axis, so `u = 3 · signal_std`.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, Par, Side};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::LN_10;
use thiserror::Error;

use crate::demonstration::Demonstration;

/// ε of the amplitude estimate `σ̂² = rᵀK̃⁻¹r/D + ε²` (metres): the smallest signal
/// standard deviation an output is given. 1 mm is below any meaningful reaching
/// variability and keeps the profile likelihood finite for outputs whose residuals
/// are all zero (the start of the movement with one demonstration).
pub const AMPLITUDE_FLOOR: f64 = 1e-3;

/// ν₀ of the scaled-inverse-χ² prior on each amplitude σ²_{n,a} when it is
/// marginalised: the prior counts as this many pseudo-demonstrations.
pub const MARGINAL_PRIOR_DOF: usize = 1;

/// σ₀ of that prior (metres): the amplitude the pseudo-demonstrations report.
pub const MARGINAL_PRIOR_STD: f64 = AMPLITUDE_FLOOR;

/// The length of the task that the metric prior settings refer to (m): the `gp.*`
/// length-scale prior medians ([`GpSettings::initial`]), [`AMPLITUDE_FLOOR`] and
/// [`MARGINAL_PRIOR_STD`] are the values for demonstrations that reach this far from
/// their start, and a fit scales them by [`task_scale`] (decision 5). 0.45 m is the
/// mean reach of the assembly scenario's demonstrations, on which they were chosen.
pub const REFERENCE_TASK_LENGTH: f64 = 0.45;

/// Standard deviation, in natural-log units, of the log-normal priors on the length
/// scales and on the noise-to-signal ratio: a factor e ≈ 2.7 either way is one σ.
pub const PRIOR_LOG_STD: f64 = 1.0;

/// Hard bounds in log space that keep the optimiser away from numerically degenerate
/// kernels: length scales in [1 mm, 100 m], noise ratio in [1e-3, 10] (demonstrations
/// repeatable to better than 0.1 % of their spread are not physical, and the bound
/// keeps the condition number of `K̃` below ~D·10⁶).
const LOG_LENGTH_BOUNDS: (f64, f64) = (-3.0 * LN_10, 2.0 * LN_10);
const LOG_RATIO_BOUNDS: (f64, f64) = (-3.0 * LN_10, LN_10);

/// The hyperparameters of Eq. 1 plus the noise of the joint distribution in Sec. 3.1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hyperparameters {
    /// ARD length scales ℓ of the context axes x, y, z (metres); `W = diag(1/ℓ²)`.
    pub length_scales: [f64; 3],
    /// Signal standard deviation σ_f (metres).
    pub signal_std: f64,
    /// Observation noise standard deviation σ_s (metres).
    pub noise_std: f64,
}

impl Default for Hyperparameters {
    /// ℓ = 0.3 m (objects a hand-span apart share their reaching shape), σ_f = 0.1 m
    /// (a typical reach deviates by tens of cm from the start), σ_s = 5 mm (human
    /// repeatability of a kinesthetic demonstration), i.e. ρ = 0.05.
    fn default() -> Self {
        Hyperparameters {
            length_scales: [0.3; 3],
            signal_std: 0.1,
            noise_std: 0.005,
        }
    }
}

/// How the GPs are fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpSettings {
    /// Fit ℓ and ρ (MAP, priors centred on `initial`) and the per-output amplitudes;
    /// `false` uses `initial` as a plain GP for every step and axis.
    pub optimize: bool,
    /// The fixed hyperparameters, or the prior medians of the fitted ones for a task
    /// of [`REFERENCE_TASK_LENGTH`] (scaled to the task's size, decision 5).
    pub initial: Hyperparameters,
    /// At most this many time steps (evenly spaced) enter the hyperparameter
    /// objective; predictions always use all N.
    pub max_fit_steps: usize,
    /// How the per-output amplitudes enter the predictions (with `optimize`). A
    /// library file without the field was written before the choice existed, by
    /// the maximum-likelihood recipe.
    #[serde(default = "AmplitudeTreatment::maximum_likelihood")]
    pub treatment: AmplitudeTreatment,
}

impl Default for GpSettings {
    fn default() -> Self {
        GpSettings {
            optimize: true,
            initial: Hyperparameters::default(),
            max_fit_steps: 100,
            treatment: AmplitudeTreatment::default(),
        }
    }
}

/// How the per-output signal amplitudes σ²_{n,a} enter the predictions when they are
/// fitted (decision 4 in the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum AmplitudeTreatment {
    /// Plug in the closed-form maximum-likelihood amplitude; Gaussian predictions
    /// (Eq. 3-4 taken literally).
    MaximumLikelihood,
    /// Marginalise each amplitude under a weak scaled-inverse-χ² prior; the
    /// predictions are Student-t, reported as the Gaussian σ with the same expected
    /// absolute error.
    #[default]
    Marginalised,
}

impl AmplitudeTreatment {
    fn maximum_likelihood() -> AmplitudeTreatment {
        AmplitudeTreatment::MaximumLikelihood
    }

    /// The FMU's `gp.treatment` code: 1 maximum likelihood, 2 marginalised.
    pub fn code(self) -> i32 {
        match self {
            AmplitudeTreatment::MaximumLikelihood => 1,
            AmplitudeTreatment::Marginalised => 2,
        }
    }

    /// The treatment of a `gp.treatment` code, `None` for an unknown code.
    pub fn from_code(code: i32) -> Option<AmplitudeTreatment> {
        match code {
            1 => Some(AmplitudeTreatment::MaximumLikelihood),
            2 => Some(AmplitudeTreatment::Marginalised),
            _ => None,
        }
    }
}

impl GpSettings {
    /// Checks that the hyperparameters are finite and positive and `max_fit_steps ≥ 2`.
    pub fn validate(&self) -> Result<(), GpError> {
        let h = &self.initial;
        if !h.length_scales.iter().all(|l| l.is_finite() && *l > 0.0) {
            return Err(GpError::InvalidSettings(format!(
                "length scales must be finite and positive, got {:?}",
                h.length_scales
            )));
        }
        if !(h.signal_std.is_finite() && h.signal_std > 0.0) {
            return Err(GpError::InvalidSettings(format!(
                "signal_std must be finite and positive, got {}",
                h.signal_std
            )));
        }
        if !(h.noise_std.is_finite() && h.noise_std > 0.0) {
            return Err(GpError::InvalidSettings(format!(
                "noise_std must be finite and positive, got {}",
                h.noise_std
            )));
        }
        if self.max_fit_steps < 2 {
            return Err(GpError::InvalidSettings(format!(
                "max_fit_steps must be at least 2, got {}",
                self.max_fit_steps
            )));
        }
        Ok(())
    }

    /// The unit kernel the settings describe before any fitting.
    pub fn initial_kernel(&self) -> UnitKernel {
        UnitKernel {
            length_scales: self.initial.length_scales,
            noise_ratio: self.initial.noise_std / self.initial.signal_std,
        }
    }

    /// The prior medians of the fitted hyperparameters for a task of `scale`
    /// ([`task_scale`], decision 5): the length scales follow the task, the noise
    /// ratio is dimensionless.
    pub fn prior_kernel(&self, scale: f64) -> UnitKernel {
        let initial = self.initial_kernel();
        UnitKernel {
            length_scales: initial.length_scales.map(|l| l * scale),
            noise_ratio: initial.noise_ratio,
        }
    }
}

/// The hyperparameters shared by all 3·N GPs: the unit-amplitude kernel `K̃`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitKernel {
    /// ARD length scales ℓ (metres).
    pub length_scales: [f64; 3],
    /// Noise-to-signal ratio ρ = σ_s / σ_f.
    pub noise_ratio: f64,
}

impl UnitKernel {
    /// `exp(-½ (a - b)ᵀ W (a - b))`, Eq. 1 with σ_f = 1.
    pub fn correlation(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let mut q = 0.0;
        for j in 0..3 {
            let d = (a[j] - b[j]) / self.length_scales[j];
            q += d * d;
        }
        (-0.5 * q).exp()
    }

    /// Length scales and noise ratio finite and positive.
    pub fn is_valid(&self) -> bool {
        self.length_scales.iter().all(|l| l.is_finite() && *l > 0.0)
            && self.noise_ratio.is_finite()
            && self.noise_ratio > 0.0
    }

    fn from_log(theta: &[f64; 4]) -> UnitKernel {
        UnitKernel {
            length_scales: [theta[0].exp(), theta[1].exp(), theta[2].exp()],
            noise_ratio: theta[3].exp(),
        }
    }

    fn to_log(self) -> [f64; 4] {
        [
            self.length_scales[0].ln(),
            self.length_scales[1].ln(),
            self.length_scales[2].ln(),
            self.noise_ratio.ln(),
        ]
    }
}

/// Why a GP cannot be built or updated.
#[derive(Debug, Error, PartialEq)]
pub enum GpError {
    #[error("no demonstrations to fit; use TrajectoryGp::new for an empty GP")]
    NoDemonstrations,
    #[error("a trajectory needs at least 2 samples, got {0}")]
    TooFewSamples(usize),
    #[error("demonstration {index} has {found} samples, the GP expects {expected}")]
    SampleCountMismatch {
        index: usize,
        found: usize,
        expected: usize,
    },
    #[error("invalid GP settings: {0}")]
    InvalidSettings(String),
    #[error("invalid kernel {0:?}: length scales and noise ratio must be finite and positive")]
    InvalidKernel(UnitKernel),
    #[error(
        "the kernel matrix is not positive definite at demonstration {index} (a repeated context with too little noise?)"
    )]
    NotPositiveDefinite { index: usize },
}

/// The predicted trajectory distribution for one context (Eq. 2-4).
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryPrediction {
    /// Posterior mean μ_n per time step (Eq. 3), N entries.
    pub mean: Vec<Vector3<f64>>,
    /// Posterior latent standard deviation σ_n per time step and axis (√Eq. 4).
    pub std: Vec<Vector3<f64>>,
}

/// The 3·N per-step GPs over the demonstrations' contexts.
#[derive(Debug, Clone)]
pub struct TrajectoryGp {
    settings: GpSettings,
    n_samples: usize,
    kernel: UnitKernel,
    demos: Vec<Demonstration>,
    contexts: Vec<Vector3<f64>>,
    /// Constant prior mean: the mean start position (decision 3).
    prior_mean: Vector3<f64>,
    /// Lower Cholesky factor L of K̃ (D×D).
    chol: Mat<f64>,
    /// L⁻¹ T, D × 3N; column `3n + a` holds step n, axis a of every demonstration.
    whitened_targets: Mat<f64>,
    /// L⁻¹ 1 (D×1): whitens the constant prior mean.
    whitened_ones: Mat<f64>,
    /// Signal standard deviation σ_{n,a} per step.
    amplitudes: Vec<Vector3<f64>>,
    /// `(1/N) Σ_n Σ_a σ_{n,a}`: Eq. 5 of a context whose unit variance is 1.
    amplitude_mean_sum: f64,
    /// [`task_scale`] of the demonstrations (decision 5).
    task_scale: f64,
}

impl TrajectoryGp {
    /// An empty GP: predictions are the prior (see the module doc).
    pub fn new(n_samples: usize, settings: GpSettings) -> Result<TrajectoryGp, GpError> {
        settings.validate()?;
        if n_samples < 2 {
            return Err(GpError::TooFewSamples(n_samples));
        }
        Self::build(n_samples, settings, settings.initial_kernel(), Vec::new())
    }

    /// Fits the GPs to `demos` (all with the same number of samples): with
    /// `settings.optimize` the shared hyperparameters are fitted first (MAP).
    pub fn fit(demos: &[Demonstration], settings: GpSettings) -> Result<TrajectoryGp, GpError> {
        settings.validate()?;
        let n_samples = check_sample_counts(demos)?;
        let kernel = if settings.optimize {
            fit_kernel(demos, &settings)?
        } else {
            settings.initial_kernel()
        };
        Self::build(n_samples, settings, kernel, demos.to_vec())
    }

    /// Builds the GPs on `demos` with the given shared hyperparameters (no
    /// optimisation). Amplitudes are the closed-form ML values with
    /// `settings.optimize`, else `initial.signal_std`.
    pub fn fit_with_kernel(
        demos: &[Demonstration],
        settings: GpSettings,
        kernel: UnitKernel,
    ) -> Result<TrajectoryGp, GpError> {
        settings.validate()?;
        let n_samples = check_sample_counts(demos)?;
        Self::build(n_samples, settings, kernel, demos.to_vec())
    }

    fn build(
        n_samples: usize,
        settings: GpSettings,
        kernel: UnitKernel,
        demos: Vec<Demonstration>,
    ) -> Result<TrajectoryGp, GpError> {
        if !kernel.is_valid() {
            return Err(GpError::InvalidKernel(kernel));
        }
        let contexts: Vec<_> = demos.iter().map(Demonstration::context).collect();
        let chol = cholesky(kernel_matrix(&kernel, &contexts))?;
        let mut whitened_targets = target_matrix(&demos, n_samples);
        solve_lower_triangular_in_place(chol.as_ref(), whitened_targets.as_mut(), Par::Seq);
        let mut whitened_ones = Mat::from_fn(demos.len(), 1, |_, _| 1.0);
        solve_lower_triangular_in_place(chol.as_ref(), whitened_ones.as_mut(), Par::Seq);
        clear_upper_simd_state();
        let mut gp = TrajectoryGp {
            settings,
            n_samples,
            kernel,
            prior_mean: mean_start(&demos),
            contexts,
            chol,
            whitened_targets,
            whitened_ones,
            amplitudes: Vec::new(),
            amplitude_mean_sum: 0.0,
            task_scale: task_scale(&demos),
            demos,
        };
        gp.update_amplitudes();
        Ok(gp)
    }

    /// Adds a demonstration keeping the shared hyperparameters: the Cholesky factor is
    /// extended by one row (O(D²)), the whitened targets by one row (O(D·N)), and the
    /// amplitudes re-estimated in closed form (O(D·N)). Equal to
    /// [`TrajectoryGp::fit_with_kernel`] on all demonstrations, up to rounding.
    pub fn add(&mut self, demo: &Demonstration) -> Result<(), GpError> {
        let d = self.demos.len();
        if demo.n_samples() != self.n_samples {
            return Err(GpError::SampleCountMismatch {
                index: d,
                found: demo.n_samples(),
                expected: self.n_samples,
            });
        }
        let x = demo.context();
        let mut l = Mat::from_fn(d, 1, |i, _| self.kernel.correlation(&self.contexts[i], &x));
        solve_lower_triangular_in_place(self.chol.as_ref(), l.as_mut(), Par::Seq);
        clear_upper_simd_state();
        let l = l.col_as_slice(0).to_vec();
        let pivot_sq = 1.0 + self.kernel.noise_ratio.powi(2) - l.iter().map(|v| v * v).sum::<f64>();
        if pivot_sq.is_nan() || pivot_sq <= f64::EPSILON {
            return Err(GpError::NotPositiveDefinite { index: d });
        }
        let pivot = pivot_sq.sqrt();
        let m = 3 * self.n_samples;
        let new_row: Vec<f64> = (0..m)
            .map(|col| {
                let target = demo.positions()[col / 3][col % 3];
                let projected: f64 = l
                    .iter()
                    .zip(self.whitened_targets.col_as_slice(col))
                    .map(|(a, b)| a * b)
                    .sum();
                (target - projected) / pivot
            })
            .collect();
        let projected_one: f64 = l
            .iter()
            .zip(self.whitened_ones.col_as_slice(0))
            .map(|(a, b)| a * b)
            .sum();
        let new_one = (1.0 - projected_one) / pivot;
        // Room for the new row (and column) without moving D² numbers at every add.
        let capacity = capacity_for(d + 1);
        self.chol.reserve(capacity, capacity);
        self.whitened_targets.reserve(capacity, m);
        self.whitened_ones.reserve(capacity, 1);
        self.chol.resize_with(d + 1, d + 1, |i, j| {
            if i == d && j < d {
                l[j]
            } else if i == d && j == d {
                pivot
            } else {
                0.0
            }
        });
        self.whitened_targets
            .resize_with(d + 1, m, |_, col| new_row[col]);
        self.whitened_ones.resize_with(d + 1, 1, |_, _| new_one);
        self.demos.push(demo.clone());
        self.contexts.push(x);
        self.prior_mean = mean_start(&self.demos);
        self.task_scale = task_scale(&self.demos);
        self.update_amplitudes();
        Ok(())
    }

    /// Rebuilds from all demonstrations: re-fits the shared hyperparameters when
    /// `optimize` (from the prior medians, so the result equals [`TrajectoryGp::fit`]),
    /// otherwise refactorises with the fixed ones.
    pub fn refit(&mut self) -> Result<(), GpError> {
        let kernel = if self.settings.optimize && !self.demos.is_empty() {
            fit_kernel(&self.demos, &self.settings)?
        } else {
            self.kernel
        };
        *self = Self::build(
            self.n_samples,
            self.settings,
            kernel,
            std::mem::take(&mut self.demos),
        )?;
        Ok(())
    }

    /// Recomputes σ_{n,a} from the whitened residuals β = L⁻¹(T − 1μ₀ᵀ).
    fn update_amplitudes(&mut self) {
        let d = self.demos.len();
        let fixed = self.settings.initial.signal_std;
        let ones = self.whitened_ones.col_as_slice(0);
        let floor = AMPLITUDE_FLOOR * self.task_scale;
        self.amplitudes = (0..self.n_samples)
            .map(|n| {
                Vector3::from_fn(|a, _| {
                    if !self.settings.optimize || d == 0 {
                        return fixed;
                    }
                    let mu = self.prior_mean[a];
                    let s: f64 = self
                        .whitened_targets
                        .col_as_slice(3 * n + a)
                        .iter()
                        .zip(ones)
                        .map(|(t, o)| (t - o * mu).powi(2))
                        .sum();
                    match self.settings.treatment {
                        AmplitudeTreatment::MaximumLikelihood => {
                            (s / d as f64 + floor * floor).sqrt()
                        }
                        AmplitudeTreatment::Marginalised => {
                            marginal_amplitude(s, d, MARGINAL_PRIOR_STD * self.task_scale)
                        }
                    }
                })
            })
            .collect();
        self.amplitude_mean_sum =
            self.amplitudes.iter().map(|s| s.sum()).sum::<f64>() / self.n_samples as f64;
    }

    /// `V = L⁻¹ k̃(X, X*)` (D × C): the whitened cross-correlations of the contexts.
    fn whitened_cross(&self, contexts: &[Vector3<f64>]) -> Mat<f64> {
        let mut v = Mat::from_fn(self.demos.len(), contexts.len(), |i, c| {
            self.kernel.correlation(&self.contexts[i], &contexts[c])
        });
        solve_lower_triangular_in_place(self.chol.as_ref(), v.as_mut(), Par::Seq);
        clear_upper_simd_state();
        v
    }

    /// Unit posterior variance `1 − vᵀv` of column `c` of `v` (Eq. 4 / σ²), clamped
    /// at 0 against rounding.
    fn unit_variance(v: &Mat<f64>, c: usize) -> f64 {
        (1.0 - v.col_as_slice(c).iter().map(|x| x * x).sum::<f64>()).max(0.0)
    }

    /// Mean (Eq. 3) and standard deviation (√Eq. 4) of the trajectory for every
    /// context, in one batch: one triangular solve for all contexts, one product for
    /// all means. Non-finite contexts give non-finite predictions.
    pub fn predict(&self, contexts: &[Vector3<f64>]) -> Vec<TrajectoryPrediction> {
        let v = self.whitened_cross(contexts);
        let mut means = Mat::zeros(contexts.len(), 3 * self.n_samples);
        matmul(
            means.as_mut(),
            Accum::Replace,
            v.transpose(),
            self.whitened_targets.as_ref(),
            1.0,
            Par::Seq,
        );
        clear_upper_simd_state();
        let ones = self.whitened_ones.col_as_slice(0);
        (0..contexts.len())
            .map(|c| {
                let along_ones: f64 = v.col_as_slice(c).iter().zip(ones).map(|(a, b)| a * b).sum();
                let sd = Self::unit_variance(&v, c).sqrt();
                let mean = (0..self.n_samples)
                    .map(|n| {
                        Vector3::from_fn(|a, _| {
                            let mu = self.prior_mean[a];
                            mu + means[(c, 3 * n + a)] - along_ones * mu
                        })
                    })
                    .collect();
                let std = self.amplitudes.iter().map(|amp| amp * sd).collect();
                TrajectoryPrediction { mean, std }
            })
            .collect()
    }

    /// Eq. 5 for every context without computing the means: because the outputs share
    /// `K̃`, `u(x*) = √(1 − vᵀv) · (1/N) Σ_n Σ_a σ_{n,a}`, O(D²) per context.
    pub fn uncertainties(&self, contexts: &[Vector3<f64>]) -> Vec<f64> {
        let v = self.whitened_cross(contexts);
        (0..contexts.len())
            .map(|c| Self::unit_variance(&v, c).sqrt() * self.amplitude_mean_sum)
            .collect()
    }

    /// The posterior covariance of the unit-amplitude latent function between the
    /// contexts, `k̃(X*, X*) − Vᵀ V` (C × C). Multiplying by σ²_{n,a} gives the
    /// posterior covariance of output (n, a); policies use it to compute exactly how a
    /// demonstration at one context would shrink the variance at the others.
    pub fn posterior_unit_covariance(&self, contexts: &[Vector3<f64>]) -> Mat<f64> {
        let v = self.whitened_cross(contexts);
        let mut cov = Mat::from_fn(contexts.len(), contexts.len(), |i, j| {
            self.kernel.correlation(&contexts[i], &contexts[j])
        });
        matmul(
            cov.as_mut(),
            Accum::Add,
            v.transpose(),
            v.as_ref(),
            -1.0,
            Par::Seq,
        );
        clear_upper_simd_state();
        cov
    }

    /// `(1/N) Σ_n Σ_a σ_{n,a}`: the uncertainty (Eq. 5) of a context whose unit
    /// posterior variance is 1, i.e. `u = scale · √(unit variance)`.
    pub fn uncertainty_scale(&self) -> f64 {
        self.amplitude_mean_sum
    }

    /// Number of demonstrations D.
    pub fn n_demos(&self) -> usize {
        self.demos.len()
    }

    /// Samples per trajectory N.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// The demonstrations, in the order they were added.
    pub fn demonstrations(&self) -> &[Demonstration] {
        &self.demos
    }

    /// The settings the GP was built with.
    pub fn settings(&self) -> &GpSettings {
        &self.settings
    }

    /// The shared hyperparameters in use (fitted ones with `optimize`).
    pub fn kernel(&self) -> UnitKernel {
        self.kernel
    }

    /// Signal standard deviations σ_{n,a} per step (all `signal_std` when fixed).
    pub fn amplitudes(&self) -> &[Vector3<f64>] {
        &self.amplitudes
    }

    /// The constant prior mean (the mean start position; the origin when empty).
    pub fn prior_mean(&self) -> Vector3<f64> {
        self.prior_mean
    }

    /// [`task_scale`] of the demonstrations: the factor on the metric prior settings.
    pub fn task_scale(&self) -> f64 {
        self.task_scale
    }

    /// The hyperparameters in the paper's terms. With `optimize` the amplitudes differ
    /// per step and axis; `signal_std` is then their root mean square and `noise_std`
    /// is `ρ` times it.
    pub fn hyperparameters(&self) -> Hyperparameters {
        let signal_std = if self.settings.optimize && !self.demos.is_empty() {
            let sq: f64 = self.amplitudes.iter().map(|a| a.norm_squared()).sum();
            (sq / (3 * self.n_samples) as f64).sqrt()
        } else {
            self.settings.initial.signal_std
        };
        Hyperparameters {
            length_scales: self.kernel.length_scales,
            signal_std,
            noise_std: self.kernel.noise_ratio * signal_std,
        }
    }
}

fn check_sample_counts(demos: &[Demonstration]) -> Result<usize, GpError> {
    let first = demos.first().ok_or(GpError::NoDemonstrations)?;
    let expected = first.n_samples();
    if let Some((index, demo)) = demos
        .iter()
        .enumerate()
        .find(|(_, d)| d.n_samples() != expected)
    {
        return Err(GpError::SampleCountMismatch {
            index,
            found: demo.n_samples(),
            expected,
        });
    }
    Ok(expected)
}

/// The amplitude of the Student-t prediction with σ² marginalised (decision 4): with
/// the prior σ² ~ scaled-inv-χ²(ν₀, σ₀²) and `s = rᵀK̃⁻¹r` of D demonstrations, the
/// posterior is scaled-inv-χ²(ν, (ν₀σ₀² + s)/ν), ν = ν₀ + D, and the prediction is
/// Student-t with ν degrees of freedom and scale² `(ν₀σ₀² + s)/ν · (1 − vᵀv)`. The
/// returned σ makes a Gaussian's E|e| = σ√(2/π) equal the Student-t's E|e|, so Eq. 5
/// keeps measuring expected absolute error. `prior_std` is σ₀ at the task's scale.
fn marginal_amplitude(s: f64, d: usize, prior_std: f64) -> f64 {
    let dof = MARGINAL_PRIOR_DOF + d;
    let nu = dof as f64;
    let scale_sq = (MARGINAL_PRIOR_DOF as f64 * prior_std * prior_std + s) / nu;
    scale_sq.sqrt() * student_t_mean_abs(dof) / GAUSSIAN_MEAN_ABS
}

/// E|Z| = √(2/π) of a standard Gaussian.
const GAUSSIAN_MEAN_ABS: f64 = std::f64::consts::FRAC_2_SQRT_PI * std::f64::consts::FRAC_1_SQRT_2;

/// E|T| of a standard Student-t with `dof` ≥ 2 degrees of freedom:
/// `2√ν Γ((ν+1)/2) / (√π (ν−1) Γ(ν/2))`. The Gamma ratio follows the recursion
/// `r(ν+2) = r(ν)·(ν+1)/ν` from r(1) = 1/√π and r(2) = √π/2, exact for integer ν
/// without a special-function crate.
fn student_t_mean_abs(dof: usize) -> f64 {
    let sqrt_pi = std::f64::consts::PI.sqrt();
    let (mut nu, mut ratio) = if dof % 2 == 1 {
        (1, 1.0 / sqrt_pi)
    } else {
        (2, sqrt_pi / 2.0)
    };
    while nu < dof {
        ratio *= (nu as f64 + 1.0) / nu as f64;
        nu += 2;
    }
    let nu = dof as f64;
    2.0 * nu.sqrt() * ratio / (sqrt_pi * (nu - 1.0))
}

/// The shape of every output's predictive distribution, in units of the σ that
/// [`TrajectoryGp::predict`] reports (decision 4): a Gaussian with that σ, or a
/// Student-t whose scale is σ·√(2/π)/E|T_ν| (same expected absolute error). Checking
/// errors against "1σ" and "2σ" must use this distribution's own intervals: with one
/// demonstration (ν = 2) the central 68.3 % interval is ±0.75 σ and the 95.4 % one
/// ±2.56 σ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PredictiveShape {
    Gaussian,
    StudentT { dof: usize },
}

impl PredictiveShape {
    /// Half-width, in units of the reported σ, of the central interval that holds the
    /// probability a Gaussian holds within ±`k` standard deviations (`k` in (0, 6]).
    pub fn interval_half_width(self, k: f64) -> f64 {
        match self {
            PredictiveShape::Gaussian => k,
            PredictiveShape::StudentT { dof } => {
                let probability = gaussian_central_probability(k);
                let quantile = student_t_central_quantile(probability, dof);
                quantile * GAUSSIAN_MEAN_ABS / student_t_mean_abs(dof)
            }
        }
    }
}

impl TrajectoryGp {
    /// The distribution the reported σ describes: Student-t with ν₀ + D degrees of
    /// freedom when the amplitudes are marginalised and fitted, else Gaussian.
    pub fn predictive_shape(&self) -> PredictiveShape {
        let d = self.demos.len();
        match self.settings.treatment {
            AmplitudeTreatment::Marginalised if self.settings.optimize && d > 0 => {
                PredictiveShape::StudentT {
                    dof: MARGINAL_PRIOR_DOF + d,
                }
            }
            _ => PredictiveShape::Gaussian,
        }
    }
}

/// `P(|Z| < k)` of a standard Gaussian, erf(k/√2), from its Taylor series (exact to
/// rounding for the k ≤ 6 used here: the terms alternate and the largest is < 10⁵).
fn gaussian_central_probability(k: f64) -> f64 {
    let x = k / std::f64::consts::SQRT_2;
    let (mut term, mut sum) = (x, x);
    for n in 1..200 {
        term *= -x * x / n as f64;
        let contribution = term / (2 * n + 1) as f64;
        sum += contribution;
        if contribution.abs() < 1e-17 {
            break;
        }
    }
    (sum * std::f64::consts::FRAC_2_SQRT_PI).clamp(0.0, 1.0)
}

/// `P(|T| < t)` of a Student-t with integer `dof` ≥ 1 degrees of freedom, in closed
/// form (Abramowitz and Stegun 26.7.3 and 26.7.4), θ = atan(t/√ν).
fn student_t_central_probability(t: f64, dof: usize) -> f64 {
    let theta = (t / (dof as f64).sqrt()).atan();
    let (sin, cos) = theta.sin_cos();
    let c2 = cos * cos;
    if dof % 2 == 1 {
        let mut series = 0.0;
        let mut term = cos;
        let mut j = 1;
        while j + 2 <= dof {
            series += term;
            term *= c2 * (j + 1) as f64 / (j + 2) as f64;
            j += 2;
        }
        2.0 / std::f64::consts::PI * (theta + sin * series)
    } else {
        let mut series = 0.0;
        let mut term = 1.0;
        let mut j = 0;
        while j + 2 <= dof {
            series += term;
            term *= c2 * (j + 1) as f64 / (j + 2) as f64;
            j += 2;
        }
        sin * series
    }
}

/// The `t` with `P(|T| < t) = probability` for a Student-t with integer `dof` ≥ 1
/// (bisection on the closed form; the probability is increasing in t), e.g. 2.262
/// for a 95 % interval of a mean of 10 values.
pub fn student_t_central_quantile(probability: f64, dof: usize) -> f64 {
    let (mut low, mut high) = (0.0, 1.0);
    while student_t_central_probability(high, dof) < probability && high < 1e12 {
        high *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (low + high);
        if student_t_central_probability(mid, dof) < probability {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

/// The task's size relative to [`REFERENCE_TASK_LENGTH`] (decision 5): the mean
/// straight distance from start to context of `demos` over that length; 1 without
/// demonstrations.
pub fn task_scale(demos: &[Demonstration]) -> f64 {
    if demos.is_empty() {
        return 1.0;
    }
    let reach: f64 = demos
        .iter()
        .map(|d| (d.context() - d.start()).norm())
        .sum::<f64>()
        / demos.len() as f64;
    reach / REFERENCE_TASK_LENGTH
}

fn mean_start(demos: &[Demonstration]) -> Vector3<f64> {
    if demos.is_empty() {
        return Vector3::zeros();
    }
    demos.iter().map(Demonstration::start).sum::<Vector3<f64>>() / demos.len() as f64
}

/// Restores fast scalar floating point after a faer factorisation, solve or product.
///
/// faer's x86 matrix-product kernels (the `private-gemm-x86` assembly, also used
/// inside its blocked solves and factorisations) return without `vzeroupper`, leaving
/// the upper halves of the AVX registers dirty. Every non-VEX SSE instruction
/// afterwards — all of Rust's scalar `f64` code and libm's `exp` — then pays a
/// state-transition penalty: measured here, predicting 10 contexts took 30-70 µs
/// instead of 6, and the kernel exponentials in the fit ran ~10x slower. A
/// compiler-generated AVX function clears the state on return, and faer's vectorised
/// norm of a small column is one; this costs ~20 ns and needs no `unsafe`.
fn clear_upper_simd_state() {
    const PROBE: [f64; 16] = [0.0; 16];
    std::hint::black_box(faer::ColRef::from_slice(&PROBE).squared_norm_l2());
}

/// The rows and columns reserved for a D×D factor: D rounded up to a multiple of
/// max(64, D/8 rounded to a power of two). Monotone in D, so [`TrajectoryGp::add`]
/// moves the factor only when D crosses a boundary (amortised O(D) per add) at the
/// price of at most 1/8 unused rows and columns.
fn capacity_for(d: usize) -> usize {
    let block = (d / 8).next_power_of_two().max(64);
    d.div_ceil(block) * block
}

/// `K̃ = k̃(X, X) + ρ² I`, with room to grow ([`capacity_for`]).
fn kernel_matrix(kernel: &UnitKernel, contexts: &[Vector3<f64>]) -> Mat<f64> {
    let d = contexts.len();
    let mut k = Mat::with_capacity(capacity_for(d), capacity_for(d));
    k.resize_with(d, d, |_, _| 0.0);
    for j in 0..d {
        k[(j, j)] = 1.0 + kernel.noise_ratio * kernel.noise_ratio;
        for i in j + 1..d {
            let c = kernel.correlation(&contexts[i], &contexts[j]);
            k[(i, j)] = c;
            k[(j, i)] = c;
        }
    }
    k
}

/// The lower Cholesky factor of `k`, computed in `k`'s own storage: loading a library
/// holds one D×D matrix, not three (the matrix, the factorisation's copy and the
/// returned factor). The strict upper triangle is zeroed.
fn cholesky(mut k: Mat<f64>) -> Result<Mat<f64>, GpError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor::{
        LltError, LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
    };
    let d = k.nrows();
    let mut scratch = MemBuffer::new(cholesky_in_place_scratch::<f64>(
        d,
        Par::Seq,
        Default::default(),
    ));
    let factored = cholesky_in_place(
        k.as_mut(),
        LltRegularization::default(),
        Par::Seq,
        MemStack::new(&mut scratch),
        Default::default(),
    );
    clear_upper_simd_state();
    match factored {
        Ok(_) => {
            for j in 1..d {
                for i in 0..j {
                    k[(i, j)] = 0.0;
                }
            }
            Ok(k)
        }
        // The first non-positive pivot is the first demonstration at which the
        // factorisation breaks down.
        Err(LltError::NonPositivePivot { index }) => Err(GpError::NotPositiveDefinite { index }),
    }
}

/// `T` (D × 3N): row d is demonstration d, column `3n + a` is step n, axis a.
fn target_matrix(demos: &[Demonstration], n_samples: usize) -> Mat<f64> {
    Mat::from_fn(demos.len(), 3 * n_samples, |d, col| {
        demos[d].positions()[col / 3][col % 3]
    })
}

/// The data of the hyperparameter objective: contexts and the residuals against the
/// prior mean on the evenly spaced fit steps.
#[derive(Debug, Clone)]
pub(crate) struct FitProblem {
    contexts: Vec<Vector3<f64>>,
    /// D × 3·N_fit residuals `t_{n,a} − μ₀,a`.
    residuals: Mat<f64>,
    n_fit_steps: usize,
    prior_centre: [f64; 4],
    /// ε at the task's scale (decision 5).
    amplitude_floor: f64,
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
        FitProblem {
            contexts: demos.iter().map(Demonstration::context).collect(),
            residuals: Mat::from_fn(demos.len(), 3 * n_fit, |d, col| {
                demos[d].positions()[steps[col / 3]][col % 3] - mu[col % 3]
            }),
            n_fit_steps: n_fit,
            prior_centre: settings.prior_kernel(scale).to_log(),
            amplitude_floor: AMPLITUDE_FLOOR * scale,
        }
    }

    /// The negative log posterior in θ = (ln ℓ₁, ln ℓ₂, ln ℓ₃, ln ρ) and its gradient,
    /// or `None` where `K̃` is not positive definite.
    ///
    /// With `s_m = r_mᵀ K̃⁻¹ r_m` and c = D ε², output m's log likelihood plus amplitude
    /// prior at `σ̂²_m = (s_m + c)/D` is `−D/2 − (D/2) ln σ̂²_m − ½ ln|K̃|`; summed over
    /// the 3·N_fit outputs, divided by N_fit and without constants:
    /// `J = −(3/2) ln|K̃| − (D / 2N_fit) Σ_m ln(s_m + c)`, and
    /// `∂J/∂θ_j = ½ tr(B ∂K̃/∂θ_j)` with `B = L⁻ᵀ [(D/N_fit) β diag(1/(s+c)) βᵀ − 3I] L⁻¹`,
    /// β = L⁻¹ R. `∂K̃/∂ln ℓ_j = k̃ ⊙ (Δ_j/ℓ_j)²`, `∂K̃/∂ln ρ = 2ρ² I`.
    pub(crate) fn negative_log_posterior(&self, theta: &[f64; 4]) -> Option<(f64, [f64; 4])> {
        let kernel = UnitKernel::from_log(theta);
        let d = self.contexts.len();
        let df = d as f64;
        let k = kernel_matrix(&kernel, &self.contexts);
        let l = k.llt(Side::Lower).ok()?.L().to_owned();
        let mut beta = self.residuals.clone();
        solve_lower_triangular_in_place(l.as_ref(), beta.as_mut(), Par::Seq);
        clear_upper_simd_state();
        let floor = df * self.amplitude_floor * self.amplitude_floor;
        let n_fit = self.n_fit_steps as f64;
        let mut log_sum = 0.0;
        let mut weighted = beta.clone();
        for col in 0..beta.ncols() {
            let s: f64 = beta.col_as_slice(col).iter().map(|x| x * x).sum();
            log_sum += (s + floor).ln();
            let w = (df / n_fit) / (s + floor);
            for i in 0..d {
                weighted[(i, col)] *= w;
            }
        }
        let log_det: f64 = (0..d).map(|i| 2.0 * l[(i, i)].ln()).sum();
        let j_data = -1.5 * log_det - df / (2.0 * n_fit) * log_sum;

        let mut inner = Mat::zeros(d, d);
        matmul(
            inner.as_mut(),
            Accum::Replace,
            weighted.as_ref(),
            beta.transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..d {
            inner[(i, i)] -= 3.0;
        }
        solve_upper_triangular_in_place(l.transpose(), inner.as_mut(), Par::Seq);
        let mut b = inner.transpose().to_owned();
        solve_upper_triangular_in_place(l.transpose(), b.as_mut(), Par::Seq);
        clear_upper_simd_state();

        let mut grad = [0.0; 4];
        for i in 0..d {
            for jj in 0..d {
                let bij = 0.5 * b[(i, jj)];
                let corr = k[(i, jj)]
                    - if i == jj {
                        kernel.noise_ratio.powi(2)
                    } else {
                        0.0
                    };
                for (axis, g) in grad.iter_mut().take(3).enumerate() {
                    let delta = (self.contexts[i][axis] - self.contexts[jj][axis])
                        / kernel.length_scales[axis];
                    *g += bij * corr * delta * delta;
                }
            }
            grad[3] += b[(i, i)] * kernel.noise_ratio.powi(2);
        }
        let var = PRIOR_LOG_STD * PRIOR_LOG_STD;
        let mut log_prior = 0.0;
        for j in 0..4 {
            let dev = theta[j] - self.prior_centre[j];
            log_prior -= dev * dev / (2.0 * var);
            grad[j] -= dev / var;
        }
        let value = -(j_data + log_prior);
        Some((value, grad.map(|g| -g)))
    }
}

fn fit_kernel(demos: &[Demonstration], settings: &GpSettings) -> Result<UnitKernel, GpError> {
    let problem = FitProblem::new(demos, settings);
    let start = problem.prior_centre;
    let theta = maximise_posterior(&problem, start).ok_or(GpError::NotPositiveDefinite {
        index: demos.len() - 1,
    })?;
    Ok(UnitKernel::from_log(&theta))
}

fn bounds(i: usize) -> (f64, f64) {
    if i < 3 {
        LOG_LENGTH_BOUNDS
    } else {
        LOG_RATIO_BOUNDS
    }
}

fn project(theta: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| theta[i].clamp(bounds(i).0, bounds(i).1))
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
    let mut x = project(start);
    let (mut f, mut g) = problem.negative_log_posterior(&x)?;
    let mut h = identity();
    let mut scaled = false;
    for _ in 0..MAX_ITERATIONS {
        let held: [bool; 4] = std::array::from_fn(|i| {
            let (lo, hi) = bounds(i);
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
            let candidate = project(std::array::from_fn(|i| x[i] + step * p[i]));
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    fn assert_vec_close(a: Vector3<f64>, b: Vector3<f64>, tol: f64) {
        assert!((a - b).amax() <= tol, "{a} != {b} (tolerance {tol})");
    }

    /// A minimum-jerk reach from `start` to `goal` with a sideways bump `bump`.
    fn reach(
        start: Vector3<f64>,
        goal: Vector3<f64>,
        bump: Vector3<f64>,
        n: usize,
    ) -> Demonstration {
        let positions = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                start + (goal - start) * progress + bump * (std::f64::consts::PI * s).sin()
            })
            .collect();
        Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
    }

    fn fixed(length: f64, signal: f64, noise: f64) -> GpSettings {
        GpSettings {
            optimize: false,
            initial: Hyperparameters {
                length_scales: [length; 3],
                signal_std: signal,
                noise_std: noise,
            },
            max_fit_steps: 100,
            ..GpSettings::default()
        }
    }

    fn home() -> Vector3<f64> {
        Vector3::new(0.3, 0.0, 0.4)
    }

    fn some_demos(n: usize) -> Vec<Demonstration> {
        let goals = [
            Vector3::new(0.6, 0.2, 0.1),
            Vector3::new(0.5, -0.3, 0.2),
            Vector3::new(0.7, 0.0, 0.3),
            Vector3::new(0.4, 0.35, 0.05),
            Vector3::new(0.65, -0.1, 0.0),
        ];
        goals
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let start = home() + Vector3::new(0.01 * i as f64, -0.005 * i as f64, 0.0);
                reach(start, *g, Vector3::new(0.0, 0.0, 0.1 + 0.02 * i as f64), n)
            })
            .collect()
    }

    #[test]
    fn one_point_matches_the_closed_form() {
        // One demonstration: K̃ = 1 + ρ², so μ = μ₀ + k̃/(1+ρ²)·(t − μ₀) and
        // σ² = σ_f² (1 − k̃²/(1+ρ²)) with k̃ = exp(−½ |Δ|²/ℓ²).
        let demo = reach(
            home(),
            Vector3::new(0.6, 0.2, 0.1),
            Vector3::new(0.0, 0.0, 0.1),
            20,
        );
        let settings = fixed(0.2, 0.15, 0.03);
        let gp = TrajectoryGp::fit(std::slice::from_ref(&demo), settings).unwrap();
        let query = demo.context() + Vector3::new(0.1, -0.05, 0.02);
        let pred = &gp.predict(&[query])[0];
        let r2: f64 = 0.1f64.powi(2) + 0.05f64.powi(2) + 0.02f64.powi(2);
        let k = (-0.5 * r2 / 0.04).exp();
        let denom = 1.0 + (0.03f64 / 0.15).powi(2);
        let var = 0.15f64.powi(2) * (1.0 - k * k / denom);
        for n in 0..20 {
            let expected = home() + (demo.positions()[n] - home()) * (k / denom);
            assert_vec_close(pred.mean[n], expected, 1e-12);
            assert_vec_close(pred.std[n], Vector3::repeat(var.sqrt()), 1e-12);
        }
    }

    #[test]
    fn two_points_match_the_closed_form() {
        // Two demonstrations with the same start (prior mean = that start): solve the
        // 2×2 system by hand.
        let a = reach(home(), Vector3::new(0.6, 0.2, 0.1), Vector3::zeros(), 10);
        let b = reach(
            home(),
            Vector3::new(0.5, -0.2, 0.2),
            Vector3::new(0.05, 0.0, 0.0),
            10,
        );
        let (l, sf, sn) = (0.3, 0.2, 0.02);
        let gp = TrajectoryGp::fit(&[a.clone(), b.clone()], fixed(l, sf, sn)).unwrap();
        let q = Vector3::new(0.55, 0.05, 0.12);
        let corr =
            |x: Vector3<f64>, y: Vector3<f64>| (-0.5 * (x - y).norm_squared() / (l * l)).exp();
        let rho2 = (sn / sf) * (sn / sf);
        let (k11, k22, k12) = (1.0 + rho2, 1.0 + rho2, corr(a.context(), b.context()));
        let det = k11 * k22 - k12 * k12;
        let (ka, kb) = (corr(q, a.context()), corr(q, b.context()));
        // k*ᵀ K⁻¹ with K⁻¹ = [[k22, −k12], [−k12, k11]] / det
        let wa = (ka * k22 - kb * k12) / det;
        let wb = (kb * k11 - ka * k12) / det;
        let var = sf * sf * (1.0 - (wa * ka + wb * kb));
        let pred = &gp.predict(&[q])[0];
        for n in 0..10 {
            let expected =
                home() + (a.positions()[n] - home()) * wa + (b.positions()[n] - home()) * wb;
            assert_vec_close(pred.mean[n], expected, 1e-12);
            assert_vec_close(pred.std[n], Vector3::repeat(var.sqrt()), 1e-12);
        }
    }

    #[test]
    fn empty_gp_predicts_the_documented_prior() {
        let gp = TrajectoryGp::new(50, fixed(0.3, 0.1, 0.01)).unwrap();
        let pred = &gp.predict(&[Vector3::new(1.0, 2.0, 3.0)])[0];
        assert!(pred.mean.iter().all(|m| *m == Vector3::zeros()));
        assert!(pred.std.iter().all(|s| *s == Vector3::repeat(0.1)));
        assert_relative_eq!(
            gp.uncertainties(&[Vector3::zeros()])[0],
            0.3,
            epsilon = 1e-15
        );
        let gp = TrajectoryGp::new(50, GpSettings::default()).unwrap();
        assert!(gp.uncertainties(&[Vector3::zeros()])[0].is_finite());
    }

    #[test]
    fn uncertainties_equal_eq5_of_the_predicted_std() {
        let demos = some_demos(40);
        let gp = TrajectoryGp::fit(&demos[..3], GpSettings::default()).unwrap();
        let queries = [Vector3::new(0.5, 0.0, 0.1), Vector3::new(0.9, 0.5, -0.2)];
        let u = gp.uncertainties(&queries);
        for (pred, u) in gp.predict(&queries).iter().zip(u) {
            assert_relative_eq!(
                crate::uncertainty::trajectory_uncertainty(&pred.std),
                u,
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn variance_never_grows_when_a_demonstration_is_added() {
        let demos = some_demos(30);
        let queries: Vec<_> = (0..20)
            .map(|i| {
                Vector3::new(
                    0.3 + 0.03 * i as f64,
                    -0.4 + 0.04 * i as f64,
                    0.3 - 0.02 * i as f64,
                )
            })
            .collect();
        let mut gp = TrajectoryGp::new(30, fixed(0.25, 0.12, 0.01)).unwrap();
        let mut before = gp.predict(&queries);
        for demo in &demos {
            gp.add(demo).unwrap();
            let after = gp.predict(&queries);
            for (b, a) in before.iter().zip(&after) {
                for (sb, sa) in b.std.iter().zip(&a.std) {
                    assert!((sa - sb).iter().all(|d| *d <= 1e-15), "{sb} -> {sa}");
                }
            }
            before = after;
        }
    }

    #[test]
    fn incremental_add_equals_fit_from_scratch() {
        let demos = some_demos(25);
        for settings in [fixed(0.3, 0.1, 0.01), GpSettings::default()] {
            let mut gp = TrajectoryGp::fit(&demos[..2], settings).unwrap();
            for demo in &demos[2..] {
                gp.add(demo).unwrap();
            }
            let scratch = TrajectoryGp::fit_with_kernel(&demos, settings, gp.kernel()).unwrap();
            let queries = [Vector3::new(0.5, 0.1, 0.2), Vector3::new(0.2, -0.5, 0.6)];
            for (a, b) in gp.predict(&queries).iter().zip(scratch.predict(&queries)) {
                for n in 0..25 {
                    assert_vec_close(a.mean[n], b.mean[n], 1e-12);
                    assert_vec_close(a.std[n], b.std[n], 1e-12);
                }
            }
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let demos = some_demos(30);
        let settings = GpSettings {
            max_fit_steps: 30,
            ..GpSettings::default()
        };
        for d in [1, 2, 5] {
            let problem = FitProblem::new(&demos[..d], &settings);
            let theta = [-1.1, -1.5, -0.9, -2.5];
            let (_, grad) = problem.negative_log_posterior(&theta).unwrap();
            for j in 0..4 {
                let h = 1e-6;
                let mut up = theta;
                up[j] += h;
                let mut down = theta;
                down[j] -= h;
                let numeric = (problem.negative_log_posterior(&up).unwrap().0
                    - problem.negative_log_posterior(&down).unwrap().0)
                    / (2.0 * h);
                assert_relative_eq!(grad[j], numeric, epsilon = 1e-6, max_relative = 1e-6);
            }
        }
    }

    #[test]
    fn fit_finds_a_stationary_point_of_the_posterior() {
        let demos = some_demos(40);
        let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
        let problem = FitProblem::new(&demos, &GpSettings::default());
        let (f, grad) = problem
            .negative_log_posterior(&gp.kernel().to_log())
            .unwrap();
        assert!(grad.iter().all(|g| g.abs() < 1e-3), "{grad:?}");
        let (f0, _) = problem
            .negative_log_posterior(&GpSettings::default().initial_kernel().to_log())
            .unwrap();
        assert!(f < f0);
    }

    #[test]
    fn one_demonstration_is_uncertain_far_from_its_context() {
        // A 50 cm reach from the home position (Fig. 4a): every context 30 cm or
        // more away must come out above the paper's 9 cm threshold.
        let goal = home() + Vector3::new(0.35, 0.25, -0.25);
        let demo = reach(home(), goal, Vector3::new(0.0, 0.0, 0.08), 100);
        assert!((goal - home()).norm() > 0.4 && (goal - home()).norm() < 0.6);
        let gp = TrajectoryGp::fit(&[demo], GpSettings::default()).unwrap();
        let mut queries = Vec::new();
        for i in 0..12 {
            for j in 0..6 {
                let (az, el) = (i as f64 * 0.52, -1.3 + j as f64 * 0.52);
                let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                for r in [0.3, 0.5, 1.0] {
                    queries.push(goal + dir * r);
                }
            }
        }
        let u = gp.uncertainties(&queries);
        let lowest = u.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(lowest > 0.09, "lowest u at >= 30 cm: {lowest}");
        // ... while at its own context the GP is confident.
        assert!(gp.uncertainties(&[goal])[0] < 0.09);
    }

    #[test]
    fn translating_everything_translates_the_means_and_keeps_the_uncertainties() {
        let demos = some_demos(30);
        let offset = Vector3::new(1.7, -2.3, 0.9);
        let moved: Vec<_> = demos.iter().map(|d| d.translated(offset)).collect();
        let queries = [Vector3::new(0.5, 0.0, 0.2), Vector3::new(0.9, 0.4, -0.3)];
        let moved_queries = queries.map(|q| q + offset);
        for d in [1, 3] {
            let a = TrajectoryGp::fit(&demos[..d], GpSettings::default()).unwrap();
            let b = TrajectoryGp::fit(&moved[..d], GpSettings::default()).unwrap();
            let (ua, ub) = (a.uncertainties(&queries), b.uncertainties(&moved_queries));
            for (x, y) in ua.iter().zip(&ub) {
                assert_relative_eq!(x, y, max_relative = 1e-9);
            }
            for (pa, pb) in a.predict(&queries).iter().zip(b.predict(&moved_queries)) {
                for n in 0..30 {
                    assert_vec_close(pa.mean[n] + offset, pb.mean[n], 1e-9);
                }
            }
        }
    }

    #[test]
    fn scaling_the_task_about_its_start_scales_means_and_uncertainties_alike() {
        // Decision 5: the same task at 0.3 and 2 times its size, scaled about the home
        // position, is the same model in other units, with either treatment.
        let demos = some_demos(30);
        let queries = [Vector3::new(0.5, 0.0, 0.2), Vector3::new(0.9, 0.4, -0.3)];
        let about = |p: Vector3<f64>, s: f64| home() + (p - home()) * s;
        for treatment in [
            AmplitudeTreatment::Marginalised,
            AmplitudeTreatment::MaximumLikelihood,
        ] {
            let settings = with_treatment(treatment);
            for s in [0.3, 2.0] {
                let scaled: Vec<_> = demos
                    .iter()
                    .map(|d| {
                        let positions = d.positions().iter().map(|p| about(*p, s)).collect();
                        Demonstration::from_resampled(positions, d.final_orientation()).unwrap()
                    })
                    .collect();
                let scaled_queries = queries.map(|q| about(q, s));
                for d in [1, 2, 5] {
                    let a = TrajectoryGp::fit(&demos[..d], settings).unwrap();
                    let b = TrajectoryGp::fit(&scaled[..d], settings).unwrap();
                    assert_relative_eq!(b.task_scale(), s * a.task_scale(), max_relative = 1e-12);
                    let (ua, ub) = (a.uncertainties(&queries), b.uncertainties(&scaled_queries));
                    for (x, y) in ua.iter().zip(&ub) {
                        assert_relative_eq!(s * x, *y, max_relative = 1e-6);
                    }
                    for (pa, pb) in a.predict(&queries).iter().zip(b.predict(&scaled_queries)) {
                        for n in 0..30 {
                            assert_vec_close(about(pa.mean[n], s), pb.mean[n], 1e-6 * s);
                            assert_vec_close(pa.std[n] * s, pb.std[n], 1e-6 * s);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn fitted_mean_reproduces_a_demonstration_at_its_own_context() {
        let demos = some_demos(50);
        let gp = TrajectoryGp::fit(&demos, GpSettings::default()).unwrap();
        let pred = gp.predict(&[demos[2].context()]);
        let worst = pred[0]
            .mean
            .iter()
            .zip(demos[2].positions())
            .map(|(m, p)| (m - p).norm())
            .fold(0.0, f64::max);
        assert!(worst < 0.02, "worst deviation {worst} m");
    }

    #[test]
    fn bad_input_is_rejected() {
        let demos = some_demos(20);
        let short = reach(home(), Vector3::new(0.6, 0.0, 0.0), Vector3::zeros(), 10);
        assert_eq!(
            TrajectoryGp::fit(&[demos[0].clone(), short.clone()], GpSettings::default())
                .unwrap_err(),
            GpError::SampleCountMismatch {
                index: 1,
                found: 10,
                expected: 20
            }
        );
        let mut gp = TrajectoryGp::fit(&demos[..1], GpSettings::default()).unwrap();
        assert!(matches!(
            gp.add(&short),
            Err(GpError::SampleCountMismatch { .. })
        ));
        assert_eq!(
            TrajectoryGp::fit(&[], GpSettings::default()).unwrap_err(),
            GpError::NoDemonstrations
        );
        let mut bad = GpSettings::default();
        bad.initial.noise_std = 0.0;
        assert!(matches!(
            TrajectoryGp::new(20, bad),
            Err(GpError::InvalidSettings(_))
        ));
        bad = GpSettings::default();
        bad.initial.length_scales[1] = f64::NAN;
        assert!(matches!(
            TrajectoryGp::fit(&demos, bad),
            Err(GpError::InvalidSettings(_))
        ));
    }

    #[test]
    fn student_t_mean_absolute_values() {
        // E|T| = √2 for ν = 2 and 2√3/π for ν = 3; it falls towards the Gaussian's
        // √(2/π) as ν grows.
        assert_relative_eq!(student_t_mean_abs(2), 2f64.sqrt(), epsilon = 1e-15);
        assert_relative_eq!(
            student_t_mean_abs(3),
            2.0 * 3f64.sqrt() / std::f64::consts::PI,
            epsilon = 1e-15
        );
        let gaussian = (2.0 / std::f64::consts::PI).sqrt();
        assert_relative_eq!(student_t_mean_abs(2001), gaussian, max_relative = 1e-3);
        let values: Vec<f64> = (2..40).map(student_t_mean_abs).collect();
        assert!(values.windows(2).all(|w| w[1] < w[0]), "{values:?}");
    }

    #[test]
    fn predictive_intervals_are_the_student_t_quantiles_in_units_of_the_reported_sigma() {
        // Gaussian: erf(1/√2) and erf(2/√2).
        assert_relative_eq!(
            gaussian_central_probability(1.0),
            0.682_689_492_137_086,
            epsilon = 1e-14
        );
        assert_relative_eq!(
            gaussian_central_probability(2.0),
            0.954_499_736_103_642,
            epsilon = 1e-14
        );
        // Student-t tables: t_{0.975} = 12.706 (ν = 1), 4.303 (ν = 2), 2.571 (ν = 5),
        // 2.228 (ν = 10).
        for (dof, t975) in [
            (1, 12.706_204_736),
            (2, 4.302_652_730),
            (5, 2.570_581_836),
            (10, 2.228_138_852),
        ] {
            assert_relative_eq!(student_t_central_quantile(0.95, dof), t975, epsilon = 1e-8);
        }
        // ν = 2 in closed form: P(|T| < t) = t / √(2 + t²).
        let p = gaussian_central_probability(1.0);
        let t = (2.0 * p * p / (1.0 - p * p)).sqrt();
        let half_width = PredictiveShape::StudentT { dof: 2 }.interval_half_width(1.0);
        assert_relative_eq!(
            half_width,
            t * GAUSSIAN_MEAN_ABS / std::f64::consts::SQRT_2,
            epsilon = 1e-10
        );
        assert!((half_width - 0.745).abs() < 1e-3);
        let wide = PredictiveShape::StudentT { dof: 2 }.interval_half_width(2.0);
        assert!((wide - 2.56).abs() < 0.01, "{wide}");
        // Many degrees of freedom: the Gaussian's 1 and 2.
        let many = PredictiveShape::StudentT { dof: 2001 };
        assert!((many.interval_half_width(1.0) - 1.0).abs() < 1e-3);
        assert!((many.interval_half_width(2.0) - 2.0).abs() < 2e-3);
        assert_eq!(PredictiveShape::Gaussian.interval_half_width(2.0), 2.0);
    }

    #[test]
    fn the_predictive_shape_follows_the_treatment_and_the_demonstrations() {
        let demos = some_demos(20);
        let marginal = TrajectoryGp::fit(
            &demos[..3],
            with_treatment(AmplitudeTreatment::Marginalised),
        )
        .unwrap();
        assert_eq!(
            marginal.predictive_shape(),
            PredictiveShape::StudentT { dof: 4 }
        );
        let plug_in = TrajectoryGp::fit(
            &demos,
            with_treatment(AmplitudeTreatment::MaximumLikelihood),
        )
        .unwrap();
        assert_eq!(plug_in.predictive_shape(), PredictiveShape::Gaussian);
        let empty = TrajectoryGp::new(10, GpSettings::default()).unwrap();
        assert_eq!(empty.predictive_shape(), PredictiveShape::Gaussian);
    }

    fn with_treatment(treatment: AmplitudeTreatment) -> GpSettings {
        GpSettings {
            treatment,
            ..GpSettings::default()
        }
    }

    #[test]
    fn marginalised_amplitudes_with_one_demonstration_are_sqrt_pi_over_2_wider() {
        // D = 1, ν₀ = 1, σ₀ = ε: scale² = (ε² + s)/2 and E|T₂| = √2, so the reported σ
        // is √((ε² + s)/2)·√2/√(2/π) = √(π/2)·√(s + ε²), the ML value times √(π/2).
        let demos = some_demos(30);
        let kernel = GpSettings::default().initial_kernel();
        let queries = [Vector3::new(0.5, 0.1, 0.2), Vector3::new(0.9, -0.4, 0.0)];
        let ml = TrajectoryGp::fit_with_kernel(
            &demos[..1],
            with_treatment(AmplitudeTreatment::MaximumLikelihood),
            kernel,
        )
        .unwrap();
        let marginal = TrajectoryGp::fit_with_kernel(
            &demos[..1],
            with_treatment(AmplitudeTreatment::Marginalised),
            kernel,
        )
        .unwrap();
        let factor = (std::f64::consts::PI / 2.0).sqrt();
        for (a, b) in ml.amplitudes().iter().zip(marginal.amplitudes()) {
            assert_vec_close(a * factor, *b, 1e-15);
        }
        for (a, b) in ml
            .uncertainties(&queries)
            .iter()
            .zip(marginal.uncertainties(&queries))
        {
            assert_relative_eq!(a * factor, b, max_relative = 1e-12);
        }
    }

    #[test]
    fn marginalised_amplitudes_match_the_student_t_closed_form() {
        // D = 3: ν = 4, E|T₄| = 1, σ = √((ε² + s)/4) / √(2/π), s = rᵀK̃⁻¹r.
        let demos = some_demos(20);
        let settings = with_treatment(AmplitudeTreatment::Marginalised);
        let gp = TrajectoryGp::fit(&demos[..3], settings).unwrap();
        let ml = TrajectoryGp::fit_with_kernel(
            &demos[..3],
            with_treatment(AmplitudeTreatment::MaximumLikelihood),
            gp.kernel(),
        )
        .unwrap();
        // ε = σ₀ at the task's scale (decision 5).
        let floor = AMPLITUDE_FLOOR * gp.task_scale();
        let floor_sq = floor * floor;
        for (m, a) in ml.amplitudes().iter().zip(gp.amplitudes()) {
            for axis in 0..3 {
                // ML: σ̂² = s/3 + ε², so s = 3(σ̂² − ε²).
                let s = 3.0 * (m[axis] * m[axis] - floor_sq);
                let expected = ((floor_sq + s) / 4.0).sqrt() / (2.0 / std::f64::consts::PI).sqrt();
                assert_relative_eq!(a[axis], expected, max_relative = 1e-9);
            }
        }
        // With few demonstrations marginalising widens the predictions.
        assert!(gp.uncertainty_scale() > ml.uncertainty_scale());
    }

    #[test]
    fn treatment_codes_round_trip_and_unknown_codes_are_refused() {
        for t in [
            AmplitudeTreatment::MaximumLikelihood,
            AmplitudeTreatment::Marginalised,
        ] {
            assert_eq!(AmplitudeTreatment::from_code(t.code()), Some(t));
        }
        assert_eq!(AmplitudeTreatment::from_code(0), None);
        assert_eq!(AmplitudeTreatment::from_code(3), None);
    }

    #[test]
    fn settings_without_a_treatment_are_the_maximum_likelihood_recipe() {
        let json = r#"{"optimize": true, "initial": {"length_scales": [0.3, 0.3, 0.3],
            "signal_std": 0.1, "noise_std": 0.005}, "max_fit_steps": 100}"#;
        let settings: GpSettings = serde_json::from_str(json).unwrap();
        assert_eq!(settings.treatment, AmplitudeTreatment::MaximumLikelihood);
    }

    #[test]
    fn repeated_context_without_noise_is_reported() {
        let demos = some_demos(20);
        let settings = fixed(0.3, 1.0, 1e-9);
        let mut gp = TrajectoryGp::fit(&demos[..1], settings).unwrap();
        assert_eq!(
            gp.add(&demos[0]),
            Err(GpError::NotPositiveDefinite { index: 1 })
        );
        assert_eq!(gp.n_demos(), 1);
    }
}
