//! Discrete dynamical movement primitives, one per Cartesian axis (paper, Sec. 3.2,
//! Eq. 6).
//!
//! **Variant.** The transformation and canonical systems of Ijspeert, Nakanishi,
//! Hoffmann, Pastor and Schaal, "Dynamical movement primitives: learning attractor
//! models for motor behaviors", Neural Computation 25(2), 2013 (their Eq. 2.1-2.2):
//!
//! `τ ż = α_y (β_y (g − y) − z) + f(x)`, `τ ẏ = z`, `τ ẋ = −α_z x`,
//! `f(x) = x Σ_i ψ_i(x) w_i / Σ_i ψ_i(x)`, `ψ_i(x) = exp(−h_i (x − c_i)²)`,
//!
//! which is the paper's Eq. 6 with the paper's phase `z` called `x` here, BUT without
//! Ijspeert's `(g − y₀)` amplitude factor in the forcing term, as the paper's Eq. 6
//! writes it. Why: an axis on which the demonstration starts and ends at (nearly) the
//! same coordinate — a vertical lift-and-place, a reach straight ahead — has
//! `g − y₀ ≈ 0`, and the scaled variant then divides by it when learning and
//! multiplies a huge forcing term by the new `g − y₀` when generalising. Unscaled, a
//! rollout from start `y₀'` to goal `g'` differs from the learned trajectory by the
//! response of a critically damped spring to the offsets, which decays to the goal:
//! the goal is reached regardless of `g − y₀`. In Algorithm 1 the DMP is fitted on
//! the GP mean for the very context it is sent to, so start and goal move by a few
//! centimetres at most and no shape rescaling is wanted.
//!
//! **Learning** is ridge-regularised least squares of `w` on the N samples (regular in
//! normalised time, τ = 1, derivatives by second-order finite differences).
//!
//! **Integration.** The forcing term is evaluated once, at the N sample phases, and
//! linearly interpolated in time between them. Between two such grid points the
//! transformation system is linear with a linear input, so it is integrated EXACTLY
//! (matrix exponential of the system augmented with the input). The state is carried
//! from grid point to grid point in the same way for every caller, and a request at
//! a time between grid points is an exact partial step from the last grid point:
//! the position at time t does not depend on how the caller stepped to t (only on
//! rounding, ~1e-12 m). After `duration` the forcing is zero and the spring-damper
//! holds the goal.
//!
//! **The end of a movement.** The attractor reaches its goal only asymptotically, and
//! the forcing term fades with the phase (to `exp(−α_z)` ≈ 2 % at `duration`). When
//! the fitted trajectory still moves at its end — a GP mean of demonstrations whose
//! recording stopped before the hand came to rest — the forcing its end would need
//! cannot be produced and the spring lags: at `duration` the DMP is millimetres
//! short of the goal and still moving. A movement of finite duration must meet its
//! terminal condition `y(T) = g`, `ẏ(T) = 0`, `ÿ(T) = 0`. The rollout's terminal
//! state is known when it starts (the same exact integration, run to `T`), so over
//! the last [`END_BLEND`] of the duration a quintic correction is added whose value,
//! slope and curvature are zero where it begins and cancel the terminal error,
//! velocity and acceleration at `T`; from `T` on the goal is held. The correction is
//! the DMP's own terminal error spread smoothly (C²) over the end: a trajectory that
//! ends at rest is changed only by its sub-millimetre reproduction error, and since
//! the correction is a function of time alone it does not depend on the caller's
//! step.

use nalgebra::{DMatrix, Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The quintic smoothstep `10s³ − 15s⁴ + 6s⁵` on [0, 1], clamped outside.
pub fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// Fraction of the duration over which a rollout's terminal error is corrected (see
/// the module doc): long enough that a few millimetres are closed with small
/// accelerations, short enough to leave the shape of the movement alone.
pub const END_BLEND: f64 = 0.1;

/// The DMP's constants (Eq. 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmpSettings {
    /// Number of basis functions ψ_i of the forcing term.
    pub n_basis: usize,
    /// Damping α_y of the transformation system.
    pub alpha_y: f64,
    /// Stiffness ratio β_y; `β_y = α_y / 4` is critically damped.
    pub beta_y: f64,
    /// Decay α_z of the canonical system; the phase ends at `exp(−α_z)`.
    pub alpha_z: f64,
}

