//! A synthetic learner and teacher shared by the report and experiment tests: one GP
//! per time step and axis (Eq. 1-5, shared hyperparameters) taught by a synthetic
//! teacher, producing data of the same shape as the closed-loop experiments.
#![allow(dead_code)] // each test crate uses a different part

use gpdmp_experiments::protocol::{Attempt, ClosedLoop, Ranking};
use gpdmp_experiments::report::data::{
    Contact, Execution, ExperimentPolicy, Point3, Prediction, Target,
};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const N: usize = 100;
pub const U_TRIG: f64 = 0.09;
pub const HOME: Point3 = [0.35, 0.0, 0.75];

/// The teacher's noise-free path at normalised time `s`: minimum-jerk timing from home
/// to the goal, with an arc whose height depends on where the goal is.
fn path_at(goal: Point3, s: f64) -> Point3 {
    let lift = 0.08 + 0.25 * (goal[0] - 0.4).abs() + 0.15 * goal[1].abs();
    let mj = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    let bump = (std::f64::consts::PI * s).sin();
    [
        HOME[0] + (goal[0] - HOME[0]) * mj,
        HOME[1] + (goal[1] - HOME[1]) * mj - 0.05 * bump * goal[1].signum(),
        HOME[2] + (goal[2] - HOME[2]) * mj + lift * bump,
    ]
}

/// How far (in normalised time) the synthetic robot's recordings lag the teacher.
pub const RECORDING_LAG: f64 = 0.02;

/// The teacher's noise-free path.
pub fn intended(goal: Point3) -> Vec<Point3> {
    (0..N)
        .map(|n| path_at(goal, n as f64 / (N - 1) as f64))
        .collect()
}

/// The noise-free path as the robot records it: [`RECORDING_LAG`] behind the teacher.
pub fn recorded(goal: Point3) -> Vec<Point3> {
    (0..N)
        .map(|n| path_at(goal, (n as f64 / (N - 1) as f64 - RECORDING_LAG).max(0.0)))
        .collect()
}

/// A demonstration: the recorded path with a smooth human deviation.
pub fn demonstrate(goal: Point3, rng: &mut ChaCha8Rng) -> Vec<Point3> {
    let wobble: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.015..0.015));
    recorded(goal)
        .into_iter()
        .enumerate()
        .map(|(n, p)| {
            let bump = (std::f64::consts::PI * n as f64 / (N - 1) as f64).sin();
            std::array::from_fn(|a| p[a] + wobble[a] * bump)
        })
        .collect()
}

/// A GP per time step and axis with shared SE hyperparameters (Eq. 1) and a prior
/// mean at the home position; the per-step amplitude grows along the movement.
pub struct Gp {
    pub contexts: Vec<Point3>,
    pub demos: Vec<Vec<Point3>>,
    pub length: f64,
    pub signal: f64,
}

impl Gp {
    pub fn kernel(&self, a: &Point3, b: &Point3) -> f64 {
        let d2: f64 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
        (-0.5 * d2 / self.length.powi(2)).exp()
    }

    pub fn amplitude(&self, n: usize) -> f64 {
        self.signal * (0.15 + 0.85 * n as f64 / (N - 1) as f64)
    }

    pub fn predict(&self, x: &Point3) -> Prediction {
        let d = self.contexts.len();
        let (weights, var) = if d == 0 {
            (DVector::zeros(0), 1.0)
        } else {
            let k = DMatrix::from_fn(d, d, |i, j| {
                self.kernel(&self.contexts[i], &self.contexts[j]) + if i == j { 1e-4 } else { 0.0 }
            });
            let ks = DVector::from_fn(d, |i, _| self.kernel(&self.contexts[i], x));
            let chol = k.cholesky().expect("kernel is positive definite");
            let weights = chol.solve(&ks);
            let var = (1.0 - ks.dot(&weights)).max(0.0);
            (weights, var)
        };
        let mut mean = Vec::with_capacity(N);
        let mut std = Vec::with_capacity(N);
        for n in 0..N {
            mean.push(std::array::from_fn(|a| {
                HOME[a]
                    + (0..d)
                        .map(|i| weights[i] * (self.demos[i][n][a] - HOME[a]))
                        .sum::<f64>()
            }));
            let s = self.amplitude(n) * var.sqrt();
            std.push([s; 3]);
        }
        let uncertainty = std.iter().map(|s| s.iter().sum::<f64>()).sum::<f64>() / N as f64;
        // A Gaussian GP: the 1σ and 2σ intervals are ±1 and ±2 σ.
        Prediction {
            mean,
            std,
            uncertainty,
            interval_half_widths: [1.0, 2.0],
        }
    }

    pub fn add(&mut self, demo: Vec<Point3>) {
        self.contexts.push(*demo.last().unwrap());
        self.demos.push(demo);
    }
}

