//! Re-fitting the shared hyperparameters (`gp` module doc, decision 2) without
//! holding up `fmi2DoStep`.
//!
//! A new demonstration is added at once with the hyperparameters in use (the O(D²)
//! Cholesky append of [`TrajectoryGp::add`]). The re-fit, O(D³) per objective
//! evaluation, runs on the step thread only while it is cheap (D ≤
//! [`INLINE_REFIT_MAX_DEMOS`], a few milliseconds), so small libraries behave exactly
//! as if every step re-fitted. Above that a worker thread fits and rebuilds the GPs
//! from the demonstrations, shared with the GP in use rather than copied in the step;
//! the learner swaps the result in at the first step after the worker thread ended,
//! adding the demonstrations taught meanwhile with the append, and serialising a
//! state waits for it, so a saved state does not depend on when the worker finished.
//! The rebuild also makes an exact GP that grew past
//! [`crate::sparse::EXACT_MAX_DEMOS`] sparse.
//!
//! The four shared hyperparameters are fitted on at most [`MAX_FIT_DEMOS`]
//! demonstrations, evenly spaced in teaching order: with a thousand the data pin four
//! numbers down far more tightly than their priors, and the fit's O(D³) cost would
//! otherwise grow without bound. The GPs themselves always use every demonstration.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;

use crate::demonstration::Demonstration;
use crate::gp::{GpError, GpSettings, TrajectoryGp, UnitKernel};

/// Up to this many demonstrations the re-fit runs inside the step.
pub const INLINE_REFIT_MAX_DEMOS: usize = 30;
/// The hyperparameters are fitted on at most this many demonstrations.
pub const MAX_FIT_DEMOS: usize = 1_000;

/// Fits the shared hyperparameters on at most [`MAX_FIT_DEMOS`] of `demos` and builds
/// the GPs on all of them; `cancelled` is checked between the two.
pub fn refit(
    demos: &[Demonstration],
    settings: GpSettings,
    cancelled: &AtomicBool,
) -> Result<Option<TrajectoryGp>, GpError> {
    let d = demos.len();
    if d <= MAX_FIT_DEMOS {
        return TrajectoryGp::fit(demos, settings).map(Some);
    }
    let subset: Vec<Demonstration> = (0..MAX_FIT_DEMOS)
        .map(|k| demos[k * (d - 1) / (MAX_FIT_DEMOS - 1)].clone())
        .collect();
    let kernel = TrajectoryGp::fit(&subset, settings)?.kernel();
    drop(subset);
    if cancelled.load(Ordering::Relaxed) {
        return Ok(None);
    }
    TrajectoryGp::fit_with_kernel(demos, settings, kernel).map(Some)
}

type Outcome = Result<TrajectoryGp, GpError>;

#[derive(Default)]
struct Shared {
    cancelled: AtomicBool,
    outcome: Mutex<Option<Outcome>>,
    ready: Condvar,
}

/// A re-fit running on its own thread. Dropping it cancels what has not started and
/// waits for the thread, so no thread outlives the instance (and the FMU's code).
pub struct BackgroundRefit {
    shared: Arc<Shared>,
    covers: usize,
    thread: Option<JoinHandle<()>>,
}

impl BackgroundRefit {
    /// Starts re-fitting on `demos` (shared with the GP in use, not copied).
    pub fn start(demos: Arc<Vec<Demonstration>>, settings: GpSettings) -> BackgroundRefit {
        let shared = Arc::new(Shared::default());
        let covers = demos.len();
        let worker = Arc::clone(&shared);
        let thread = std::thread::spawn(move || {
            let outcome = match refit(&demos, settings, &worker.cancelled) {
                Ok(None) => return,
                Ok(Some(gp)) => Ok(gp),
                Err(e) => Err(e),
            };
            *worker
                .outcome
                .lock()
                .unwrap_or_else(PoisonError::into_inner) = Some(outcome);
            worker.ready.notify_all();
        });
        BackgroundRefit {
            shared,
            covers,
            thread: Some(thread),
        }
    }

    /// How many demonstrations (the first ones of the GP) the re-fit covers.
    pub fn covers(&self) -> usize {
        self.covers
    }

    /// The result, once, after the worker thread has ended (so dropping the job at
    /// the swap-in never waits for a thread that still has to be scheduled); `None`
    /// before.
    pub fn try_take(&self) -> Option<Outcome> {
        if !self.thread.as_ref().is_none_or(JoinHandle::is_finished) {
            return None;
        }
        self.shared
            .outcome
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }

    /// Waits for the worker thread to end and returns the kernel it fitted (the
    /// result stays for [`BackgroundRefit::try_take`]); `None` if the re-fit failed or
    /// was taken.
    pub fn wait_for_kernel(&self) -> Option<UnitKernel> {
        let mut outcome = self
            .shared
            .outcome
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        // Polled: the thread's end is not signalled, and a worker that died without a
        // result must not hang the caller either.
        while !self.thread.as_ref().is_none_or(JoinHandle::is_finished) {
            outcome = self
                .shared
                .ready
                .wait_timeout(outcome, std::time::Duration::from_millis(10))
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
        match outcome.as_ref() {
            Some(Ok(gp)) => Some(gp.kernel()),
            _ => None,
        }
    }
}

impl Drop for BackgroundRefit {
    fn drop(&mut self) {
        self.shared.cancelled.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            // A panic in the worker is already contained in its thread.
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    fn demos(n: usize) -> Vec<Demonstration> {
        (0..n)
            .map(|i| {
                let start = Vector3::new(0.3, 0.0, 0.4);
                let goal = Vector3::new(0.4 + 0.02 * i as f64, 0.1 * (i % 5) as f64 - 0.2, 0.2);
                let positions = (0..12)
                    .map(|k| start + (goal - start) * (k as f64 / 11.0))
                    .collect();
                Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_background_result_equals_a_fit_on_the_step_thread() {
        let demos = demos(8);
        let settings = GpSettings::default();
        let job = BackgroundRefit::start(Arc::new(demos.clone()), settings);
        let expected = TrajectoryGp::fit(&demos, settings).unwrap();
        assert_eq!(job.wait_for_kernel(), Some(expected.kernel()));
        let gp = job.try_take().unwrap().unwrap();
        assert_eq!(gp.kernel(), expected.kernel());
        assert_eq!(gp.n_demos(), 8);
        assert_eq!(job.covers(), 8);
        assert!(job.try_take().is_none(), "the result is taken once");
    }

    #[test]
    fn a_failed_refit_is_reported() {
        let job = BackgroundRefit::start(Arc::default(), GpSettings::default());
        job.wait_for_kernel();
        assert!(matches!(
            job.try_take(),
            Some(Err(GpError::NoDemonstrations))
        ));
    }
}