impl Default for DmpSettings {
    /// Ijspeert et al. (2013)'s critically damped `α_y = 25, β_y = 6.25`; α_z = 4 so
    /// the phase has decayed to 2 % at the end; 30 basis functions, enough for a
    /// reaching movement with a detour (tested: < 2 mm reproduction error).
    fn default() -> Self {
        DmpSettings {
            n_basis: 30,
            alpha_y: 25.0,
            beta_y: 6.25,
            alpha_z: 4.0,
        }
    }
}

/// Why a DMP cannot be fitted or rolled out.
#[derive(Debug, Error, PartialEq)]
pub enum DmpError {
    #[error("a DMP needs a trajectory of at least 4 samples, got {0}")]
    TooFewSamples(usize),
    #[error("sample {0} of the trajectory is not finite")]
    NonFinite(usize),
    #[error("invalid DMP settings: {0}")]
    InvalidSettings(String),
    #[error("invalid rollout: {0}")]
    InvalidRollout(String),
}

/// A DMP per axis, fitted to one trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianDmp {
    settings: DmpSettings,
    /// Weights w_i per basis function, per axis.
    weights: Vec<Vector3<f64>>,
    /// The forcing term `f(x(s_k))` at the N sample phases, per axis.
    forcing: Vec<Vector3<f64>>,
}

impl DmpSettings {
    fn validate(&self) -> Result<(), DmpError> {
        if self.n_basis < 2 {
            return Err(DmpError::InvalidSettings(format!(
                "n_basis must be at least 2, got {}",
                self.n_basis
            )));
        }
        for (name, value) in [
            ("alpha_y", self.alpha_y),
            ("beta_y", self.beta_y),
            ("alpha_z", self.alpha_z),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DmpError::InvalidSettings(format!(
                    "{name} must be finite and positive, got {value}"
                )));
            }
        }
        Ok(())
    }
}

/// Beyond this many widths from its centre a basis function is taken as exactly 0
/// (`exp(−36) ≈ 2e-16` of its peak, below f64 resolution against its neighbours);
/// this makes the features sparse, so a sample costs a dozen exponentials, not
/// `n_basis`.
const BASIS_CUTOFF_SQ: f64 = 36.0;

/// The Gaussian basis of the forcing term: centres `c_i` spaced evenly in time
/// (`c_i = exp(−α_z i/(n−1))`), widths the spacing to the next centre (Ijspeert et
/// al. 2013, Sec. 2.1.3).
struct Basis {
    centres: Vec<f64>,
    inverse_widths: Vec<f64>,
}

impl Basis {
    fn new(settings: &DmpSettings) -> Basis {
        let n = settings.n_basis;
        let centres: Vec<f64> = (0..n)
            .map(|i| (-settings.alpha_z * i as f64 / (n - 1) as f64).exp())
            .collect();
        let inverse_widths = (0..n)
            .map(|i| {
                let spacing = if i + 1 < n {
                    centres[i] - centres[i + 1]
                } else {
                    centres[i - 1] - centres[i]
                };
                1.0 / spacing
            })
            .collect();
        Basis {
            centres,
            inverse_widths,
        }
    }

    /// The normalised features `x ψ_i(x) / Σ_j ψ_j(x)` at phase `x` into `out`;
    /// returns the index range outside which they are zero.
    fn features(&self, x: f64, out: &mut [f64]) -> std::ops::Range<usize> {
        let (mut lo, mut hi) = (usize::MAX, 0);
        let mut total = 0.0;
        for (i, o) in out.iter_mut().enumerate() {
            let u = (x - self.centres[i]) * self.inverse_widths[i];
            let arg = u * u;
            *o = if arg < BASIS_CUTOFF_SQ {
                lo = lo.min(i);
                hi = i + 1;
                let psi = (-arg).exp();
                total += psi;
                psi
            } else {
                0.0
            };
        }
        if total == 0.0 {
            // Only possible outside the phase range of the centres: no forcing.
            return 0..0;
        }
        for o in &mut out[lo..hi] {
            *o *= x / total;
        }
        lo..hi
    }
}

