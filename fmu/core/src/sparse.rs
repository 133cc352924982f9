//! The GPs' posterior above [`EXACT_MAX_DEMOS`] demonstrations: the deterministic
//! training conditional (DTC, also "projected process"; Quiñonero-Candela and
//! Rasmussen, JMLR 6, 2005, Sec. 5) on m ≤ [`INDUCING_CONTEXTS`] inducing contexts Z.
//!
//! The exact posterior of Eq. 3-4 needs the D×D Cholesky factor of `K̃`: O(D³) to
//! build (12 s at D = 10 000 here), 8·D² bytes (800 MB), and every prediction and
//! every Cholesky append reads it (O(D²), about 50 ms at 10 000, against a 20 ms step).
//! DTC replaces the prior covariance of the training outputs by
//! `Q = k̃(X,Z) k̃(Z,Z)⁻¹ k̃(Z,X)`, so everything is O(m²) per context and O(m³ + m·N)
//! per added demonstration, and building costs O(D·m²). In the stable form (as in
//! GPflow's SGPR), with `L_m` the Cholesky factor of `k̃(Z,Z) + εI`,
//! `Φ = L_m⁻¹ k̃(Z,X)`, `B = I + ΦΦᵀ/ρ²`, `L_B` its factor, `p = L_m⁻¹ k̃(Z,x*)` and
//! `r = L_B⁻¹ p`:
//!
//! - unit posterior variance `1 − pᵀp + rᵀr` (Eq. 4 with `Q` for `K`),
//! - mean `μ₀ + (r/ρ)ᵀ L_B⁻¹ Φ (t − μ₀1)/ρ` (Eq. 3),
//! - `rᵀ(Q + ρ²I)⁻¹r = (rᵀr − |L_B⁻¹Φr/ρ|²)/ρ²` for the amplitudes (Woodbury).
//!
//! Φ itself is not kept: adding a demonstration adds `φφᵀ/ρ²` to `B`, `φ tᵀ` to `ΦT`
//! and refactorises the m×m `B`. The shared hyperparameters are fitted exactly on a
//! subset ([`crate::refit`]), so only the posterior is approximate.
//!
//! The inducing contexts are chosen deterministically when the posterior is built
//! (at load, at every re-fit): farthest-point sampling of the demonstrations'
//! contexts in the kernel's metric (distances divided by the length scales), from the
//! first demonstration on, stopping early when every context is within
//! [`MIN_INDUCING_SEPARATION`] of one already chosen. Demonstrations added later use
//! the same Z until the next rebuild.

use faer::{Accum, Mat};
use nalgebra::Vector3;

use crate::gp::linalg::{cholesky, multiply, solve_lower_in_place};
use crate::gp::{GpError, UnitKernel};

/// Up to this many demonstrations the GPs are exact; above, the DTC posterior. At
/// this size building the exact posterior takes about 0.1 s and an exact prediction
/// about 1 ms (docs/design.md §5).
pub const EXACT_MAX_DEMOS: usize = 1_000;
/// Most inducing contexts m: with the default length scales (0.3 m) in a reaching
/// workspace of about 0.4 × 0.8 × 0.4 m they lie a few centimetres apart, far closer
/// than the kernel varies, and an added demonstration costs a few milliseconds.
pub const INDUCING_CONTEXTS: usize = 256;
/// Farthest-point sampling stops when the farthest context is closer than this (in
/// length scales) to a chosen one: the kernel cannot tell such contexts apart
/// (correlation above 1 − 5·10⁻⁷).
pub const MIN_INDUCING_SEPARATION: f64 = 1e-3;
/// ε added to the diagonal of `k̃(Z,Z)`, whose eigenvalues decay quickly for inducing
/// contexts closer than a length scale.
const JITTER: f64 = 1e-6;

