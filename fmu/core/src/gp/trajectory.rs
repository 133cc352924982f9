//! The 3·N per-step GPs over the demonstrations' contexts (Eq. 2-4): one Cholesky
//! factor of `K̃` for all outputs, the whitened targets, and the batch predictions and
//! uncertainties (Eq. 5) computed from them.

use std::sync::Arc;

use faer::{Accum, Mat};
use nalgebra::Vector3;

use super::amplitude::{MARGINAL_PRIOR_DOF, PredictiveShape, group_amplitude};
use super::fit::fit_kernel;
use super::kernel::{
    AmplitudeTreatment, GpSettings, Hyperparameters, NoiseSharing, UnitKernel, capacity_for,
    kernel_matrix,
};
use super::step_noise::{STEP_NOISE_MAX_DEMOS, StepNoisePosterior, bridge_peak, bridge_profile};
use super::{GpError, linalg};
use crate::demonstration::Demonstration;
use crate::sparse::{EXACT_MAX_DEMOS, SparsePosterior};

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
    /// Shared with a running re-fit, which needs them without a copy in the step.
    demos: Arc<Vec<Demonstration>>,
    contexts: Vec<Vector3<f64>>,
    /// Constant prior mean: the mean start position (decision 3).
    prior_mean: Vector3<f64>,
    /// Lower Cholesky factor L of K̃ (D×D); empty with a sparse posterior.
    chol: Mat<f64>,
    /// L⁻¹ T, D × 3N; column `3n + a` holds step n, axis a of every demonstration.
    whitened_targets: Mat<f64>,
    /// L⁻¹ 1 (D×1): whitens the constant prior mean.
    whitened_ones: Mat<f64>,
    /// Above [`EXACT_MAX_DEMOS`] demonstrations at build: the DTC posterior
    /// ([`crate::sparse`]), which then stands in for `chol` and the whitened targets.
    sparse: Option<SparsePosterior>,
    /// With a noise per step ([`GpSettings::noise_per_step`], up to
    /// [`STEP_NOISE_MAX_DEMOS`]): the posterior that then stands in for `chol` and the
    /// whitened targets.
    step_noise: Option<StepNoisePosterior>,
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
            UnitKernel {
                linear: settings.linear_term(demos),
                ..settings.initial_kernel()
            }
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

    /// Exact up to [`EXACT_MAX_DEMOS`] demonstrations, DTC above.
    fn build(
        n_samples: usize,
        settings: GpSettings,
        kernel: UnitKernel,
        demos: Vec<Demonstration>,
    ) -> Result<TrajectoryGp, GpError> {
        let exact = demos.len() <= EXACT_MAX_DEMOS;
        Self::build_posterior(n_samples, settings, kernel, demos, exact)
    }

    pub(crate) fn build_posterior(
        n_samples: usize,
        settings: GpSettings,
        kernel: UnitKernel,
        demos: Vec<Demonstration>,
        exact: bool,
    ) -> Result<TrajectoryGp, GpError> {
        if !kernel.is_valid() {
            return Err(GpError::InvalidKernel(kernel));
        }
        let contexts: Vec<_> = demos.iter().map(Demonstration::context).collect();
        let targets = target_matrix(&demos, n_samples);
        let prior_mean = mean_start(&demos);
        let scale = task_scale(&demos);
        let per_step =
            exact && settings.noise_per_step() && (1..=STEP_NOISE_MAX_DEMOS).contains(&demos.len());
        let empty = || Mat::zeros(0, 0);
        let (chol, whitened_targets, whitened_ones, sparse, step_noise) = if per_step {
            let bridge = (settings.noise == NoiseSharing::Bridge).then(|| bridge_profile(&demos));
            let posterior = StepNoisePosterior::new(
                &kernel,
                &contexts,
                &targets,
                &prior_mean,
                scale,
                bridge.as_deref(),
            )?;
            (empty(), empty(), empty(), None, Some(posterior))
        } else if exact {
            let chol = linalg::cholesky(kernel_matrix(&kernel, &contexts))?;
            let mut whitened_targets = targets;
            linalg::solve_lower_in_place(chol.as_ref(), whitened_targets.as_mut());
            let mut whitened_ones = Mat::from_fn(demos.len(), 1, |_, _| 1.0);
            linalg::solve_lower_in_place(chol.as_ref(), whitened_ones.as_mut());
            (chol, whitened_targets, whitened_ones, None, None)
        } else {
            let sparse = SparsePosterior::new(&kernel, &contexts, &targets)?;
            (empty(), empty(), empty(), Some(sparse), None)
        };
        let mut gp = TrajectoryGp {
            settings,
            n_samples,
            kernel,
            prior_mean,
            task_scale: scale,
            demos: Arc::new(demos),
            contexts,
            chol,
            whitened_targets,
            whitened_ones,
            sparse,
            step_noise,
            amplitudes: Vec::new(),
            amplitude_mean_sum: 0.0,
        };
        gp.update_amplitudes();
        Ok(gp)
    }

    /// Adds a demonstration keeping the shared hyperparameters: the Cholesky factor is
    /// extended by one row (O(D²)), the whitened targets by one row (O(D·N)), and the
    /// amplitudes re-estimated in closed form (O(D·N)). Equal to
    /// [`TrajectoryGp::fit_with_kernel`] on all demonstrations, up to rounding. With a
    /// sparse posterior it costs O(m³ + m²·N) ([`crate::sparse`]) and keeps its
    /// inducing contexts; with a noise per step the posterior is built anew
    /// (O(D³ + D²·N), [`super::step_noise`]), per output above
    /// [`STEP_NOISE_MAX_DEMOS`].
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
        if self.step_noise.is_some() {
            let mut demos = Arc::unwrap_or_clone(std::mem::take(&mut self.demos));
            demos.push(demo.clone());
            *self = Self::build_posterior(self.n_samples, self.settings, self.kernel, demos, true)?;
            return Ok(());
        }
        if let Some(sparse) = self.sparse.as_mut() {
            let row: Vec<f64> = (0..3 * self.n_samples)
                .map(|col| demo.positions()[col / 3][col % 3])
                .collect();
            sparse
                .add(&self.kernel, &x, &row)
                .map_err(|_| GpError::NotPositiveDefinite { index: d })?;
            Arc::make_mut(&mut self.demos).push(demo.clone());
            self.contexts.push(x);
            self.prior_mean = mean_start(&self.demos);
            self.task_scale = task_scale(&self.demos);
            self.update_amplitudes();
            return Ok(());
        }
        let mut l = Mat::from_fn(d, 1, |i, _| self.kernel.covariance(&self.contexts[i], &x));
        linalg::solve_lower_in_place(self.chol.as_ref(), l.as_mut());
        let l = l.col_as_slice(0).to_vec();
        let pivot_sq = self.kernel.variance(&x) + self.kernel.noise_ratio.powi(2)
            - l.iter().map(|v| v * v).sum::<f64>();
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
        Arc::make_mut(&mut self.demos).push(demo.clone());
        self.contexts.push(x);
        self.prior_mean = mean_start(&self.demos);
        self.task_scale = task_scale(&self.demos);
        self.update_amplitudes();
        Ok(())
    }

    /// Rebuilds from all demonstrations: re-fits the shared hyperparameters when
    /// `optimize` (from the prior medians, so the result equals [`TrajectoryGp::fit`]),
    /// otherwise refactorises with the fixed ones; either way the linear term's origin
    /// and reach follow the demonstrations (decision 6).
    pub fn refit(&mut self) -> Result<(), GpError> {
        let kernel = if self.settings.optimize && !self.demos.is_empty() {
            fit_kernel(&self.demos, &self.settings)?
        } else {
            UnitKernel {
                linear: self.settings.linear_term(&self.demos),
                ..self.kernel
            }
        };
        *self = Self::build(
            self.n_samples,
            self.settings,
            kernel,
            Arc::unwrap_or_clone(std::mem::take(&mut self.demos)),
        )?;
        Ok(())
    }

    /// The whitened targets and ones of the posterior in use.
    fn whitened(&self) -> (&Mat<f64>, &Mat<f64>) {
        match &self.sparse {
            Some(sparse) => (sparse.whitened_targets(), sparse.whitened_ones()),
            None => (&self.whitened_targets, &self.whitened_ones),
        }
    }

    /// Recomputes σ_{n,a} from `s = rᵀK̃⁻¹r` of each output, summed over the outputs
    /// that share an amplitude ([`super::AmplitudeSharing`]): the whitened residuals
    /// β = L⁻¹(T − 1μ₀ᵀ) give `s = βᵀβ`; the sparse posterior's give
    /// `s = (rᵀr − βᵀβ)/ρ²`.
    fn update_amplitudes(&mut self) {
        let d = self.demos.len();
        if !self.settings.optimize || d == 0 {
            let fixed = self.settings.initial.signal_std;
            self.amplitudes = vec![Vector3::repeat(fixed); self.n_samples];
        } else if let Some(posterior) = &self.step_noise {
            // The plug-in amplitude is the joint maximum; the marginalised one integrates
            // each output's scale out with its ratio held.
            let amplitude = |m: usize| match self.settings.treatment {
                AmplitudeTreatment::MaximumLikelihood => posterior.variances()[m].sqrt(),
                AmplitudeTreatment::Marginalised => group_amplitude(
                    AmplitudeTreatment::Marginalised,
                    posterior.squared_norms()[m],
                    d,
                    self.task_scale,
                ),
            };
            self.amplitudes = (0..self.n_samples)
                .map(|n| Vector3::from_fn(|a, _| amplitude(3 * n + a)))
                .collect();
        } else {
            let (whitened_targets, whitened_ones) = self.whitened();
            let ones = whitened_ones.col_as_slice(0);
            let rho2 = self.kernel.noise_ratio * self.kernel.noise_ratio;
            let squared_norm = |col: usize| {
                let mu = self.prior_mean[col % 3];
                let whitened: f64 = whitened_targets
                    .col_as_slice(col)
                    .iter()
                    .zip(ones)
                    .map(|(t, o)| (t - o * mu).powi(2))
                    .sum();
                match &self.sparse {
                    None => whitened,
                    Some(sparse) => ((sparse.residual_squares(col, mu) - whitened) / rho2).max(0.0),
                }
            };
            let group = self.settings.sharing.group_size();
            let mut amplitudes = vec![0.0; 3 * self.n_samples];
            for (g, shared) in amplitudes.chunks_mut(group).enumerate() {
                let s: f64 = (g * group..(g + 1) * group).map(squared_norm).sum();
                let amplitude =
                    group_amplitude(self.settings.treatment, s, group * d, self.task_scale);
                shared.fill(amplitude);
            }
            self.amplitudes = amplitudes
                .chunks(3)
                .map(|step| Vector3::new(step[0], step[1], step[2]))
                .collect();
        }
        self.amplitude_mean_sum =
            self.amplitudes.iter().map(|s| s.sum()).sum::<f64>() / self.n_samples as f64;
    }

    /// The whitened cross-covariances of the contexts ([`Cross`]).
    fn whitened_cross(&self, contexts: &[Vector3<f64>]) -> Cross {
        if let Some(sparse) = &self.sparse {
            let (p, r) = sparse.cross(&self.kernel, contexts);
            let rho = self.kernel.noise_ratio;
            let weights = Mat::from_fn(r.nrows(), r.ncols(), |i, j| r[(i, j)] / rho);
            return Cross {
                prior: self.prior_variances(contexts),
                reduce: p,
                restore: Some(r),
                weights: Some(weights),
            };
        }
        let mut v = Mat::from_fn(self.demos.len(), contexts.len(), |i, c| {
            self.kernel.covariance(&self.contexts[i], &contexts[c])
        });
        linalg::solve_lower_in_place(self.chol.as_ref(), v.as_mut());
        Cross {
            prior: self.prior_variances(contexts),
            reduce: v,
            restore: None,
            weights: None,
        }
    }

    /// `k̃(x*, x*)` of every context: 1 plus the linear term's variance.
    fn prior_variances(&self, contexts: &[Vector3<f64>]) -> Vec<f64> {
        contexts.iter().map(|c| self.kernel.variance(c)).collect()
    }

    /// Mean (Eq. 3) and standard deviation (√Eq. 4) of the trajectory for every
    /// context, in one batch: one triangular solve for all contexts, one product for
    /// all means. Non-finite contexts give non-finite predictions.
    pub fn predict(&self, contexts: &[Vector3<f64>]) -> Vec<TrajectoryPrediction> {
        if let Some(posterior) = &self.step_noise {
            let w = posterior.projected_cross(&self.kernel, &self.contexts, contexts);
            let (means, variances) = posterior.moments(&w, &self.prior_variances(contexts));
            return (0..contexts.len())
                .map(|c| TrajectoryPrediction {
                    mean: (0..self.n_samples)
                        .map(|n| {
                            Vector3::from_fn(|a, _| self.prior_mean[a] + means[(c, 3 * n + a)])
                        })
                        .collect(),
                    std: (0..self.n_samples)
                        .map(|n| {
                            Vector3::from_fn(|a, _| {
                                self.amplitudes[n][a] * variances[(c, 3 * n + a)].sqrt()
                            })
                        })
                        .collect(),
                })
                .collect();
        }
        let cross = self.whitened_cross(contexts);
        let v = cross.weights();
        let (whitened_targets, whitened_ones) = self.whitened();
        let mut means = Mat::zeros(contexts.len(), 3 * self.n_samples);
        linalg::multiply(
            means.as_mut(),
            Accum::Replace,
            v.transpose(),
            whitened_targets.as_ref(),
            1.0,
        );
        let ones = whitened_ones.col_as_slice(0);
        (0..contexts.len())
            .map(|c| {
                let along_ones: f64 = v.col_as_slice(c).iter().zip(ones).map(|(a, b)| a * b).sum();
                let sd = cross.unit_variance(c).sqrt();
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

    /// Eq. 5 for every context without computing the means: when the outputs share
    /// `K̃`, `u(x*) = √(k̃(x*, x*) − vᵀv) · (1/N) Σ_n Σ_a σ_{n,a}`, O(D²) per context; with a
    /// noise per step O(D² + D·N).
    pub fn uncertainties(&self, contexts: &[Vector3<f64>]) -> Vec<f64> {
        if let Some(posterior) = &self.step_noise {
            let w = posterior.projected_cross(&self.kernel, &self.contexts, contexts);
            let (_, variances) = posterior.moments(&w, &self.prior_variances(contexts));
            return (0..contexts.len())
                .map(|c| self.eq5(|m| variances[(c, m)]))
                .collect();
        }
        let cross = self.whitened_cross(contexts);
        (0..contexts.len())
            .map(|c| cross.unit_variance(c).sqrt() * self.amplitude_mean_sum)
            .collect()
    }

    /// Eq. 5 from each output's unit posterior variance (output m = 3n + a):
    /// `(1/N) Σ_n Σ_a σ_{n,a} √var_m`.
    fn eq5(&self, unit_variance: impl Fn(usize) -> f64) -> f64 {
        let sum: f64 = (0..self.n_samples)
            .map(|n| {
                (0..3)
                    .map(|a| self.amplitudes[n][a] * unit_variance(3 * n + a).max(0.0).sqrt())
                    .sum::<f64>()
            })
            .sum();
        sum / self.n_samples as f64
    }

    /// The uncertainty (Eq. 5) of every context after one more demonstration at each
    /// of them, before that demonstration exists: entry (c, j) is `u` at context j
    /// after a demonstration at context c, with the hyperparameters, amplitudes and
    /// ratios kept. The posterior variance does not depend on the demonstrated
    /// positions (Eq. 4), and conditioning output m on one more observation at c turns
    /// its unit posterior covariance `C` into `C_jj − C_jc² / (C_cc + r_m)`, r_m its
    /// noise-to-signal ratio. With fixed hyperparameters this equals adding any
    /// demonstration at c; with fitted ones the amplitudes will move with the new
    /// positions, which nothing can know in advance.
    pub fn uncertainties_after_demonstration(&self, contexts: &[Vector3<f64>]) -> Mat<f64> {
        let n = contexts.len();
        let prior = Mat::from_fn(n, n, |i, j| {
            self.kernel.covariance(&contexts[i], &contexts[j])
        });
        let reduced = |cov: &Mat<f64>, ratio: f64, c: usize, j: usize| {
            cov[(j, j)] - cov[(j, c)] * cov[(j, c)] / (cov[(c, c)].max(0.0) + ratio)
        };
        if let Some(posterior) = &self.step_noise {
            let w = posterior.projected_cross(&self.kernel, &self.contexts, contexts);
            let covariances: Vec<Mat<f64>> = (0..3 * self.n_samples)
                .map(|m| posterior.unit_covariance(m, &prior, &w))
                .collect();
            let ratios = posterior.ratios();
            return Mat::from_fn(n, n, |c, j| {
                self.eq5(|m| reduced(&covariances[m], ratios[m], c, j))
            });
        }
        let cov = self.posterior_unit_covariance(contexts, prior);
        let ratio = self.kernel.noise_ratio.powi(2);
        Mat::from_fn(n, n, |c, j| {
            self.amplitude_mean_sum * reduced(&cov, ratio, c, j).max(0.0).sqrt()
        })
    }

    /// The posterior covariance of the unit-amplitude latent function between the
    /// contexts, `k̃(X*, X*) − Vᵀ V` (C × C), given `prior` = k̃(X*, X*), when the outputs
    /// share `K̃`. Multiplying by σ²_{n,a} gives the posterior covariance of output
    /// (n, a).
    fn posterior_unit_covariance(&self, contexts: &[Vector3<f64>], prior: Mat<f64>) -> Mat<f64> {
        let cross = self.whitened_cross(contexts);
        let mut cov = prior;
        let v = &cross.reduce;
        linalg::multiply(cov.as_mut(), Accum::Add, v.transpose(), v.as_ref(), -1.0);
        if let Some(r) = &cross.restore {
            linalg::multiply(cov.as_mut(), Accum::Add, r.transpose(), r.as_ref(), 1.0);
        }
        cov
    }

    /// `(1/N) Σ_n Σ_a σ_{n,a}`: the uncertainty (Eq. 5) of a context whose unit
    /// posterior variance is 1, i.e. `u = scale · √(unit variance)`.
    pub fn uncertainty_scale(&self) -> f64 {
        self.amplitude_mean_sum
    }

    /// The number of inducing contexts of the sparse posterior ([`crate::sparse`]);
    /// `None` when the posterior is exact.
    pub fn n_inducing(&self) -> Option<usize> {
        self.sparse.as_ref().map(SparsePosterior::n_inducing)
    }

    /// An exact posterior that has grown beyond [`EXACT_MAX_DEMOS`] by additions:
    /// rebuilding it (on the re-fit worker) makes it sparse.
    pub fn needs_rebuild(&self) -> bool {
        self.sparse.is_none() && self.demos.len() > EXACT_MAX_DEMOS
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

    /// The demonstrations without copying them (for a worker thread); the next
    /// [`TrajectoryGp::add`] copies them while the worker still holds them.
    pub fn shared_demonstrations(&self) -> Arc<Vec<Demonstration>> {
        Arc::clone(&self.demos)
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
    /// is `ρ` times it, or with the bridge-shaped noise ρ times its peak's scale
    /// (R/3, the peak of [`super::bridge_profile`] without its floor).
    pub fn hyperparameters(&self) -> Hyperparameters {
        let signal_std = if self.settings.optimize && !self.demos.is_empty() {
            let sq: f64 = self.amplitudes.iter().map(|a| a.norm_squared()).sum();
            (sq / (3 * self.n_samples) as f64).sqrt()
        } else {
            self.settings.initial.signal_std
        };
        let noise_scale =
            if self.step_noise.is_some() && self.settings.noise == NoiseSharing::Bridge {
                bridge_peak(self.task_scale)
            } else {
                signal_std
            };
        Hyperparameters {
            length_scales: self.kernel.length_scales,
            signal_std,
            noise_std: self.kernel.noise_ratio * noise_scale,
        }
    }
}

/// What predictions need of a set of contexts X*. Exact posterior: `reduce` is
/// `V = L⁻¹ k̃(X, X*)` (D × C), which also weighs the whitened targets, and the unit
/// posterior covariance is `k̃(X*, X*) − VᵀV`. Sparse posterior: `reduce` is `P`,
/// `restore` is `R` and `weights` is `R/ρ` ([`crate::sparse`]); the covariance is
/// `k̃(X*, X*) − PᵀP + RᵀR`. `prior` is the diagonal of `k̃(X*, X*)`.
struct Cross {
    prior: Vec<f64>,
    reduce: Mat<f64>,
    restore: Option<Mat<f64>>,
    weights: Option<Mat<f64>>,
}

impl Cross {
    /// The weights of the whitened targets for the means (Eq. 3).
    fn weights(&self) -> &Mat<f64> {
        self.weights.as_ref().unwrap_or(&self.reduce)
    }

    /// Unit posterior variance of context `c` (Eq. 4 / σ²), clamped at 0 against
    /// rounding.
    fn unit_variance(&self, c: usize) -> f64 {
        let reduced = self.prior[c]
            - self
                .reduce
                .col_as_slice(c)
                .iter()
                .map(|x| x * x)
                .sum::<f64>();
        match &self.restore {
            None => reduced.max(0.0),
            Some(r) => (reduced + r.col_as_slice(c).iter().map(|x| x * x).sum::<f64>()).max(0.0),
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

impl TrajectoryGp {
    /// The distribution the reported σ describes: Student-t with ν₀ + g·D degrees of
    /// freedom (g outputs share an amplitude) when the amplitudes are marginalised and
    /// fitted, else Gaussian.
    pub fn predictive_shape(&self) -> PredictiveShape {
        let d = self.demos.len();
        match self.settings.treatment {
            AmplitudeTreatment::Marginalised if self.settings.optimize && d > 0 => {
                PredictiveShape::StudentT {
                    dof: MARGINAL_PRIOR_DOF + self.settings.sharing.group_size() * d,
                }
            }
            _ => PredictiveShape::Gaussian,
        }
    }
}

/// The length of the task that the metric prior settings refer to (m): the `gp.*`
/// length-scale prior medians ([`GpSettings::initial`]), [`super::AMPLITUDE_FLOOR`]
/// and [`super::MARGINAL_PRIOR_STD`] are the values for demonstrations that reach this
/// far from their start, and a fit scales them by [`task_scale`] (decision 5). 0.45 m
/// is the mean reach of the assembly scenario's demonstrations, on which they were
/// chosen.
pub const REFERENCE_TASK_LENGTH: f64 = 0.45;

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

pub(super) fn mean_start(demos: &[Demonstration]) -> Vector3<f64> {
    if demos.is_empty() {
        return Vector3::zeros();
    }
    demos.iter().map(Demonstration::start).sum::<Vector3<f64>>() / demos.len() as f64
}

/// `T` (D × 3N): row d is demonstration d, column `3n + a` is step n, axis a.
fn target_matrix(demos: &[Demonstration], n_samples: usize) -> Mat<f64> {
    Mat::from_fn(demos.len(), 3 * n_samples, |d, col| {
        demos[d].positions()[col / 3][col % 3]
    })
}
