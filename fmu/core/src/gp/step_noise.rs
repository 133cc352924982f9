//! The exact posterior with a noise per time step shared by its three axes
//! ([`super::NoiseSharing::Bridge`] and [`super::NoiseSharing::PerStep`], decision 1
//! in [`super`]).
//!
//! Output m = (n, a) has the covariance `σ²_m k̃(X, X) + τ²_n I`, with the step's noise
//! - `τ_n = ρ b_n` for the bridge: `b_n = (R/3)(4ŝ_n(1 − ŝ_n) + f₀)` ([`bridge_profile`]),
//!   ŝ_n the demonstrations' mean arc-length progress at step n and R their mean reach.
//!   Start and goal are the same for every demonstration of a context, so a teacher's
//!   variability is a bridge along the path, largest midway, and not tied to how much
//!   the path varies with the context;
//! - `τ_n = ρ · rms_a σ_{n,a}` for a noise tied to the amplitudes (the model before).
//!
//! Written per output, `σ²_m (k̃ + r_m I)` with the ratio `r_m = τ²_n / σ²_m`, which
//! differs between the axes of a step. One
//! eigendecomposition `k̃(X, X) = U diag(λ) Uᵀ` of the noise-free unit kernel serves
//! them all, since `(k̃ + r I)⁻¹ = U diag(1/(λ + r)) Uᵀ` for every r: with
//! `z_m = Uᵀ(t_m − μ₀ 1)` and `w = Uᵀ k̃(X, x*)`, Eq. 3-4 become
//! `μ_m(x*) = μ₀ + Σ_i w_i z_{m,i}/(λ_i + r_m)` and
//! `σ²_m(x*) = σ²_m (k̃(x*, x*) − Σ_i w_i²/(λ_i + r_m))`, O(D) per output once w is
//! known.
//!
//! The variances `v_m = σ²_m` of a step maximise, jointly, its three outputs' log
//! likelihood times the amplitude prior of decision 1 (`exp(−D ε²/(2v))`)
//! (`joint_variances`, Newton's method on three numbers; with the bridge the three
//! are independent, since τ_n does not depend on them).
//! The plug-in amplitude is `√v_m`; the marginalised one (decision 4) integrates each
//! output's scale out with its ratio `r_m` held, from `s_m = Σ_i z²_{m,i}/(λ_i + r_m)`.
//!
//! The hyperparameters ℓ and ρ maximise this model's profile posterior
//! (`profile_objective`); because the variances sit at their maximum, its gradient is
//! the partial one (envelope theorem) and analytic. On the tuning seeds the noise per
//! step, unlike a noise per output, calibrates E2, and the bridge also the first
//! quarter of the path and a teacher with a wider bow (docs/design.md §5). Adding a
//! demonstration computes the decomposition anew (O(D³)), so the model is used up to
//! [`STEP_NOISE_MAX_DEMOS`] demonstrations and a noise per output above.

use faer::{Accum, Mat};
use nalgebra::{Matrix3, Vector3};

use super::amplitude::AMPLITUDE_FLOOR;
use super::kernel::UnitKernel;
use super::trajectory::REFERENCE_TASK_LENGTH;
use super::{GpError, linalg};
use crate::demonstration::{Demonstration, MIN_PATH_LENGTH};

/// The bridge's scale `b` at its peak, as a share of the demonstrations' mean reach R:
/// with ρ at its prior median (0.05) the teacher's variability midway is R/60, 7.5 mm
/// at the assembly's 0.45 m (chosen on the tuning seeds among R/4.5, R/3 and R/2.25;
/// docs/design.md §5).
pub const BRIDGE_PEAK_PER_REACH: f64 = 1.0 / 3.0;

/// The bridge's noise at the path's start and goal, as a share of its peak: greater than
/// zero, so that `v λ + τ²` stays positive where λ is 0.
pub const BRIDGE_END_SHARE: f64 = 0.02;