/// The DTC posterior of the 3·N GPs (module doc).
#[derive(Debug, Clone)]
pub(crate) struct SparsePosterior {
    inducing: Vec<Vector3<f64>>,
    /// `L_m`, the lower Cholesky factor of `k̃(Z,Z) + εI`.
    chol_inducing: Mat<f64>,
    /// `B = I + ΦΦᵀ/ρ²` (m×m).
    b: Mat<f64>,
    /// `L_B`.
    chol_b: Mat<f64>,
    /// `Φ T` (m × 3N) and `Φ 1` (m × 1).
    projected_targets: Mat<f64>,
    projected_ones: Mat<f64>,
    /// Per output column: `Σ_d t_d` and `Σ_d t_d²`.
    target_sums: Vec<f64>,
    target_squares: Vec<f64>,
    count: usize,
    /// `L_B⁻¹ Φ T / ρ` and `L_B⁻¹ Φ 1 / ρ`: the mean's weights, in the role of the
    /// exact posterior's whitened targets.
    whitened_targets: Mat<f64>,
    whitened_ones: Mat<f64>,
}

/// Farthest-point sampling of `contexts` in the metric of `kernel` (module doc).
fn choose_inducing(kernel: &UnitKernel, contexts: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let scaled = |a: &Vector3<f64>, b: &Vector3<f64>| -> f64 {
        (0..3)
            .map(|j| ((a[j] - b[j]) / kernel.length_scales[j]).powi(2))
            .sum()
    };
    let Some(first) = contexts.first() else {
        return Vec::new();
    };
    let mut chosen = vec![*first];
    let mut nearest: Vec<f64> = contexts.iter().map(|c| scaled(c, first)).collect();
    while chosen.len() < INDUCING_CONTEXTS {
        let (far, distance) =
            nearest
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (i, d)| {
                    if *d > best.1 { (i, *d) } else { best }
                });
        if distance.sqrt() < MIN_INDUCING_SEPARATION {
            break;
        }
        let z = contexts[far];
        for (n, c) in nearest.iter_mut().zip(contexts) {
            *n = n.min(scaled(c, &z));
        }
        chosen.push(z);
    }
    chosen
}

impl SparsePosterior {
    /// The posterior of the targets `t` (D × 3N, row d demonstration d) at `contexts`.
    pub(crate) fn new(
        kernel: &UnitKernel,
        contexts: &[Vector3<f64>],
        targets: &Mat<f64>,
    ) -> Result<SparsePosterior, GpError> {
        let inducing = choose_inducing(kernel, contexts);
        let m = inducing.len();
        let kzz = Mat::from_fn(m, m, |i, j| {
            kernel.covariance(&inducing[i], &inducing[j]) + if i == j { JITTER } else { 0.0 }
        });
        let chol_inducing = cholesky(kzz)?;
        let mut phi = Mat::from_fn(m, contexts.len(), |i, d| {
            kernel.covariance(&inducing[i], &contexts[d])
        });
        solve_lower_in_place(chol_inducing.as_ref(), phi.as_mut());
        let rho2 = kernel.noise_ratio * kernel.noise_ratio;
        let mut b = Mat::identity(m, m);
        multiply(
            b.as_mut(),
            Accum::Add,
            phi.as_ref(),
            phi.transpose(),
            1.0 / rho2,
        );
        let mut projected_targets = Mat::zeros(m, targets.ncols());
        multiply(
            projected_targets.as_mut(),
            Accum::Replace,
            phi.as_ref(),
            targets.as_ref(),
            1.0,
        );
        let projected_ones = Mat::from_fn(m, 1, |i, _| phi.row(i).iter().sum());
        let target_sums = (0..targets.ncols())
            .map(|c| targets.col_as_slice(c).iter().sum())
            .collect();
        let target_squares = (0..targets.ncols())
            .map(|c| targets.col_as_slice(c).iter().map(|t| t * t).sum())
            .collect();
        let mut posterior = SparsePosterior {
            inducing,
            chol_inducing,
            chol_b: Mat::zeros(0, 0),
            b,
            projected_targets,
            projected_ones,
            target_sums,
            target_squares,
            count: contexts.len(),
            whitened_targets: Mat::zeros(0, 0),
            whitened_ones: Mat::zeros(0, 0),
        };
        posterior.whiten(kernel.noise_ratio)?;
        Ok(posterior)
    }