pub fn assembly_targets() -> Vec<Target> {
    let names = [
        ("upper plate", [0.55, -0.35, 0.55]),
        ("lower plate", [0.55, -0.35, 0.25]),
        ("ratchet", [0.45, 0.40, 0.15]),
        ("screwdriver", [0.60, 0.45, 0.15]),
        ("hex keys", [0.30, 0.45, 0.15]),
        ("pliers", [0.70, 0.25, 0.20]),
        ("wrench", [0.75, -0.05, 0.20]),
        ("left screw", [0.45, 0.15, 0.10]),
        ("middle screw", [0.55, 0.15, 0.10]),
        ("right screw", [0.65, 0.15, 0.10]),
    ];
    names
        .into_iter()
        .map(|(name, position)| Target {
            name: name.into(),
            position,
        })
        .collect()
}

pub fn execute(target: &Target, rng: &mut ChaCha8Rng, touch: Option<&str>) -> Execution {
    let intended_path = intended(target.position);
    let executed: Vec<Point3> = intended_path
        .iter()
        .map(|p| std::array::from_fn(|a| p[a] + rng.random_range(-0.004..0.004)))
        .collect();
    Execution {
        target: target.name.clone(),
        goal: target.position,
        final_error_m: rng.random_range(0.001..0.004),
        path_deviation_m: rng.random_range(0.005..0.03),
        time_error_m: rng.random_range(0.002..0.02),
        aligned_error_m: rng.random_range(0.001..0.01),
        executed,
        intended: intended_path,
        contacts: touch
            .map(|obstacle| Contact {
                arm_body: "link6".into(),
                obstacle: obstacle.into(),
                time_s: 2.1,
                normal_force_n: 14.5,
            })
            .into_iter()
            .collect(),
    }
}

/// The synthetic learner behind the [`ClosedLoop`] interface, with the FMU's three
/// request policies (docs/design.md §2).
pub struct SyntheticLoop {
    pub gp: Gp,
    pub policy: ExperimentPolicy,
    pub u_trig: f64,
    pub candidates: Vec<Target>,
    pub rng: ChaCha8Rng,
}

impl SyntheticLoop {
    pub fn new(policy: ExperimentPolicy, u_trig: f64, seed: u64) -> Self {
        Self {
            gp: Gp {
                contexts: Vec::new(),
                demos: Vec::new(),
                length: 0.3,
                signal: 0.25,
            },
            policy,
            u_trig,
            candidates: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    fn total_after(&self, candidate: usize) -> f64 {
        let mut trial = Gp {
            contexts: self.gp.contexts.clone(),
            demos: self.gp.demos.clone(),
            length: self.gp.length,
            signal: self.gp.signal,
        };
        trial.add(recorded(self.candidates[candidate].position));
        self.candidates
            .iter()
            .map(|t| trial.predict(&t.position).uncertainty)
            .sum()
    }
}

#[derive(Debug, thiserror::Error)]
#[error("synthetic loop: {0}")]
pub struct SyntheticError(pub String);

impl ClosedLoop for SyntheticLoop {
    type Error = SyntheticError;

    fn set_candidates(&mut self, candidates: &[Target]) -> Result<(), SyntheticError> {
        self.candidates = candidates.to_vec();
        Ok(())
    }

    fn ranking(&mut self) -> Result<Ranking, SyntheticError> {
        let u: Vec<f64> = self
            .candidates
            .iter()
            .map(|t| self.gp.predict(&t.position).uncertainty)
            .collect();
        let uncertain: Vec<usize> = (0..u.len()).filter(|&i| u[i] >= self.u_trig).collect();
        let next_request = if uncertain.is_empty() {
            None
        } else {
            Some(match self.policy {
                ExperimentPolicy::MostUncertain => *uncertain
                    .iter()
                    .max_by(|&&a, &&b| u[a].total_cmp(&u[b]))
                    .unwrap(),
                ExperimentPolicy::UniformRandom | ExperimentPolicy::UniformRandomUncertain => {
                    uncertain[self.rng.random_range(0..uncertain.len())]
                }
                ExperimentPolicy::ExpectedReduction => *uncertain
                    .iter()
                    .min_by(|&&a, &&b| self.total_after(a).total_cmp(&self.total_after(b)))
                    .unwrap(),
            })
        };
        Ok(Ranking {
            all_confident: uncertain.is_empty(),
            uncertainty: u,
            next_request,
        })
    }

    fn teach(&mut self, target: &Target) -> Result<Vec<Point3>, SyntheticError> {
        let demo = demonstrate(target.position, &mut self.rng);
        self.gp.add(demo.clone());
        Ok(demo)
    }

    fn attempt(&mut self, target: &Target) -> Result<Attempt, SyntheticError> {
        let prediction = self.gp.predict(&target.position);
        let confident = prediction.uncertainty < self.u_trig;
        Ok(Attempt {
            uncertainty: prediction.uncertainty,
            confident,
            generalised: confident.then(|| prediction.mean.clone()),
            execution: confident.then(|| execute(target, &mut self.rng, None)),
        })
    }

    fn predict(&mut self, targets: &[Target]) -> Result<Vec<Prediction>, SyntheticError> {
        Ok(targets
            .iter()
            .map(|t| self.gp.predict(&t.position))
            .collect())
    }

    fn intended(&mut self, target: &Target) -> Result<Vec<Point3>, SyntheticError> {
        Ok(intended(target.position))
    }

    fn noise_free_recording(&mut self, target: &Target) -> Result<Vec<Point3>, SyntheticError> {
        Ok(recorded(target.position))
    }
}