/// `b_n` of [`super::NoiseSharing::Bridge`] for every step (N), in metres:
/// `(R · BRIDGE_PEAK_PER_REACH)(4ŝ_n(1 − ŝ_n) + BRIDGE_END_SHARE)`, with ŝ_n the
/// demonstrations' mean share of their path length covered by step n (a demonstration
/// that does not move counts as moving evenly) and R their mean reach (decision 5),
/// at least [`MIN_PATH_LENGTH`]. Empty without demonstrations.
pub fn bridge_profile(demos: &[Demonstration]) -> Vec<f64> {
    let Some(n) = demos.first().map(Demonstration::n_samples) else {
        return Vec::new();
    };
    let mut progress = vec![0.0; n];
    for demo in demos {
        let positions = demo.positions();
        let mut covered = vec![0.0; n];
        for k in 1..n {
            covered[k] = covered[k - 1] + (positions[k] - positions[k - 1]).norm();
        }
        let length = covered[n - 1];
        for (k, p) in progress.iter_mut().enumerate() {
            *p += if length > 0.0 {
                covered[k] / length
            } else {
                k as f64 / (n - 1) as f64
            };
        }
    }
    let peak = bridge_peak(super::trajectory::task_scale(demos));
    progress
        .iter()
        .map(|p| {
            let s = p / demos.len() as f64;
            peak * (4.0 * s * (1.0 - s) + BRIDGE_END_SHARE)
        })
        .collect()
}

/// The bridge's scale at its peak, `R · BRIDGE_PEAK_PER_REACH`, for demonstrations of
/// [`super::task_scale`] `scale`: R = scale · [`REFERENCE_TASK_LENGTH`], their mean
/// reach, at least [`MIN_PATH_LENGTH`]. Movements that come back to their start have
/// no reach; their path is at least that long, which then sets the scale.
pub(super) fn bridge_peak(scale: f64) -> f64 {
    let reach = (REFERENCE_TASK_LENGTH * scale).max(MIN_PATH_LENGTH);
    BRIDGE_PEAK_PER_REACH * reach
}

/// Up to this many demonstrations an exact GP shares a noise per step; above it the
/// noise is per output, whose additions are O(D²) rather than O(D³).
pub const STEP_NOISE_MAX_DEMOS: usize = 100;

#[derive(Debug, Clone)]
pub(super) struct StepNoisePosterior {
    /// U, the eigenvectors of `k̃(X, X)` as columns (D×D).
    basis: Mat<f64>,
    /// `z_{m,i}/(λ_i + r_m)` (D × 3N): the weights of w for the means.
    mean_weights: Mat<f64>,
    /// `1/(λ_i + r_m)` (D × 3N): the weights of w² for the unit variances.
    variance_weights: Mat<f64>,
    /// `r_m` per output (3N).
    ratios: Vec<f64>,
    /// `s_m(r_m)` per output (3N): the marginalised amplitudes' closed form.
    squared_norms: Vec<f64>,
    /// The joint maximum-likelihood variances `v_m` (3N): the plug-in amplitudes².
    variances: Vec<f64>,
}

