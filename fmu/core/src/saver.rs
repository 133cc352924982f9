//! Saving the library without holding up `fmi2DoStep`.
//!
//! A save ([`Library::save`]: merge with what other writers saved, atomic replace,
//! two fsyncs) costs 12-20 ms of fsync on this machine even for one demonstration,
//! and O(D) serialisation beyond that (about 1 s at 3 000 demonstrations), against a
//! 20 ms step. So a worker thread owns a copy of the library (built once with the
//! session) and saves it; the step thread only hands over the demonstrations added
//! since the last request, with the kernel in use. Requests that arrive while a save
//! runs are coalesced into the next one. The outcome — the demonstrations other
//! writers had saved (to be adopted) and the error, if any — is taken by the learner
//! at the first step after the save finished.
//!
//! Dropping the saver writes what was requested and waits for the thread, so
//! `fmi2FreeInstance` and `fmi2Reset` never lose a demonstration that a save could
//! still write, and no thread outlives the instance.

use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use crate::demonstration::Demonstration;
use crate::gp::UnitKernel;
use crate::library::{Library, LibraryError};

/// What the saves since the last [`LibrarySaver::take`] did.
#[derive(Debug, Default)]
pub struct SaveOutcome {
    /// Demonstrations other writers had saved, to be adopted (in the file now).
    pub adopted: Vec<Demonstration>,
    /// The last save's error; `None` if it succeeded.
    pub error: Option<LibraryError>,
    /// The last save covered every request made so far.
    pub current: bool,
}

#[derive(Default)]
struct State {
    /// Demonstrations handed over and not yet in the worker's library.
    queued: Vec<Demonstration>,
    kernel: Option<UnitKernel>,
    /// Requests made, and the number the running or last save covers.
    requested: u64,
    started: u64,
    busy: bool,
    outcome: Option<SaveOutcome>,
    stop: bool,
}

impl State {
    /// A save is running or requested and not started yet.
    fn pending(&self) -> bool {
        self.busy || self.requested != self.started
    }
}

#[derive(Default)]
struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The library's saving thread.
pub struct LibrarySaver {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl LibrarySaver {
    /// Starts the thread that saves `library` (what the session holds now) to `path`.
    pub fn start(path: PathBuf, mut library: Library) -> LibrarySaver {
        let shared = Arc::new(Shared::default());
        let worker = Arc::clone(&shared);
        let thread = std::thread::spawn(move || {
            loop {
                let (queued, kernel, generation) = {
                    let mut state = worker.lock();
                    while state.requested == state.started && !state.stop {
                        state = worker
                            .changed
                            .wait(state)
                            .unwrap_or_else(PoisonError::into_inner);
                    }
                    if state.requested == state.started {
                        return;
                    }
                    state.busy = true;
                    state.started = state.requested;
                    (
                        std::mem::take(&mut state.queued),
                        state.kernel,
                        state.started,
                    )
                };
                for demo in queued {
                    // The learner only hands over demonstrations of the library's N.
                    let _ = library.push(demo);
                }
                if let Some(kernel) = kernel {
                    library = library.with_kernel(kernel);
                }
                let (adopted, error) = match library.save(&path) {
                    Ok(saved) => {
                        for demo in &saved.from_disk {
                            let _ = library.push(demo.clone());
                        }
                        (saved.from_disk, None)
                    }
                    Err(e) => (Vec::new(), Some(e)),
                };
                let mut state = worker.lock();
                state.busy = false;
                let current = state.requested == generation;
                let outcome = state.outcome.get_or_insert_with(SaveOutcome::default);
                outcome.adopted.extend(adopted);
                outcome.error = error;
                outcome.current = current;
                worker.changed.notify_all();
            }
        });
        LibrarySaver {
            shared,
            thread: Some(thread),
        }
    }

    /// Asks for a save that includes `added` (demonstrations not handed over before)
    /// and stores `kernel`.
    pub fn request(&self, added: Vec<Demonstration>, kernel: UnitKernel) {
        let mut state = self.shared.lock();
        state.queued.extend(added);
        state.kernel = Some(kernel);
        state.requested += 1;
        self.shared.changed.notify_all();
    }

    /// The outcome of the saves finished since the last call, if any.
    pub fn take(&self) -> Option<SaveOutcome> {
        self.shared.lock().outcome.take()
    }

