//! Independent jobs run on all of rayon's workers, in the order given: each worker takes
//! the next job from the front of the list when it is free. Given longest first, the
//! short jobs at the end fill the cores while the last long ones finish, which a
//! recursive split of the list (rayon's `par_iter`) does not guarantee.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Runs `run` on every job of `jobs` on the current rayon pool, each once; no job starts
/// after one has failed. Returns the first error, or `Ok` when every job succeeded.
/// Jobs may use rayon themselves: when the list is exhausted, idle workers help them.
pub fn run_in_order<J: Sync, E: Send>(
    jobs: &[J],
    run: impl Fn(&J) -> Result<(), E> + Sync,
) -> Result<(), E> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let first_error = Mutex::new(None);
    let worker = || {
        while !failed.load(Ordering::Acquire) {
            let Some(job) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) else {
                break;
            };
            if let Err(e) = run(job) {
                failed.store(true, Ordering::Release);
                first_error
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner())
                    .get_or_insert(e);
            }
        }
    };
    rayon::scope(|scope| {
        for _ in 0..rayon::current_num_threads().min(jobs.len()) {
            scope.spawn(|_| worker());
        }
    });
    match first_error
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
    {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    #[test]
    fn every_job_runs_once_on_every_thread_count() {
        for threads in [1, 2, 4] {
            let counts: Vec<AtomicUsize> = (0..50).map(|_| AtomicUsize::new(0)).collect();
            let jobs: Vec<usize> = (0..counts.len()).collect();
            let result: Result<(), ()> = pool(threads).install(|| {
                run_in_order(&jobs, |&j| {
                    counts[j].fetch_add(1, Ordering::Relaxed);
                    Ok(())
                })
            });
            assert!(result.is_ok());
            assert!(
                counts.iter().all(|c| c.load(Ordering::Relaxed) == 1),
                "{threads} threads"
            );
        }
    }

    #[test]
    fn one_worker_takes_the_jobs_in_the_given_order() {
        let order = Mutex::new(Vec::new());
        let jobs = [3, 1, 4, 1, 5, 9, 2, 6];
        let result: Result<(), ()> = pool(1).install(|| {
            run_in_order(&jobs, |&j| {
                order.lock().unwrap().push(j);
                Ok(())
            })
        });
        assert!(result.is_ok());
        assert_eq!(order.into_inner().unwrap(), jobs);
    }

    #[test]
    fn a_failure_is_returned_and_stops_the_jobs_not_yet_started() {
        let ran = AtomicUsize::new(0);
        let jobs: Vec<usize> = (0..100).collect();
        let result = pool(1).install(|| {
            run_in_order(&jobs, |&j| {
                ran.fetch_add(1, Ordering::Relaxed);
                if j == 10 {
                    Err(format!("job {j}"))
                } else {
                    Ok(())
                }
            })
        });
        assert_eq!(result, Err("job 10".to_owned()));
        assert_eq!(ran.load(Ordering::Relaxed), 11);
    }

    #[test]
    fn jobs_may_run_rayon_inside() {
        let jobs: Vec<u64> = (1..=8).collect();
        let sums = Mutex::new(Vec::new());
        let result: Result<(), ()> = pool(2).install(|| {
            run_in_order(&jobs, |&n| {
                use rayon::prelude::*;
                let sum: u64 = (1..=n).into_par_iter().sum();
                sums.lock().unwrap().push((n, sum));
                Ok(())
            })
        });
        assert!(result.is_ok());
        let mut sums = sums.into_inner().unwrap();
        sums.sort();
        assert_eq!(
            sums,
            jobs.iter()
                .map(|&n| (n, n * (n + 1) / 2))
                .collect::<Vec<_>>()
        );
    }
}