impl StepNoisePosterior {
    /// The posterior of D ≥ 1 demonstrations: `targets` is D × 3N (column `3n + a`),
    /// `prior_mean` the constant prior mean, `scale` the task's scale (decision 5),
    /// `bridge` the [`bridge_profile`] (N) or `None` for a noise tied to the amplitudes.
    pub(super) fn new(
        kernel: &UnitKernel,
        contexts: &[Vector3<f64>],
        targets: &Mat<f64>,
        prior_mean: &Vector3<f64>,
        scale: f64,
        bridge: Option<&[f64]>,
    ) -> Result<StepNoisePosterior, GpError> {
        let d = contexts.len();
        let m = targets.ncols();
        let residuals = Mat::from_fn(d, m, |i, col| targets[(i, col)] - prior_mean[col % 3]);
        let Eigenbasis {
            lambda,
            basis,
            projected,
            squares,
            ..
        } = Eigenbasis::new(kernel, contexts, &residuals)
            .ok_or(GpError::NotPositiveDefinite { index: d - 1 })?;
        let noise = StepNoise::new(kernel.noise_ratio, bridge);
        let variances = joint_variances(&lambda, &squares, noise, AMPLITUDE_FLOOR * scale, None);
        let ratios: Vec<f64> = variances
            .chunks(3)
            .enumerate()
            .flat_map(|(step, v)| {
                let tau2 = noise.variance(step, [v[0], v[1], v[2]]);
                v.iter().map(move |v| tau2 / v)
            })
            .collect();
        let variance_weights = Mat::from_fn(d, m, |i, col| 1.0 / (lambda[i] + ratios[col]));
        let mean_weights = Mat::from_fn(d, m, |i, col| {
            projected[(i, col)] * variance_weights[(i, col)]
        });
        let squared_norms = (0..m)
            .map(|col| {
                (0..d)
                    .map(|i| projected[(i, col)] * mean_weights[(i, col)])
                    .sum()
            })
            .collect();
        Ok(StepNoisePosterior {
            basis,
            mean_weights,
            variance_weights,
            ratios,
            squared_norms,
            variances,
        })
    }

    /// `s_m = r_mᵀ (k̃ + r_m I)⁻¹ r_m` of every output (3N).
    pub(super) fn squared_norms(&self) -> &[f64] {
        &self.squared_norms
    }

    /// The joint maximum-likelihood variances of every output (3N).
    pub(super) fn variances(&self) -> &[f64] {
        &self.variances
    }

    /// `r_m` of every output (3N).
    pub(super) fn ratios(&self) -> &[f64] {
        &self.ratios
    }

    /// `W = Uᵀ k̃(X, X*)` (D × C).
    pub(super) fn projected_cross(
        &self,
        kernel: &UnitKernel,
        contexts: &[Vector3<f64>],
        queries: &[Vector3<f64>],
    ) -> Mat<f64> {
        let cross = Mat::from_fn(contexts.len(), queries.len(), |i, c| {
            kernel.covariance(&contexts[i], &queries[c])
        });
        let mut w = Mat::zeros(contexts.len(), queries.len());
        linalg::multiply(
            w.as_mut(),
            Accum::Replace,
            self.basis.transpose(),
            cross.as_ref(),
            1.0,
        );
        w
    }

    /// The posterior mean minus the prior mean (C × 3N) and the unit posterior
    /// variances, clamped at 0 against rounding (C × 3N), of the queries whose
    /// [`StepNoisePosterior::projected_cross`] is `w` and whose unit prior variances
    /// `k̃(x*, x*)` are `prior` (C).
    pub(super) fn moments(&self, w: &Mat<f64>, prior: &[f64]) -> (Mat<f64>, Mat<f64>) {
        let (c, m) = (w.ncols(), self.mean_weights.ncols());
        let mut means = Mat::zeros(c, m);
        linalg::multiply(
            means.as_mut(),
            Accum::Replace,
            w.transpose(),
            self.mean_weights.as_ref(),
            1.0,
        );
        let squared = Mat::from_fn(w.nrows(), c, |i, j| w[(i, j)] * w[(i, j)]);
        let mut variances = Mat::from_fn(c, m, |row, _| prior[row]);
        linalg::multiply(
            variances.as_mut(),
            Accum::Add,
            squared.transpose(),
            self.variance_weights.as_ref(),
            -1.0,
        );
        for col in 0..m {
            for row in 0..c {
                variances[(row, col)] = variances[(row, col)].max(0.0);
            }
        }
        (means, variances)
    }

