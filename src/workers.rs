//! Running a batch's rows on the calling thread together with a pool's workers.
//!
//! The caller takes rows from the front and the workers from the back, a few at a time, until
//! they meet. So the caller starts at once (no wait for a worker to wake up), the rows share
//! out by how fast each thread gets through them, and from one batch step to the next each
//! env mostly runs on the same thread, its data still in that core's cache. Which thread runs
//! a row never changes what the row computes.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

/// Rows taken per claim.
const GROUP: usize = 4;

/// Batches of at most this many rows run on the calling thread alone: a worker would take
/// about as long to wake up as they take.
const MIN_SHARED: usize = 4;

/// Adds a claim's rows to the finished count when dropped, also if a row panics, so that the
/// caller's wait ends.
struct Finished<'a>(&'a AtomicUsize, usize);

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(self.1, Ordering::Release);
    }
}

/// Calls `f` on every row of `rows`, on the calling thread and on every worker of `pool`
/// (on the calling thread alone without a pool or for a few rows).
pub fn for_each_shared<I, F>(pool: Option<&rayon::ThreadPool>, rows: I, f: F)
where
    I: DoubleEndedIterator + ExactSizeIterator + Send,
    I::Item: Send,
    F: Fn(I::Item) + Sync,
{
    let total = rows.len();
    let Some(pool) = pool.filter(|_| total > MIN_SHARED) else {
        return rows.for_each(f);
    };
    let (rows, finished) = (Mutex::new(rows), AtomicUsize::new(0));
    let drain = |front: bool| loop {
        let claim: [Option<I::Item>; GROUP] = {
            let mut it = rows.lock().unwrap_or_else(PoisonError::into_inner);
            std::array::from_fn(|_| if front { it.next() } else { it.next_back() })
        };
        let _count = Finished(&finished, claim.iter().filter(|r| r.is_some()).count());
        if claim[0].is_none() {
            return;
        }
        claim.into_iter().flatten().for_each(&f);
    };
    pool.in_place_scope(|s| {
        for _ in 0..pool.current_num_threads() {
            s.spawn(|_| drain(false));
        }
        drain(true);
        // The workers' last rows: waited for here rather than asleep at the scope's end, as a
        // thread's wake-up costs more than a few rows.
        while finished.load(Ordering::Acquire) < total {
            std::thread::yield_now();
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap()
    }

    #[test]
    fn every_row_runs_once() {
        let pool = pool();
        for n in [0, 1, 3, 4, 5, 9, 17, 1000] {
            let mut hits = vec![0u32; n];
            for_each_shared(Some(&pool), hits.iter_mut(), |h| *h += 1);
            assert!(hits.iter().all(|&h| h == 1), "n = {n}");
        }
    }

    #[test]
    fn caller_and_worker_both_take_rows() {
        let pool = pool();
        let mut by = vec![None; 400];
        for_each_shared(Some(&pool), by.iter_mut(), |t| {
            std::thread::sleep(std::time::Duration::from_micros(50));
            *t = Some(std::thread::current().id());
        });
        let caller = std::thread::current().id();
        assert_eq!(by[0], Some(caller));
        assert!(by[399].is_some_and(|t| t != caller));
    }

    #[test]
    fn a_panicking_row_reaches_the_caller() {
        let pool = pool();
        let rows: Vec<usize> = (0..64).collect();
        for bad in [2, 60] {
            let run = || for_each_shared(Some(&pool), rows.iter(), |&i| assert!(i != bad));
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(run));
            assert!(r.is_err(), "row {bad}");
        }
    }
}