    /// Refactorises `B` and recomputes the mean's weights: O(m³ + m²·N).
    fn whiten(&mut self, noise_ratio: f64) -> Result<(), GpError> {
        let chol_b = cholesky(self.b.clone()).map_err(|_| GpError::NotPositiveDefinite {
            index: self.count.saturating_sub(1),
        })?;
        let scaled =
            |m: &Mat<f64>| Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / noise_ratio);
        let mut targets = scaled(&self.projected_targets);
        solve_lower_in_place(chol_b.as_ref(), targets.as_mut());
        let mut ones = scaled(&self.projected_ones);
        solve_lower_in_place(chol_b.as_ref(), ones.as_mut());
        self.chol_b = chol_b;
        self.whitened_targets = targets;
        self.whitened_ones = ones;
        Ok(())
    }

    /// Adds a demonstration at `context` with output row `targets` (3N values); on an
    /// error the posterior is unchanged.
    pub(crate) fn add(
        &mut self,
        kernel: &UnitKernel,
        context: &Vector3<f64>,
        targets: &[f64],
    ) -> Result<(), GpError> {
        let before = self.clone();
        let mut phi = Mat::from_fn(self.inducing.len(), 1, |i, _| {
            kernel.covariance(&self.inducing[i], context)
        });
        solve_lower_in_place(self.chol_inducing.as_ref(), phi.as_mut());
        let phi = phi.col_as_slice(0);
        let rho2 = kernel.noise_ratio * kernel.noise_ratio;
        let m = phi.len();
        for j in 0..m {
            for i in 0..m {
                self.b[(i, j)] += phi[i] * phi[j] / rho2;
            }
            self.projected_ones[(j, 0)] += phi[j];
        }
        for (c, t) in targets.iter().enumerate() {
            for (i, p) in phi.iter().enumerate() {
                self.projected_targets[(i, c)] += p * t;
            }
            self.target_sums[c] += t;
            self.target_squares[c] += t * t;
        }
        self.count += 1;
        if let Err(e) = self.whiten(kernel.noise_ratio) {
            *self = before;
            return Err(e);
        }
        Ok(())
    }

    /// `p = L_m⁻¹ k̃(Z, X*)` and `r = L_B⁻¹ p` (m × C each) for the contexts.
    pub(crate) fn cross(
        &self,
        kernel: &UnitKernel,
        contexts: &[Vector3<f64>],
    ) -> (Mat<f64>, Mat<f64>) {
        let mut p = Mat::from_fn(self.inducing.len(), contexts.len(), |i, c| {
            kernel.covariance(&self.inducing[i], &contexts[c])
        });
        solve_lower_in_place(self.chol_inducing.as_ref(), p.as_mut());
        let mut r = p.clone();
        solve_lower_in_place(self.chol_b.as_ref(), r.as_mut());
        (p, r)
    }

    /// `Σ_d (t_{d,c} − μ)²` of output column `c`.
    pub(crate) fn residual_squares(&self, c: usize, mu: f64) -> f64 {
        self.target_squares[c] - 2.0 * mu * self.target_sums[c] + self.count as f64 * mu * mu
    }

    /// `L_B⁻¹ Φ T / ρ` (m × 3N).
    pub(crate) fn whitened_targets(&self) -> &Mat<f64> {
        &self.whitened_targets
    }

    /// `L_B⁻¹ Φ 1 / ρ` (m × 1).
    pub(crate) fn whitened_ones(&self) -> &Mat<f64> {
        &self.whitened_ones
    }

    /// The number of inducing contexts m.
    pub(crate) fn n_inducing(&self) -> usize {
        self.inducing.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demonstration::Demonstration;
    use crate::gp::{GpSettings, TrajectoryGp};
    use nalgebra::UnitQuaternion;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const N: usize = 8;

    /// Reaches from near home to random goals in the workspace, with a lift.
    fn demos(n: usize, seed: u64) -> Vec<Demonstration> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let start = Vector3::new(0.3, 0.0, 0.4);
                let goal = Vector3::new(
                    rng.random_range(0.3..0.7),
                    rng.random_range(-0.4..0.4),
                    rng.random_range(0.1..0.5),
                );
                let noise = rng.random_range(-0.002..0.002);
                let positions = (0..N)
                    .map(|k| {
                        let s = k as f64 / (N - 1) as f64;
                        start
                            + (goal - start) * s
                            + Vector3::z() * (0.1 * (std::f64::consts::PI * s).sin() + noise)
                    })
                    .collect();
                Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
            })
            .collect()
    }

    fn queries() -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        (0..40)
            .map(|_| {
                Vector3::new(
                    rng.random_range(0.25..0.75),
                    rng.random_range(-0.45..0.45),
                    rng.random_range(0.05..0.55),
                )
            })
            .collect()
    }

    fn built(demos: &[Demonstration], exact: bool) -> TrajectoryGp {
        let settings = GpSettings::default();
        TrajectoryGp::build_posterior(
            N,
            settings,
            settings.initial_kernel(),
            demos.to_vec(),
            exact,
        )
        .unwrap()
    }

    /// Worst mean difference (m) and worst relative uncertainty difference.
    fn disagreement(a: &TrajectoryGp, b: &TrajectoryGp) -> (f64, f64) {
        let q = queries();
        let mean = a
            .predict(&q)
            .iter()
            .zip(b.predict(&q))
            .flat_map(|(x, y)| {
                x.mean
                    .iter()
                    .zip(y.mean)
                    .map(|(m, n)| (m - n).abs().max())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max);
        let u = a
            .uncertainties(&q)
            .iter()
            .zip(b.uncertainties(&q))
            .map(|(x, y)| (x - y).abs() / y)
            .fold(0.0, f64::max);
        (mean, u)
    }

    #[test]
    fn just_above_the_switch_the_sparse_posterior_agrees_with_the_exact_one() {
        let demos = demos(EXACT_MAX_DEMOS + 1, 1);
        let sparse = TrajectoryGp::fit_with_kernel(
            &demos,
            GpSettings::default(),
            GpSettings::default().initial_kernel(),
        )
        .unwrap();
        assert_eq!(sparse.n_inducing(), Some(INDUCING_CONTEXTS));
        let exact = built(&demos, true);
        assert_eq!(exact.n_inducing(), None);
        // An exact GP this large is due for a sparse rebuild (on the re-fit worker).
        assert!(exact.needs_rebuild() && !sparse.needs_rebuild());
        let (mean, u) = disagreement(&sparse, &exact);
        assert!(mean < 1e-4, "means differ by {mean} m");
        assert!(u < 0.02, "uncertainties differ by {u} (relative)");
        // The amplitudes (rᵀK̃⁻¹r through Woodbury) agree too.
        for (a, b) in sparse.amplitudes().iter().zip(exact.amplitudes()) {
            assert!((a - b).abs().max() < 0.02 * b.max(), "{a} against {b}");
        }
    }

    #[test]
    fn adding_to_the_sparse_posterior_tracks_the_exact_one() {
        let all = demos(EXACT_MAX_DEMOS + 21, 2);
        let mut sparse = built(&all[..EXACT_MAX_DEMOS + 1], false);
        for demo in &all[EXACT_MAX_DEMOS + 1..] {
            sparse.add(demo).unwrap();
        }
        assert_eq!(sparse.n_demos(), all.len());
        let (mean, u) = disagreement(&sparse, &built(&all, true));
        assert!(mean < 1e-4, "means differ by {mean} m");
        assert!(u < 0.02, "uncertainties differ by {u} (relative)");
    }

    #[test]
    fn inducing_contexts_are_deterministic_and_distinct() {
        let kernel = GpSettings::default().initial_kernel();
        let contexts: Vec<_> = demos(2_000, 3).iter().map(Demonstration::context).collect();
        let a = choose_inducing(&kernel, &contexts);
        assert_eq!(a, choose_inducing(&kernel, &contexts));
        assert_eq!(a.len(), INDUCING_CONTEXTS);
        assert_eq!(a[0], contexts[0]);
        // Three distinct contexts repeated: three inducing contexts, not 256 copies.
        let repeated: Vec<_> = (0..1_500).map(|i| contexts[i % 3]).collect();
        assert_eq!(choose_inducing(&kernel, &repeated).len(), 3);
    }
}