    /// The unit posterior covariance of output m between the queries,
    /// `k̃(X*, X*) − Wᵀ diag(1/(λ + r_m)) W` (C × C), given their prior covariances
    /// `prior` = k̃(X*, X*) and [`StepNoisePosterior::projected_cross`] `w`.
    pub(super) fn unit_covariance(
        &self,
        output: usize,
        prior: &Mat<f64>,
        w: &Mat<f64>,
    ) -> Mat<f64> {
        let weights = self.variance_weights.col_as_slice(output);
        let scaled = Mat::from_fn(w.nrows(), w.ncols(), |i, j| w[(i, j)] * weights[i].sqrt());
        let mut cov = prior.clone();
        linalg::multiply(
            cov.as_mut(),
            Accum::Add,
            scaled.transpose(),
            scaled.as_ref(),
            -1.0,
        );
        cov
    }
}

/// The noise-free unit kernel `k̃(X, X) = U diag(λ) Uᵀ` of the contexts and the
/// residuals `r` (D × 3N) in its basis: `z = Uᵀ r` and `z²`.
struct Eigenbasis {
    /// λ, clamped at 0: the matrix is positive semi-definite, and rounding may leave
    /// its zero eigenvalues slightly negative.
    lambda: Vec<f64>,
    basis: Mat<f64>,
    projected: Mat<f64>,
    squares: Mat<f64>,
}

impl Eigenbasis {
    /// `None` if the eigendecomposition does not converge.
    fn new(kernel: &UnitKernel, contexts: &[Vector3<f64>], residuals: &Mat<f64>) -> Option<Self> {
        let (d, m) = (residuals.nrows(), residuals.ncols());
        let unit = Mat::from_fn(d, d, |i, j| kernel.covariance(&contexts[i], &contexts[j]));
        let (values, basis) = linalg::symmetric_eigen(&unit)?;
        let mut projected = Mat::zeros(d, m);
        linalg::multiply(
            projected.as_mut(),
            Accum::Replace,
            basis.transpose(),
            residuals.as_ref(),
            1.0,
        );
        let squares = Mat::from_fn(d, m, |i, col| projected[(i, col)].powi(2));
        Some(Eigenbasis {
            lambda: values.iter().map(|v| v.max(0.0)).collect(),
            basis,
            projected,
            squares,
        })
    }
}

/// The noise variance τ²_n of a step (module doc).
#[derive(Debug, Clone, Copy)]
struct StepNoise<'a> {
    rho2: f64,
    /// The bridge profile b (N), or `None` for `τ²_n = ρ² mean_a v_{n,a}`.
    bridge: Option<&'a [f64]>,
}

impl<'a> StepNoise<'a> {
    fn new(rho: f64, bridge: Option<&'a [f64]>) -> Self {
        StepNoise {
            rho2: rho * rho,
            bridge,
        }
    }

    /// τ²_n given the step's three variances.
    fn variance(&self, step: usize, v: [f64; 3]) -> f64 {
        match self.bridge {
            Some(b) => self.rho2 * b[step] * b[step],
            None => self.rho2 * (v[0] + v[1] + v[2]) / 3.0,
        }
    }

    /// ∂τ²_n/∂v_{n,a}, the same for the three axes.
    fn slope(&self) -> f64 {
        match self.bridge {
            Some(_) => 0.0,
            None => self.rho2 / 3.0,
        }
    }
}

