//! The settings of the GPs and the unit-amplitude kernel `K̃` that all 3·N of them
//! share (Eq. 1 with σ_f = 1; decision 1 in [`super`]).

use faer::Mat;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::GpError;
use super::trajectory::{REFERENCE_TASK_LENGTH, mean_start, task_scale};
use crate::demonstration::{Demonstration, MIN_PATH_LENGTH};
use crate::limits::{
    KERNEL_RANGE, LimitError, MAX_GP_SCALE, MAX_LINEAR_WEIGHT, MAX_N_SAMPLES, MIN_GP_SCALE,
    check_range, check_real,
};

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
    /// of [`super::REFERENCE_TASK_LENGTH`] (scaled to the task's size, decision 5).
    pub initial: Hyperparameters,
    /// At most this many time steps (evenly spaced) enter the hyperparameter
    /// objective; predictions always use all N.
    pub max_fit_steps: usize,
    /// How the per-output amplitudes enter the predictions (with `optimize`). A
    /// library file without the field was written before the choice existed, by
    /// the maximum-likelihood recipe.
    #[serde(default = "AmplitudeTreatment::maximum_likelihood")]
    pub treatment: AmplitudeTreatment,
    /// Which outputs share an amplitude (with `optimize`). A library file without the
    /// field has one amplitude per axis: written before the choice existed, or with
    /// that default, which is left out so that earlier versions still read the file.
    #[serde(
        default = "AmplitudeSharing::per_axis",
        skip_serializing_if = "AmplitudeSharing::is_per_axis"
    )]
    pub sharing: AmplitudeSharing,
    /// Which outputs share a noise (with `optimize` and amplitudes per axis). A
    /// library file without the field has a noise per output: written before the
    /// choice existed, or with that value, which is left out so that earlier versions
    /// still read the file.
    #[serde(
        default = "NoiseSharing::per_output",
        skip_serializing_if = "NoiseSharing::is_per_output"
    )]
    pub noise: NoiseSharing,
    /// The weight w of the kernel term linear in the context (decision 6 in
    /// [`super`]), relative to the task's reach; 0 is the squared exponential alone.
    /// A library file without the field was written before the term existed, or
    /// with w = 0, which is left out so that earlier versions still read the file.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub linear_weight: f64,
}

fn is_zero(w: &f64) -> bool {
    *w == 0.0
}

impl Default for GpSettings {
    fn default() -> Self {
        GpSettings {
            optimize: true,
            initial: Hyperparameters::default(),
            max_fit_steps: 100,
            treatment: AmplitudeTreatment::default(),
            sharing: AmplitudeSharing::default(),
            noise: NoiseSharing::default(),
            linear_weight: LINEAR_WEIGHT,
        }
    }
}

/// The default weight of the kernel term linear in the context ([`LinearTerm`]).
pub const LINEAR_WEIGHT: f64 = 0.2;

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
}

/// Which of the 3·N outputs share a signal amplitude when they are fitted (decision 1
/// in the module doc). The noise of an output is ρ times its amplitude, so this also
/// decides whether the noise may differ between the axes of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum AmplitudeSharing {
    /// σ_{n,a} per step and axis: an axis along which the path barely changes with the
    /// context gets a small amplitude and with it a small noise.
    #[default]
    PerAxis,
    /// σ_n per step, shared by its three axes: the noise ρσ_n of a step is the same in
    /// every direction, as a teacher's variability is, and so is the latent σ.
    PerStep,
}

impl AmplitudeSharing {
    fn per_axis() -> AmplitudeSharing {
        AmplitudeSharing::PerAxis
    }

    fn is_per_axis(&self) -> bool {
        *self == AmplitudeSharing::PerAxis
    }

    /// The number of outputs that share one amplitude: 1 or the 3 axes of a step.
    pub fn group_size(self) -> usize {
        match self {
            AmplitudeSharing::PerAxis => 1,
            AmplitudeSharing::PerStep => 3,
        }
    }
}

/// Which of the 3·N outputs share an observation noise when the amplitudes are
/// fitted per axis (decision 1 in the module doc). With amplitudes per step the two
/// are the same model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum NoiseSharing {
    /// τ_{n,a} = ρσ_{n,a}: every output has the ratio ρ, and one Cholesky factor of
    /// `K̃` serves all of them.
    PerOutput,
    /// τ_n = ρ·rms_a σ_{n,a}, shared by the three axes of step n: a teacher's
    /// variability is the same in every direction, while the latent amplitudes
    /// still differ per axis. Each output then has its own ratio τ_n²/σ²_{n,a}
    /// ([`super::step_noise`]).
    PerStep,
    /// τ_n = ρ b_n, shared by the three axes of step n, with b a bridge along the
    /// path ([`super::step_noise::bridge_profile`]): zero but for a floor at start and
    /// goal, which every demonstration of a context shares, largest midway, and not
    /// tied to how much the path varies with the context, as a teacher's variability
    /// is not. Each output has its own ratio, as with [`NoiseSharing::PerStep`].
    #[default]
    Bridge,
}

