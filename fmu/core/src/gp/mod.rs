//! Gaussian processes per time step and axis (paper, Sec. 3.1, Eq. 1-4).
//!
//! For every time step `n` and axis `a` a GP maps the 3-D context (the final hand
//! position) to the hand position at step `n`. All 3·N GPs share the inputs (the D
//! demonstrations' contexts) and, by design, the *shape* of their covariance:
//!
//! `cov(t_{n,a}(x_i), t_{n,a}(x_j)) = σ²_{n,a} · K̃_ij`, with the unit-amplitude kernel
//! `K̃_ij = exp(-½ (x_i - x_j)ᵀ W (x_i - x_j)) + ρ² δ_ij` (Eq. 1 with σ_f = 1),
//! `W = diag(1/ℓ²)` (ARD length scales) and ρ the noise-to-signal ratio, plus the
//! term linear in the context of decision 6 (below), which `k̃` stands for throughout.
//!
//! **Decision 1 — shared hyperparameters, per-output amplitudes.** The length scales ℓ
//! and the ratio ρ are shared by all steps and axes, so ONE Cholesky factor `L` of the
//! D×D matrix `K̃` serves all 3·N outputs, and the posterior variance of every output
//! is its amplitude times one number per context: `σ²_{n,a}(x*) = σ²_{n,a} (k̃(x*, x*) - vᵀv)`,
//! `v = L⁻¹ k̃(X, x*)` (Eq. 4). Only the amplitudes differ between outputs. Sharing ℓ
//! and ρ across time steps is what keeps the mean trajectories smooth: per-step
//! hyperparameters were measured to give jagged means (docs/design.md §5). The
//! noise, and which outputs share it, is the second choice ([`GpSettings::noise`], FMU
//! parameter `gp.noise_sharing`):
//! - [`NoiseSharing::Bridge`] (the default, with amplitudes per axis): the three axes
//!   of step n share the noise `τ_n = ρ b_n`, as a teacher's variability is the same in
//!   every direction, with b a bridge along the path ([`bridge_profile`]): none but a
//!   floor at the start and the goal, which every demonstration of a context shares,
//!   largest midway, and not tied to how much the path varies with the context. Each
//!   axis keeps its latent amplitude. Every output then has its own noise-to-signal
//!   ratio `τ²_n/σ²_{n,a}`, so one eigendecomposition of the noise-free kernel
//!   replaces the Cholesky factor ([`step_noise`]; up to [`STEP_NOISE_MAX_DEMOS`]
//!   demonstrations). ρ's prior is wider here ([`BRIDGE_PRIOR_LOG_STD`]), so that the
//!   data set the bridge's scale. Measured on the tuning seeds it calibrates the
//!   path's first quarter and a teacher with a wider bow better (docs/design.md §5).
//! - [`NoiseSharing::PerStep`]: the same, with `τ_n = ρ · rms_a σ_{n,a}` (the model
//!   before), which calibrates E2 where a noise per output leaves it at 64/82 %, but
//!   puts almost no noise on the first steps.
//! - [`NoiseSharing::PerOutput`]: the noise of output (n, a) is ρσ_{n,a}, and one
//!   Cholesky factor `L` of `K̃` serves all outputs (the description above). An axis
//!   that varies little with the context gets a small noise, so the GP mean follows
//!   each demonstration's bow along it and its σ is below the error
//!   (docs/design.md §5: E2's table reaches, σ_x 0.5 mm against 6 mm off).
//!
//! Which outputs share an amplitude is a third ([`GpSettings::sharing`], FMU parameter
//! `gp.amplitude_sharing`): [`AmplitudeSharing::PerAxis`] (the default) or
//! [`AmplitudeSharing::PerStep`], where the three axes of step n share σ_n and so the
//! noise ρσ_n — but also the latent σ, which then undercovers the axis that varies
//! most (measured on the tuning seeds in docs/design.md §5; it is not the default).
//! The rest of this doc describes a noise per output; [`step_noise`] the other.
//!
//! With [`GpSettings::optimize`] the amplitudes take, in closed form, their
//! maximum-likelihood value given ℓ and ρ plus a floor: for a group of g outputs
//! sharing one (g = 3 or 1), `σ̂² = Σ_m r_mᵀ K̃⁻¹ r_m / (g D) + ε²` (`r` are the
//! residuals against the prior mean, ε = [`AMPLITUDE_FLOOR`]). That is exactly the
//! maximiser of the likelihood times the prior `p(σ²) ∝ exp(−g D ε² / (2σ²))`; the
//! floor keeps outputs with zero residual — every demonstration's start — well
//! defined. With the same ℓ and ρ, sharing changes the amplitudes, not the means.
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
//! is a small projected BFGS in log space (4 parameters, in [`fit`]). Each length
//! scale is bounded by [`MAX_LENGTH_PER_RANGE`] = 2 times the contexts' range along
//! its axis (never below the prior median), DiceKriging's default: longer, the
//! squared exponential is a trend the data cannot tell from one, and next to the
//! linear term of decision 6 the fit drifted there and read confident across E3's
//! whole workspace (docs/design.md §5).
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
//! ([`AmplitudeTreatment::MaximumLikelihood`]) ignores that σ̂² is estimated from
//! g·D residuals — with D = 1-3 it can be far too small. The default,
//! [`AmplitudeTreatment::Marginalised`], integrates each amplitude out under a weak
//! scaled-inverse-χ² prior (ν₀ = [`MARGINAL_PRIOR_DOF`] pseudo-observation of
//! amplitude σ₀ = [`MARGINAL_PRIOR_STD`]): the prediction becomes Student-t with
//! ν₀ + g·D degrees of freedom, heavier-tailed the fewer the demonstrations. It is
//! reported as the Gaussian σ with the same expected absolute error, so Eq. 5 still
//! reads as "expected summed error / √(2/π)" and u_trig keeps its meaning; with one
//! demonstration and amplitudes per axis that is exactly √(π/2) ≈ 1.25 times the ML
//! σ, and the factor falls to 1 as g·D grows. The hyperparameter fit (decision 2) is the same for both.
//! The measured effect of the two treatments in closed loop is in docs/design.md §5.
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
//! **Decision 6 — a kernel term linear in the context** ([`GpSettings::linear_weight`],
//! FMU parameter `gp.linear_weight`): `k̃(a, b) = exp(−½ (a − b)ᵀW(a − b)) + w (a − s)ᵀ(b − s) / R²`
//! with s the demonstrations' mean start and R their mean reach ([`LinearTerm`]). A
//! reach is largely a movement towards its goal, which a path linear in the goal
//! describes; the squared exponential about a constant prior mean (decision 3) has to
//! learn that slope goal by goal. With the term, the slope is a random variable of
//! prior variance σ²_{n,a} w / R² per output that the demonstrations pin, so it still
//! leaves a large σ far from every demonstration (unlike a prior mean that heads for
//! the goal, which was measured to make the robot overconfident; docs/design.md §5).
//! Dividing by R² keeps decision 5's equivariance, and s and R are fixed when the
//! kernel is fitted, so that adding a demonstration keeps the kernel. The prior
//! variance of a query is then `k̃(x, x) = 1 + w |x − s|²/R²`, not 1. ℓ and ρ are fitted
//! with w held; w = 0 is the squared exponential of Eq. 1 alone.
//!
//! **Fixed hyperparameters** (`optimize = false`): a plain GP per step and axis, with
//! `signal_std` and `noise_std` absolute for every output (ρ = noise/signal). This is
//! the case the independent numpy implementation in `tests/reference/` checks.
//!
//! **Large libraries.** Above [`crate::sparse::EXACT_MAX_DEMOS`] demonstrations the
//! posterior of Eq. 3-4 is the DTC approximation on a few hundred inducing contexts
//! ([`crate::sparse`]), so loading, adding and predicting stay bounded; the shared
//! hyperparameters and the amplitudes' closed form are those of the decisions above.
//!
//! **No demonstrations**: the prediction is the prior — mean at the origin of the
//! frame (there is no start yet to anchor it), standard deviation
//! `initial.signal_std` for every step and axis, so `u = 3 · signal_std`.
//!
//! The modules: [`kernel`] the settings and the shared kernel `K̃`, [`trajectory`] the
//! 3·N GPs ([`TrajectoryGp`]), [`step_noise`] their posterior with a noise per step,
//! [`amplitude`] the amplitudes' estimate and predictive distribution (decision 4),
//! [`fit`] the MAP fit of ℓ and ρ (decision 2), and
//! `linalg` the one place that calls faer's dense kernels (also for [`crate::sparse`]).

pub mod amplitude;
pub mod fit;
pub mod kernel;
pub(crate) mod linalg;
pub mod step_noise;
pub mod trajectory;

use thiserror::Error;

pub use amplitude::{
    AMPLITUDE_FLOOR, MARGINAL_PRIOR_DOF, MARGINAL_PRIOR_STD, PredictiveShape,
    student_t_central_quantile,
};
pub use fit::{BRIDGE_PRIOR_LOG_STD, MAX_LENGTH_PER_RANGE, PRIOR_LOG_STD};
pub use kernel::{
    AmplitudeSharing, AmplitudeTreatment, GpSettings, Hyperparameters, LINEAR_WEIGHT, LinearTerm,
    NoiseSharing, UnitKernel,
};
pub use step_noise::{
    BRIDGE_END_SHARE, BRIDGE_PEAK_PER_REACH, STEP_NOISE_MAX_DEMOS, bridge_profile,
};
pub use trajectory::{REFERENCE_TASK_LENGTH, TrajectoryGp, TrajectoryPrediction, task_scale};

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

#[cfg(test)]
mod tests;