impl CartesianDmp {
    /// Fits one DMP per axis to `trajectory`, taken as N samples regular in normalised
    /// time over [0, 1], starting and ending at rest.
    pub fn fit(
        trajectory: &[Vector3<f64>],
        settings: DmpSettings,
    ) -> Result<CartesianDmp, DmpError> {
        settings.validate()?;
        let n = trajectory.len();
        if n < 4 {
            return Err(DmpError::TooFewSamples(n));
        }
        if let Some(i) = trajectory
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(DmpError::NonFinite(i));
        }
        let dt = 1.0 / (n - 1) as f64;
        let y = trajectory;
        let velocity = |k: usize| -> Vector3<f64> {
            if k == 0 {
                (-3.0 * y[0] + 4.0 * y[1] - y[2]) / (2.0 * dt)
            } else if k == n - 1 {
                (3.0 * y[n - 1] - 4.0 * y[n - 2] + y[n - 3]) / (2.0 * dt)
            } else {
                (y[k + 1] - y[k - 1]) / (2.0 * dt)
            }
        };
        let acceleration = |k: usize| -> Vector3<f64> {
            if k == 0 {
                (2.0 * y[0] - 5.0 * y[1] + 4.0 * y[2] - y[3]) / (dt * dt)
            } else if k == n - 1 {
                (2.0 * y[n - 1] - 5.0 * y[n - 2] + 4.0 * y[n - 3] - y[n - 4]) / (dt * dt)
            } else {
                (y[k + 1] - 2.0 * y[k] + y[k - 1]) / (dt * dt)
            }
        };
        let goal = y[n - 1];
        let b = settings.n_basis;
        let basis = Basis::new(&settings);
        // Normal equations accumulated over the sparse feature rows.
        // Column-major b×b, upper triangle only until mirrored below.
        let mut gram = vec![0.0; b * b];
        let mut rhs = DMatrix::<f64>::zeros(b, 3);
        let mut rows = vec![0.0; n * b];
        let mut ranges = Vec::with_capacity(n);
        for k in 0..n {
            let x = (-settings.alpha_z * k as f64 * dt).exp();
            let row = &mut rows[k * b..(k + 1) * b];
            let range = basis.features(x, row);
            // τ = 1: f = ÿ − α_y (β_y (g − y) − ẏ)
            let f = acceleration(k)
                - settings.alpha_y * (settings.beta_y * (goal - y[k]) - velocity(k));
            for j in range.clone() {
                let column = &mut gram[j * b..j * b + b];
                for i in range.start..=j {
                    column[i] += row[i] * row[j];
                }
                for a in 0..3 {
                    rhs[(j, a)] += row[j] * f[a];
                }
            }
            ranges.push(range);
        }
        // A ridge relative to the Gram matrix's scale keeps basis functions that no
        // sample excites (late centres with few samples) from taking wild weights.
        let mut gram = DMatrix::from_fn(b, b, |i, j| gram[i.max(j) * b + i.min(j)]);
        let ridge = 1e-8 * gram.trace() / b as f64;
        for i in 0..b {
            gram[(i, i)] += ridge;
        }
        let w = gram
            .cholesky()
            .ok_or_else(|| DmpError::InvalidSettings("the basis functions are degenerate".into()))?
            .solve(&rhs);
        let forcing = ranges
            .iter()
            .enumerate()
            .map(|(k, range)| {
                let row = &rows[k * b..(k + 1) * b];
                range.clone().fold(Vector3::zeros(), |acc, i| {
                    acc + Vector3::new(w[(i, 0)], w[(i, 1)], w[(i, 2)]) * row[i]
                })
            })
            .collect();
        Ok(CartesianDmp {
            settings,
            weights: (0..b)
                .map(|i| Vector3::new(w[(i, 0)], w[(i, 1)], w[(i, 2)]))
                .collect(),
            forcing,
        })
    }

    /// The fitted weights w_i (one row per basis function, columns x, y, z).
    pub fn weights(&self) -> &[Vector3<f64>] {
        &self.weights
    }

    /// The settings the DMP was fitted with.
    pub fn settings(&self) -> &DmpSettings {
        &self.settings
    }

    /// Starts a movement from `start` (at rest) to the goal attractor `goal` taking
    /// `duration` seconds (τ = duration).
    pub fn rollout(
        &self,
        start: Vector3<f64>,
        goal: Vector3<f64>,
        duration: f64,
    ) -> Result<DmpRollout, DmpError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(DmpError::InvalidRollout(format!(
                "duration must be finite and positive, got {duration}"
            )));
        }
        if !start.iter().chain(goal.iter()).all(|v| v.is_finite()) {
            return Err(DmpError::InvalidRollout(
                "start and goal must be finite".into(),
            ));
        }
        let step = duration / (self.forcing.len() - 1) as f64;
        let system = augmented_system(&self.settings, duration);
        let mut rollout = DmpRollout {
            goal,
            duration,
            step,
            system,
            grid_transition: (system * step).exp(),
            forcing: self.forcing.clone(),
            grid_index: 0,
            offset: start - goal,
            scaled_velocity: Vector3::zeros(),
            time: 0.0,
            position: start,
            end_correction: [Vector3::zeros(); 3],
        };
        rollout.end_correction = rollout.terminal_correction();
        Ok(rollout)
    }
}