impl NoiseSharing {
    fn per_output() -> NoiseSharing {
        NoiseSharing::PerOutput
    }

    fn is_per_output(&self) -> bool {
        *self == NoiseSharing::PerOutput
    }
}

impl GpSettings {
    /// Whether the outputs of a step share a noise while their amplitudes differ, so
    /// that every output has its own noise-to-signal ratio ([`super::step_noise`]).
    pub fn noise_per_step(&self) -> bool {
        self.optimize
            && self.sharing == AmplitudeSharing::PerAxis
            && matches!(self.noise, NoiseSharing::PerStep | NoiseSharing::Bridge)
    }

    /// Checks that the hyperparameters are finite and positive, the linear weight finite
    /// and at least 0, and `max_fit_steps ≥ 2`.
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
        if !(self.linear_weight.is_finite() && self.linear_weight >= 0.0) {
            return Err(GpError::InvalidSettings(format!(
                "linear_weight must be finite and at least 0, got {}",
                self.linear_weight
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

    /// Checks the settings against the bounds of [`crate::limits`] that keep every kernel
    /// they can give storable in a library file: the hyperparameters within
    /// [[`MIN_GP_SCALE`], [`MAX_GP_SCALE`]] m, their noise-to-signal ratio (the kernel's
    /// own with `optimize` off) within [`KERNEL_RANGE`], the linear weight within
    /// [0, [`MAX_LINEAR_WEIGHT`]] and `max_fit_steps` within [2, [`MAX_N_SAMPLES`]].
    /// The FMU's parameters and a library file's settings both go through it, so
    /// settings that load also save.
    pub fn check_bounds(&self) -> Result<(), LimitError> {
        let h = &self.initial;
        for l in h.length_scales {
            check_real("gp.length_scale", l, MIN_GP_SCALE, MAX_GP_SCALE)?;
        }
        check_real("gp.signal_std", h.signal_std, MIN_GP_SCALE, MAX_GP_SCALE)?;
        check_real("gp.noise_std", h.noise_std, MIN_GP_SCALE, MAX_GP_SCALE)?;
        let (lo, hi) = KERNEL_RANGE;
        check_real(
            "gp.noise_std / gp.signal_std",
            h.noise_std / h.signal_std,
            lo,
            hi,
        )?;
        check_real(
            "gp.linear_weight",
            self.linear_weight,
            0.0,
            MAX_LINEAR_WEIGHT,
        )?;
        check_range("gp.max_fit_steps", self.max_fit_steps, 2, MAX_N_SAMPLES)
    }

    /// The unit kernel the settings describe before any fitting.
    pub fn initial_kernel(&self) -> UnitKernel {
        UnitKernel {
            length_scales: self.initial.length_scales,
            noise_ratio: self.initial.noise_std / self.initial.signal_std,
            linear: None,
        }
    }

    /// The linear term of a kernel for `demos` ([`LinearTerm`]): `None` with a weight
    /// of 0, without demonstrations, or when they reach less than the shortest
    /// demonstration ([`MIN_PATH_LENGTH`]) from their start on average: movements that
    /// come back to where they began have no slope in their goal to learn.
    pub fn linear_term(&self, demos: &[Demonstration]) -> Option<LinearTerm> {
        let reach = task_scale(demos) * REFERENCE_TASK_LENGTH;
        (self.linear_weight > 0.0 && !demos.is_empty() && reach >= MIN_PATH_LENGTH).then(|| {
            LinearTerm {
                weight: self.linear_weight,
                origin: mean_start(demos).into(),
                reach,
            }
        })
    }

    /// The prior medians of the fitted hyperparameters for a task of `scale`
    /// ([`super::task_scale`], decision 5): the length scales follow the task, the
    /// noise ratio is dimensionless.
    pub fn prior_kernel(&self, scale: f64) -> UnitKernel {
        let initial = self.initial_kernel();
        UnitKernel {
            length_scales: initial.length_scales.map(|l| l * scale),
            ..initial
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
    /// The term linear in the context (decision 6 in [`super`]); `None` is the
    /// squared exponential alone, as in a library file written before the term existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear: Option<LinearTerm>,
}

/// `w (a − s)ᵀ(b − s) / R²` added to the squared exponential (decision 6 in [`super`]):
/// a slope of the path in the goal, uncertain until demonstrations pin it. s is the
/// demonstrations' mean start and R their mean reach, fixed when the kernel is fitted so
/// that adding a demonstration keeps the kernel; dividing by R² keeps the model
/// equivariant under scaling the task (decision 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearTerm {
    /// w: the prior variance of the linear part at one reach from the start, relative
    /// to the squared exponential's 1.
    pub weight: f64,
    /// s (metres).
    pub origin: [f64; 3],
    /// R (metres).
    pub reach: f64,
}

impl LinearTerm {
    fn is_valid(&self) -> bool {
        self.weight.is_finite()
            && self.weight >= 0.0
            && self.origin.iter().all(|v| v.is_finite())
            && self.reach.is_finite()
            && self.reach > 0.0
    }

    fn covariance(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let s = Vector3::from(self.origin);
        self.weight * (a - s).dot(&(b - s)) / (self.reach * self.reach)
    }
}

impl UnitKernel {
    /// `k̃(a, b)`: the squared exponential (Eq. 1 with σ_f = 1) plus the linear term.
    pub fn covariance(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let linear = self.linear.map_or(0.0, |term| term.covariance(a, b));
        self.squared_exponential(a, b) + linear
    }

    /// `exp(-½ (a - b)ᵀ W (a - b))`, Eq. 1 with σ_f = 1: the part of `k̃` that the
    /// length scales shape.
    pub fn squared_exponential(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let mut q = 0.0;
        for j in 0..3 {
            let d = (a[j] - b[j]) / self.length_scales[j];
            q += d * d;
        }
        (-0.5 * q).exp()
    }

    /// `k̃(a, a)`, the unit prior variance at `a`: 1 plus the linear term's.
    pub fn variance(&self, a: &Vector3<f64>) -> f64 {
        self.covariance(a, a)
    }

    /// Length scales and noise ratio finite and positive, the linear term valid.
    pub fn is_valid(&self) -> bool {
        self.length_scales.iter().all(|l| l.is_finite() && *l > 0.0)
            && self.noise_ratio.is_finite()
            && self.noise_ratio > 0.0
            && self.linear.is_none_or(|term| term.is_valid())
    }

    /// The kernel of θ = (ln ℓ₁, ln ℓ₂, ln ℓ₃, ln ρ), the fit's parameters, with
    /// `linear` held.
    pub(super) fn from_log(theta: &[f64; 4], linear: Option<LinearTerm>) -> UnitKernel {
        UnitKernel {
            length_scales: [theta[0].exp(), theta[1].exp(), theta[2].exp()],
            noise_ratio: theta[3].exp(),
            linear,
        }
    }

    /// θ = (ln ℓ₁, ln ℓ₂, ln ℓ₃, ln ρ) of the kernel.
    pub(super) fn to_log(self) -> [f64; 4] {
        [
            self.length_scales[0].ln(),
            self.length_scales[1].ln(),
            self.length_scales[2].ln(),
            self.noise_ratio.ln(),
        ]
    }
}

/// The rows and columns reserved for a D×D factor: D rounded up to a multiple of
/// max(64, D/8 rounded to a power of two). Monotone in D, so [`TrajectoryGp::add`]
/// moves the factor only when D crosses a boundary (amortised O(D) per add) at the
/// price of at most 1/8 unused rows and columns.
pub(super) fn capacity_for(d: usize) -> usize {
    let block = (d / 8).next_power_of_two().max(64);
    d.div_ceil(block) * block
}

/// `K̃ = k̃(X, X) + ρ² I`, with room to grow ([`capacity_for`]).
pub(super) fn kernel_matrix(kernel: &UnitKernel, contexts: &[Vector3<f64>]) -> Mat<f64> {
    let d = contexts.len();
    let mut k = Mat::with_capacity(capacity_for(d), capacity_for(d));
    k.resize_with(d, d, |_, _| 0.0);
    for j in 0..d {
        k[(j, j)] = kernel.variance(&contexts[j]) + kernel.noise_ratio * kernel.noise_ratio;
        for i in j + 1..d {
            let c = kernel.covariance(&contexts[i], &contexts[j]);
            k[(i, j)] = c;
            k[(j, i)] = c;
        }
    }
    k
}
