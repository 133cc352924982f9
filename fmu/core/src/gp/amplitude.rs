//! The per-output signal amplitudes σ_{n,a}: their closed-form estimate from the
//! whitened residuals and the shape of the predictive distribution they give
//! (decisions 1 and 4 in [`super`]).

use super::AmplitudeTreatment;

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

/// The amplitude of a group of outputs that share it ([`super::AmplitudeSharing`])
/// from `s = Σ rᵀK̃⁻¹r`, the squared whitened norm of their residuals, which are
/// `observations` = group size × D ≥ 1 numbers: the maximum-likelihood value plus the
/// floor (`σ̂² = s/observations + ε²`), or the Student-t amplitude of the marginalised
/// σ²; ε and σ₀ at the task's `scale` ([`super::task_scale`], decision 5).
pub(super) fn group_amplitude(
    treatment: AmplitudeTreatment,
    s: f64,
    observations: usize,
    scale: f64,
) -> f64 {
    match treatment {
        AmplitudeTreatment::MaximumLikelihood => {
            let floor = AMPLITUDE_FLOOR * scale;
            (s / observations as f64 + floor * floor).sqrt()
        }
        AmplitudeTreatment::Marginalised => {
            marginal_amplitude(s, observations, MARGINAL_PRIOR_STD * scale)
        }
    }
}

/// The amplitude of the Student-t prediction with σ² marginalised (decision 4): with
/// the prior σ² ~ scaled-inv-χ²(ν₀, σ₀²) and `s = Σ rᵀK̃⁻¹r` of `observations`
/// residuals, the posterior is scaled-inv-χ²(ν, (ν₀σ₀² + s)/ν), ν = ν₀ + observations,
/// and the prediction is Student-t with ν degrees of freedom and scale²
/// `(ν₀σ₀² + s)/ν · (k̃(x*, x*) − vᵀv)`. The returned σ makes a Gaussian's E|e| = σ√(2/π) equal
/// the Student-t's E|e|, so Eq. 5 keeps measuring expected absolute error.
/// `prior_std` is σ₀ at the task's scale.
pub(super) fn marginal_amplitude(s: f64, observations: usize, prior_std: f64) -> f64 {
    let dof = MARGINAL_PRIOR_DOF + observations;
    let nu = dof as f64;
    let scale_sq = (MARGINAL_PRIOR_DOF as f64 * prior_std * prior_std + s) / nu;
    scale_sq.sqrt() * student_t_mean_abs(dof) / GAUSSIAN_MEAN_ABS
}

/// E|Z| = √(2/π) of a standard Gaussian.
pub(super) const GAUSSIAN_MEAN_ABS: f64 =
    std::f64::consts::FRAC_2_SQRT_PI * std::f64::consts::FRAC_1_SQRT_2;

/// E|T| of a standard Student-t with `dof` ≥ 2 degrees of freedom:
/// `2√ν Γ((ν+1)/2) / (√π (ν−1) Γ(ν/2))`. The Gamma ratio follows the recursion
/// `r(ν+2) = r(ν)·(ν+1)/ν` from r(1) = 1/√π and r(2) = √π/2, exact for integer ν
/// without a special-function crate.
pub(super) fn student_t_mean_abs(dof: usize) -> f64 {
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
/// [`super::TrajectoryGp::predict`] reports (decision 4): a Gaussian with that σ, or a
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

/// `P(|Z| < k)` of a standard Gaussian, erf(k/√2), from its Taylor series (exact to
/// rounding for the k ≤ 6 used here: the terms alternate and the largest is < 10⁵).
pub(super) fn gaussian_central_probability(k: f64) -> f64 {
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