/// The transformation system augmented with a linear input, state (y − g, z, f, ḟ):
/// `d/dt (e, z, f, ḟ) = (z/τ, (−α_y β_y e − α_y z + f)/τ, ḟ, 0)`.
fn augmented_system(settings: &DmpSettings, tau: f64) -> Matrix4<f64> {
    let (a, b) = (settings.alpha_y, settings.beta_y);
    Matrix4::new(
        0.0,
        1.0 / tau,
        0.0,
        0.0, //
        -a * b / tau,
        -a / tau,
        1.0 / tau,
        0.0, //
        0.0,
        0.0,
        0.0,
        1.0, //
        0.0,
        0.0,
        0.0,
        0.0,
    )
}

/// A movement in progress, advanced by the caller's clock (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct DmpRollout {
    goal: Vector3<f64>,
    duration: f64,
    /// Time between forcing grid points.
    step: f64,
    system: Matrix4<f64>,
    /// `exp(system · step)`: the exact transition over one grid interval.
    grid_transition: Matrix4<f64>,
    forcing: Vec<Vector3<f64>>,
    /// The last grid point reached; the state below is at `grid_index · step`.
    grid_index: usize,
    offset: Vector3<f64>,
    scaled_velocity: Vector3<f64>,
    time: f64,
    position: Vector3<f64>,
    /// Coefficients of the end correction's Hermite basis (see [`end_basis`]): the
    /// terminal position error, velocity error · W and acceleration error · W², with
    /// W the correction window.
    end_correction: [Vector3<f64>; 3],
}

/// The quintic Hermite basis on σ ∈ [0, 1] that is zero with zero first and second
/// derivatives at σ = 0 and has, at σ = 1, value, first and second derivative
/// (1, 0, 0), (0, 1, 0) and (0, 0, 1) respectively.
fn end_basis(sigma: f64) -> [f64; 3] {
    let s3 = sigma.powi(3);
    [
        smoothstep(sigma),
        s3 * (-4.0 + 7.0 * sigma - 3.0 * sigma * sigma),
        s3 * (0.5 - sigma + 0.5 * sigma * sigma),
    ]
}

impl DmpRollout {
    /// The uncorrected state `(y − g, τẏ)` at `duration`, integrated grid point by
    /// grid point from the start, and from it the end correction's coefficients.
    fn terminal_correction(&self) -> [Vector3<f64>; 3] {
        let (mut e, mut z) = (self.offset, self.scaled_velocity);
        let last = self.forcing.len() - 1;
        for k in 0..last {
            (e, z) = self.propagate(&self.grid_transition, k, e, z);
        }
        let (a, b, tau) = (self.system[(1, 0)], self.system[(1, 1)], self.duration);
        // ẏ = z/τ; ÿ = ż/τ with the forcing's value at the end (its left limit).
        let velocity = z / tau;
        let acceleration = (e * a + z * b + self.forcing[last] / tau) / tau;
        let window = END_BLEND * self.duration;
        [-e, -velocity * window, -acceleration * window * window]
    }