/// The joint maximum, step by step, of the outputs' log likelihood plus the
/// amplitude prior in the variances `v_m = σ²_m` (3N) with the step noise `noise`:
/// Newton's method in ln v on the three variances of a step, from `start` (3N) or
/// else the per-output closed form (ratio ρ²). `squares` are `z²` (D × 3N), `floor`
/// is ε.
fn joint_variances(
    lambda: &[f64],
    squares: &Mat<f64>,
    noise: StepNoise,
    floor: f64,
    start: Option<&[f64]>,
) -> Vec<f64> {
    let d = squares.nrows();
    let rho2 = noise.rho2;
    let mut variances = Vec::with_capacity(squares.ncols());
    for step in 0..squares.ncols() / 3 {
        let columns = [0, 1, 2].map(|a| squares.col_as_slice(3 * step + a));
        let likelihood = StepLikelihood {
            lambda,
            squares: columns,
            noise,
            step,
            prior: d as f64 * floor * floor,
        };
        let closed_form = |a: usize| {
            let s: f64 = columns[a]
                .iter()
                .zip(lambda)
                .map(|(z, l)| z / (l + rho2))
                .sum();
            s / d as f64 + floor * floor
        };
        let first = std::array::from_fn(|a| match start {
            Some(start) => start[3 * step + a],
            None => closed_form(a),
        });
        variances.extend(likelihood.maximise(first));
    }
    variances
}

/// The log likelihood plus amplitude prior of one step's three outputs as a function
/// of their variances, in the eigenbasis (module doc).
struct StepLikelihood<'a> {
    lambda: &'a [f64],
    /// `z²` of the three axes (D each).
    squares: [&'a [f64]; 3],
    noise: StepNoise<'a>,
    step: usize,
    /// `D ε²`: the amplitude prior is `exp(−D ε² / (2 v))` (decision 1).
    prior: f64,
}

/// Newton's method stops when no ln v moves by more than this, or after
/// [`MAX_NEWTON_ITERATIONS`].
const NEWTON_TOLERANCE: f64 = 1e-10;
/// A Newton step on a concave region shorter than this (in ln v) is taken without a
/// line search.
const TRUSTED_STEP: f64 = 0.1;
const MAX_NEWTON_ITERATIONS: usize = 100;

impl StepLikelihood<'_> {
    fn noise(&self, v: &[f64; 3]) -> f64 {
        self.noise.variance(self.step, *v)
    }

    fn value(&self, v: &[f64; 3]) -> f64 {
        let t = self.noise(v);
        (0..3)
            .map(|a| {
                let data: f64 = self.squares[a]
                    .iter()
                    .zip(self.lambda)
                    .map(|(z2, l)| {
                        let c = v[a] * l + t;
                        -0.5 * (c.ln() + z2 / c)
                    })
                    .sum();
                data - 0.5 * self.prior / v[a]
            })
            .sum()
    }

    /// The gradient and Hessian in u = ln v.
    fn derivatives(&self, v: &[f64; 3]) -> (Vector3<f64>, Matrix3<f64>) {
        let t = self.noise(v);
        let k = self.noise.slope();
        // Per axis: Σ g λ, Σ g, Σ h λ², Σ h λ and Σ h, with g = ∂/∂c and h = ∂²/∂c² of
        // the per-eigenvalue terms −½(ln c + z²/c), c = v_a λ + τ².
        let mut sums = [[0.0; 5]; 3];
        for (a, sum) in sums.iter_mut().enumerate() {
            for (z2, l) in self.squares[a].iter().zip(self.lambda) {
                let c = v[a] * l + t;
                let g = 0.5 * (z2 / (c * c) - 1.0 / c);
                let h = 0.5 / (c * c) - z2 / (c * c * c);
                sum[0] += g * l;
                sum[1] += g;
                sum[2] += h * l * l;
                sum[3] += h * l;
                sum[4] += h;
            }
        }
        // ∂c_{a,i}/∂v_b = δ_ab λ_i + k with k = ∂τ²/∂v (ρ²/3, or 0 for the bridge).
        let g_total: f64 = sums.iter().map(|s| s[1]).sum();
        let h_total: f64 = sums.iter().map(|s| s[4]).sum();
        let dv =
            Vector3::from_fn(|a, _| sums[a][0] + k * g_total + 0.5 * self.prior / (v[a] * v[a]));
        let hv = Matrix3::from_fn(|a, b| {
            let diagonal = if a == b {
                sums[a][2] - self.prior / (v[a] * v[a] * v[a])
            } else {
                0.0
            };
            diagonal + k * (sums[a][3] + sums[b][3]) + k * k * h_total
        });
        let vv = Vector3::from_fn(|a, _| v[a]);
        let gu = vv.component_mul(&dv);
        let hu = Matrix3::from_fn(|a, b| vv[a] * hv[(a, b)] * vv[b]) + Matrix3::from_diagonal(&gu);
        (gu, hu)
    }

    /// The maximising variances from `start`: Newton steps on a Hessian made negative
    /// definite, halved until the likelihood does not fall.
    fn maximise(&self, start: [f64; 3]) -> [f64; 3] {
        let mut u = start.map(f64::ln);
        // The likelihood at u, evaluated only when a line search needs it.
        let mut value = None;
        for _ in 0..MAX_NEWTON_ITERATIONS {
            let v = u.map(f64::exp);
            let (gradient, hessian) = self.derivatives(&v);
            let (mut step, concave) = newton_step(&gradient, &hessian);
            let longest = step.amax();
            if concave && longest < TRUSTED_STEP {
                // Close to the maximum of a concave region Newton converges
                // quadratically: the step needs no line search, and once it is below
                // the tolerance's square root the next would be below the tolerance.
                u = std::array::from_fn(|a| u[a] + step[a]);
                value = None;
                if longest < NEWTON_TOLERANCE.sqrt() {
                    break;
                }
                continue;
            }
            if longest > 2.0 {
                step *= 2.0 / longest;
            }
            let current = value.unwrap_or_else(|| self.value(&v));
            let mut accepted = None;
            let mut length = 1.0;
            for _ in 0..40 {
                let candidate: [f64; 3] = std::array::from_fn(|a| u[a] + length * step[a]);
                let candidate_value = self.value(&candidate.map(f64::exp));
                if candidate_value >= current - 1e-14 * current.abs() {
                    accepted = Some((candidate, candidate_value));
                    break;
                }
                length *= 0.5;
            }
            let Some((next, next_value)) = accepted else {
                break;
            };
            let moved = (0..3).fold(0.0f64, |m, a| m.max((next[a] - u[a]).abs()));
            u = next;
            value = Some(next_value);
            if moved < NEWTON_TOLERANCE {
                break;
            }
        }
        u.map(f64::exp)
    }
}