    /// Whether a requested save has not finished yet.
    pub fn pending(&self) -> bool {
        self.shared.lock().pending()
    }

    /// Waits until every requested save has finished (or the thread is gone).
    pub fn wait_idle(&self) {
        let mut state = self.shared.lock();
        while state.pending() && !self.thread.as_ref().is_none_or(JoinHandle::is_finished) {
            state = self
                .shared
                .changed
                .wait_timeout(state, std::time::Duration::from_millis(10))
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    /// Whether the finished saves not yet taken leave everything saved: `Some(true)`
    /// if they succeeded and covered every request, `None` if there is no outcome.
    pub fn peek_saved(&self) -> Option<bool> {
        let state = self.shared.lock();
        state
            .outcome
            .as_ref()
            .map(|o| o.error.is_none() && o.current && o.adopted.is_empty())
    }
}

impl Drop for LibrarySaver {
    fn drop(&mut self) {
        self.shared.lock().stop = true;
        self.shared.changed.notify_all();
        if let Some(thread) = self.thread.take() {
            // A panic in the worker is contained in its thread.
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::GpSettings;
    use nalgebra::{UnitQuaternion, Vector3};

    fn demo(k: usize) -> Demonstration {
        let start = Vector3::new(0.3, 0.0, 0.4);
        let goal = Vector3::new(0.4 + 0.01 * k as f64, 0.1, 0.2);
        let positions = (0..10)
            .map(|i| start + (goal - start) * (i as f64 / 9.0))
            .collect();
        Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap()
    }

    fn empty() -> Library {
        Library::new(10, GpSettings::default()).unwrap()
    }

    #[test]
    fn requests_are_saved_in_the_background_and_coalesced() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("library.json");
        let saver = LibrarySaver::start(path.clone(), empty());
        let kernel = GpSettings::default().initial_kernel();
        for k in 0..5 {
            saver.request(vec![demo(k)], kernel);
        }
        saver.wait_idle();
        assert!(!saver.pending());
        let outcome = saver.take().unwrap();
        assert!(outcome.error.is_none() && outcome.current && outcome.adopted.is_empty());
        assert!(saver.take().is_none(), "an outcome is taken once");
        let on_disk = Library::load(&path).unwrap();
        assert_eq!(on_disk.demonstrations().len(), 5);
        assert_eq!(on_disk.kernel(), Some(kernel));
    }

    #[test]
    fn dropping_the_saver_writes_what_was_requested() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("library.json");
        let saver = LibrarySaver::start(path.clone(), empty());
        saver.request(
            vec![demo(0), demo(1)],
            GpSettings::default().initial_kernel(),
        );
        drop(saver);
        assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 2);
    }

    #[test]
    fn a_failed_save_is_reported_and_the_next_one_writes_everything() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("library.json");
        let saver = LibrarySaver::start(path.clone(), empty());
        let kernel = GpSettings::default().initial_kernel();
        saver.request(vec![demo(0)], kernel);
        saver.wait_idle();
        let outcome = saver.take().unwrap();
        assert!(outcome.error.is_some(), "the directory does not exist");
        assert_eq!(saver.peek_saved(), None);
        std::fs::create_dir(path.parent().unwrap()).unwrap();
        saver.request(vec![demo(1)], kernel);
        saver.wait_idle();
        assert_eq!(saver.peek_saved(), Some(true));
        assert!(saver.take().unwrap().error.is_none());
        assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 2);
    }

    #[test]
    fn what_another_writer_saved_is_returned_for_adoption() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("library.json");
        let mut other = empty();
        other.push(demo(7)).unwrap();
        other.save(&path).unwrap();
        let saver = LibrarySaver::start(path.clone(), empty());
        saver.request(vec![demo(0)], GpSettings::default().initial_kernel());
        saver.wait_idle();
        let outcome = saver.take().unwrap();
        assert_eq!(outcome.adopted, vec![demo(7)]);
        // Adopted once: the worker's library holds it now, so the next save does not
        // return it again.
        saver.request(vec![demo(1)], GpSettings::default().initial_kernel());
        saver.wait_idle();
        assert!(saver.take().unwrap().adopted.is_empty());
        assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 3);
    }
}