    /// The end correction at time `t`: zero before the window, and at `duration` the
    /// negative of the uncorrected terminal error, velocity and acceleration.
    fn correction(&self, t: f64) -> Vector3<f64> {
        let window = END_BLEND * self.duration;
        let sigma = (t - (self.duration - window)) / window;
        if sigma <= 0.0 {
            return Vector3::zeros();
        }
        let basis = end_basis(sigma.min(1.0));
        self.end_correction
            .iter()
            .zip(basis)
            .fold(Vector3::zeros(), |acc, (c, h)| acc + c * h)
    }

    /// The forcing value at grid point k and its slope over the interval [k, k+1]:
    /// linear between the samples up to `duration`, zero after it.
    fn input(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let last = self.forcing.len() - 1;
        if k >= last {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            let f = self.forcing[k];
            (f, (self.forcing[k + 1] - f) / self.step)
        }
    }

    fn propagate(
        &self,
        transition: &Matrix4<f64>,
        k: usize,
        offset: Vector3<f64>,
        velocity: Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (f, slope) = self.input(k);
        let mut e = Vector3::zeros();
        let mut z = Vector3::zeros();
        for a in 0..3 {
            let s = transition * Vector4::new(offset[a], velocity[a], f[a], slope[a]);
            e[a] = s[0];
            z[a] = s[1];
        }
        (e, z)
    }

    /// The hand position at time `t` (seconds since the start). Times must not go
    /// backwards; an earlier (or NaN) `t` than the last call returns the last position.
    pub fn advance_to(&mut self, t: f64) -> Vector3<f64> {
        if t.is_nan() || t <= self.time {
            return self.position;
        }
        // Whole grid intervals up to t, each by the same exact transition; a grid
        // point closer than 1e-9 intervals counts as reached (caller clocks that sum
        // their steps land next to, not on, the grid). The state stays at the last
        // grid point (t = duration): after it the forcing is zero and one exact
        // transition of any length reaches any later t.
        let tolerance = 1e-9 * self.step;
        let last = self.forcing.len() - 1;
        while self.grid_index < last && ((self.grid_index + 1) as f64) * self.step <= t + tolerance
        {
            let (e, z) = self.propagate(
                &self.grid_transition,
                self.grid_index,
                self.offset,
                self.scaled_velocity,
            );
            self.offset = e;
            self.scaled_velocity = z;
            self.grid_index += 1;
        }
        let partial = t - self.grid_index as f64 * self.step;
        let offset = if partial > tolerance {
            let transition = (self.system * partial).exp();
            self.propagate(
                &transition,
                self.grid_index,
                self.offset,
                self.scaled_velocity,
            )
            .0
        } else {
            self.offset
        };
        self.time = t;
        // From `duration` on the corrected movement rests on the goal.
        self.position = if t >= self.duration {
            self.goal
        } else {
            self.goal + offset + self.correction(t)
        };
        self.position
    }

    /// True once the movement's duration has elapsed.
    pub fn finished(&self) -> bool {
        self.time >= self.duration
    }

    /// Phase of the movement in [0, 1] (time / duration, clamped).
    pub fn progress(&self) -> f64 {
        (self.time / self.duration).clamp(0.0, 1.0)
    }

    /// The goal attractor.
    pub fn goal(&self) -> Vector3<f64> {
        self.goal
    }