/// The Newton step `−H⁻¹g` where the Hessian is negative definite (a Cholesky factor
/// of −H exists), else the saddle-free step that gives every eigendirection the
/// magnitude of its curvature, so that a direction of positive curvature is climbed.
/// Also whether the Hessian was negative definite.
fn newton_step(gradient: &Vector3<f64>, hessian: &Matrix3<f64>) -> (Vector3<f64>, bool) {
    if let Some(factor) = (-hessian).cholesky() {
        return (factor.solve(gradient), true);
    }
    let eigen = hessian.symmetric_eigen();
    let floor = 1e-10 * eigen.eigenvalues.amax() + 1e-300;
    let along = (eigen.eigenvectors.transpose() * gradient)
        .component_div(&eigen.eigenvalues.map(|w| w.abs().max(floor)));
    (eigen.eigenvectors * along, false)
}

/// The hyperparameter fit's data term with a noise per step (decision 2 in [`super`]):
/// the log likelihood plus amplitude priors of the `residuals` (D × 3·N_fit) at the
/// joint maximum of the variances, over N_fit, and its gradient in
/// θ = (ln ℓ₁, ln ℓ₂, ln ℓ₃, ln ρ). The variances maximise the objective, so its
/// gradient is the partial one at fixed variances (envelope theorem): with
/// `C_m = v_m k̃ + τ²_n I`, `α_m = C_m⁻¹ r_m`,
/// `∂/∂ln ℓ_j = ½ tr(B ∂k̃/∂ln ℓ_j)` (`∂k̃/∂ln ℓ_j = k_SE ⊙ (Δ_j/ℓ_j)²`), `B = Σ_m v_m (α_m α_mᵀ − C_m⁻¹)
/// = U [Σ_m v_m (z̃_m z̃_mᵀ − diag(1/c_m))] Uᵀ` (`c_m = v_m λ + τ²_n`, `z̃_m = z_m / c_m`),
/// and `∂/∂ln ρ = Σ_m τ²_n Σ_i (z̃²_{m,i} − 1/c_{m,i})` (τ²_n is ρ² times a number
/// that the variances hold in both noise models). Newton's method starts from
/// `start`, the variances of a nearby θ (as the optimiser's previous evaluation), if
/// given; the maximising variances are returned with the value. `bridge` is the
/// [`bridge_profile`] on the fit steps (N_fit), or `None` for a noise tied to the
/// amplitudes. `None` if the eigendecomposition fails.
pub(super) fn profile_objective(
    kernel: &UnitKernel,
    contexts: &[Vector3<f64>],
    residuals: &Mat<f64>,
    floor: f64,
    start: Option<&[f64]>,
    bridge: Option<&[f64]>,
) -> Option<(f64, [f64; 4], Vec<f64>)> {
    let (d, m) = (residuals.nrows(), residuals.ncols());
    let n_fit = (m / 3) as f64;
    let Eigenbasis {
        lambda,
        basis,
        projected,
        squares,
    } = Eigenbasis::new(kernel, contexts, residuals)?;
    let noise = StepNoise::new(kernel.noise_ratio, bridge);
    let variances = joint_variances(&lambda, &squares, noise, floor, start);
    let prior = d as f64 * floor * floor;
    let mut value = 0.0;
    let mut rho_gradient = 0.0;
    let mut diagonal = vec![0.0; d];
    // Columns √v_m z̃_m, so that their outer products sum to Σ_m v_m z̃_m z̃_mᵀ.
    let mut scaled = Mat::zeros(d, m);
    for (step, v) in variances.chunks(3).enumerate() {
        let noise = noise.variance(step, [v[0], v[1], v[2]]);
        for (a, &variance) in v.iter().enumerate() {
            let col = 3 * step + a;
            value -= 0.5 * prior / variance;
            for i in 0..d {
                let c = variance * lambda[i] + noise;
                let whitened = projected[(i, col)] / c;
                value -= 0.5 * (c.ln() + squares[(i, col)] / c);
                rho_gradient += noise * (whitened * whitened - 1.0 / c);
                diagonal[i] += variance / c;
                scaled[(i, col)] = variance.sqrt() * whitened;
            }
        }
    }
    let mut inner = Mat::zeros(d, d);
    linalg::multiply(
        inner.as_mut(),
        Accum::Replace,
        scaled.as_ref(),
        scaled.transpose(),
        1.0,
    );
    for (i, w) in diagonal.iter().enumerate() {
        inner[(i, i)] -= w;
    }
    let mut half = Mat::zeros(d, d);
    linalg::multiply(
        half.as_mut(),
        Accum::Replace,
        basis.as_ref(),
        inner.as_ref(),
        1.0,
    );
    let mut b = Mat::zeros(d, d);
    linalg::multiply(
        b.as_mut(),
        Accum::Replace,
        half.as_ref(),
        basis.transpose(),
        1.0,
    );
    let mut gradient = [0.0; 4];
    for i in 0..d {
        for j in 0..d {
            // The linear term has no ℓ (decision 6).
            let weight = 0.5 * b[(i, j)] * kernel.squared_exponential(&contexts[i], &contexts[j]);
            for (axis, g) in gradient.iter_mut().take(3).enumerate() {
                let delta = (contexts[i][axis] - contexts[j][axis]) / kernel.length_scales[axis];
                *g += weight * delta * delta;
            }
        }
    }
    gradient[3] = rho_gradient;
    Some((value / n_fit, gradient.map(|g| g / n_fit), variances))
}