    /// The movement's duration in seconds.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The whole movement sampled at `t = 0, dt, 2dt, …` and at `t = duration`,
    /// from a fresh copy of this rollout's start.
    pub fn sample(&self, dt: f64) -> Result<Vec<Vector3<f64>>, DmpError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(DmpError::InvalidRollout(format!(
                "dt must be finite and positive, got {dt}"
            )));
        }
        let mut rollout = self.clone();
        let steps = (self.duration / dt).floor() as usize;
        let mut out = Vec::with_capacity(steps + 2);
        out.push(rollout.position);
        for k in 1..=steps {
            out.push(rollout.advance_to(k as f64 * dt));
        }
        if rollout.time < self.duration {
            out.push(rollout.advance_to(self.duration));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimum-jerk reach with a detour `bump` peaking mid-way.
    fn reach(
        start: Vector3<f64>,
        goal: Vector3<f64>,
        bump: Vector3<f64>,
        n: usize,
    ) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                let progress = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                start + (goal - start) * progress + bump * (16.0 * s * s * (1.0 - s) * (1.0 - s))
            })
            .collect()
    }

    fn start() -> Vector3<f64> {
        Vector3::new(0.3, 0.0, 0.4)
    }

    #[test]
    fn reproduces_a_demonstration_at_its_own_start_and_goal_within_2_mm() {
        let n = 100;
        let demo = reach(
            start(),
            Vector3::new(0.65, 0.25, 0.1),
            Vector3::new(0.0, -0.05, 0.15),
            n,
        );
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let duration = 2.5;
        let rollout = dmp.rollout(demo[0], demo[n - 1], duration).unwrap();
        let samples = rollout.sample(duration / (n - 1) as f64).unwrap();
        assert_eq!(samples.len(), n);
        let worst = samples
            .iter()
            .zip(&demo)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(worst < 2e-3, "worst deviation {worst} m");
    }

    #[test]
    fn a_trajectory_that_ends_in_motion_still_ends_at_rest_on_the_goal() {
        let n = 100;
        // The first 70 % of a reach: the recording stops while the hand moves fast.
        let full = reach(
            start(),
            Vector3::new(0.65, 0.25, 0.1),
            Vector3::zeros(),
            1000,
        );
        let demo: Vec<Vector3<f64>> = (0..n).map(|k| full[k * 700 / (n - 1)]).collect();
        let goal = demo[n - 1];
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let duration = 3.0;
        let mut rollout = dmp.rollout(start(), goal, duration).unwrap();
        let dt = 1e-4;
        let before = rollout.advance_to(duration - 2.0 * dt);
        let just_before = rollout.advance_to(duration - dt);
        let end = rollout.advance_to(duration);
        assert!(
            (end - goal).norm() < 1e-12,
            "{} m from the goal",
            (end - goal).norm()
        );
        let speed = (end - just_before).norm() / dt;
        assert!(speed < 1e-4, "still moving at {speed} m/s");
        assert!((just_before - before).norm() / dt < 1e-4);
        assert_eq!(rollout.advance_to(duration + 1.0), goal);
        // Uncorrected, the DMP would miss the goal by more than the 0.05 mm a movement
        // must end within, and still move.
        let lag = rollout.end_correction[0].norm();
        assert!(lag > 1e-4, "terminal lag {lag} m");
        let window = END_BLEND * duration;
        assert!(rollout.end_correction[1].norm() / window > 1e-2);
    }

    #[test]
    fn ends_within_1_mm_of_a_new_goal_from_a_new_start() {
        let n = 100;
        let demo = reach(
            start(),
            Vector3::new(0.6, -0.2, 0.15),
            Vector3::new(0.05, 0.0, 0.1),
            n,
        );
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let new_start = start() + Vector3::new(0.02, -0.01, 0.015);
        let new_goal = Vector3::new(0.64, -0.15, 0.12);
        let mut rollout = dmp.rollout(new_start, new_goal, 3.0).unwrap();
        assert_eq!(rollout.advance_to(0.0), new_start);
        let end = rollout.advance_to(3.0);
        assert!(rollout.finished());
        assert!(
            (end - new_goal).norm() < 1e-3,
            "end error {} m",
            (end - new_goal).norm()
        );
    }

    #[test]
    fn goal_equal_to_start_on_one_axis_does_not_blow_up() {
        // z rises by 15 cm and comes back down to where it started: g_z − y0_z = 0
        // exactly when learning. Generalising to a goal 1 cm off in z must move z by
        // about 1 cm, not by the (g − y0)-scaled forcing of the classic trap.
        let n = 100;
        let goal = Vector3::new(0.6, 0.2, start().z);
        let demo = reach(start(), goal, Vector3::new(0.0, 0.0, 0.15), n);
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let new_goal = goal + Vector3::new(0.0, 0.0, 0.01);
        let rollout = dmp
            .rollout(start() + Vector3::new(0.0, 0.0, 1e-9), new_goal, 2.0)
            .unwrap();
        let samples = rollout.sample(2.0 / (n - 1) as f64).unwrap();
        for (a, b) in samples.iter().zip(&demo) {
            assert!((a.z - b.z).abs() < 0.0115, "z deviates by {}", a.z - b.z);
        }
        assert!((samples[n - 1] - new_goal).norm() < 1e-3);
    }

    #[test]
    fn position_does_not_depend_on_the_callers_step_size() {
        let demo = reach(
            start(),
            Vector3::new(0.5, 0.3, 0.2),
            Vector3::new(0.0, 0.0, 0.1),
            100,
        );
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let duration = 1.7;
        let checkpoints = [0.2, 0.55, 0.9, 1.31, 1.7, 2.2];
        let mut reference = dmp
            .rollout(start(), Vector3::new(0.52, 0.28, 0.21), duration)
            .unwrap();
        let expected: Vec<_> = checkpoints
            .iter()
            .map(|t| reference.advance_to(*t))
            .collect();
        for dt in [0.001, 0.0073, 0.05, 0.3] {
            let mut rollout = dmp
                .rollout(start(), Vector3::new(0.52, 0.28, 0.21), duration)
                .unwrap();
            let mut t: f64 = 0.0;
            let mut next = 0;
            while next < checkpoints.len() {
                let target = checkpoints[next];
                t = (t + dt).min(target);
                let p = rollout.advance_to(t);
                if t == target {
                    assert!(
                        (p - expected[next]).norm() < 1e-9,
                        "dt {dt}, t {t}: {}",
                        (p - expected[next]).norm()
                    );
                    next += 1;
                }
            }
        }
    }

    #[test]
    fn time_never_runs_backwards_and_the_goal_is_held_after_the_end() {
        let demo = reach(start(), Vector3::new(0.5, 0.3, 0.2), Vector3::zeros(), 50);
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        let goal = Vector3::new(0.5, 0.3, 0.2);
        let mut rollout = dmp.rollout(start(), goal, 1.0).unwrap();
        let mid = rollout.advance_to(0.5);
        assert_eq!(rollout.advance_to(0.2), mid);
        assert!(!rollout.finished());
        let late = rollout.advance_to(5.0);
        assert!((late - goal).norm() < 1e-6);
        // Far beyond the end: one exact transition, not millions of grid steps.
        let much_later = rollout.advance_to(1e9);
        assert!((much_later - goal).norm() < 1e-9);
        assert_eq!(rollout.progress(), 1.0);
    }

    #[test]
    fn bad_input_is_rejected() {
        let demo = reach(start(), Vector3::new(0.5, 0.3, 0.2), Vector3::zeros(), 20);
        assert_eq!(
            CartesianDmp::fit(&demo[..3], DmpSettings::default()),
            Err(DmpError::TooFewSamples(3))
        );
        let mut nan = demo.clone();
        nan[4].x = f64::NAN;
        assert_eq!(
            CartesianDmp::fit(&nan, DmpSettings::default()),
            Err(DmpError::NonFinite(4))
        );
        let bad = DmpSettings {
            alpha_y: -1.0,
            ..DmpSettings::default()
        };
        assert!(matches!(
            CartesianDmp::fit(&demo, bad),
            Err(DmpError::InvalidSettings(_))
        ));
        let dmp = CartesianDmp::fit(&demo, DmpSettings::default()).unwrap();
        assert!(dmp.rollout(start(), start(), 0.0).is_err());
        assert!(
            dmp.rollout(start(), Vector3::repeat(f64::INFINITY), 1.0)
                .is_err()
        );
        assert!(
            dmp.rollout(start(), start(), 1.0)
                .unwrap()
                .sample(0.0)
                .is_err()
        );
    }
}
