//! The threads that step a batch: the calling thread and a few persistent workers.
//!
//! A batch is shared out by claiming rows: the caller takes them from the front, the workers
//! from the back, a few at a time (fewer as the rows run out), until they meet. The caller
//! starts at once, and it never waits for a worker that is not running yet: a worker that
//! wakes after the batch is done finds it closed and goes back to sleep. (A fork-join pool has its caller wait until every
//! task it handed out has run; right after a PyTorch forward pass, whose threads keep spinning
//! for a while, a worker may not get a core for longer than the whole batch takes.) From one
//! batch to the next each row tends to run on the same thread, its data still in that core's
//! cache. Which thread runs a row never changes what the row computes.

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// Most rows taken per claim. Claims shrink as the rows run out (a quarter of each thread's
/// fair share of what is left), so that the threads finish close together even when one of
/// them runs slowly.
const GROUP: usize = 8;

/// How long a worker watches for the next batch before it sleeps: long enough to catch batch
/// steps that follow each other closely (a wake-up costs ~10-20 us here), short enough to cost
/// a training loop's own threads little.
const WATCH: Duration = Duration::from_micros(30);

/// A worker's part of the open batch: drains rows from the back. Its lifetime is erased; see
/// [`for_each_shared`] for why it is only called while valid.
type Job = *const (dyn Fn() + Sync + 'static);

/// The batch as the workers see it.
struct Slot {
    /// Counts batches, so that a worker joins each at most once.
    batch: u64,
    /// Set while the batch is open.
    job: Option<Job>,
    /// Workers running `job`.
    inside: usize,
    /// A row panicked on a worker.
    panicked: bool,
}

// SAFETY: `job` points into the caller's stack and is called only between the caller opening
// the batch and seeing `inside` back at zero after closing it, while what it borrows lives.
unsafe impl Send for Slot {}

struct Shared {
    slot: Mutex<Slot>,
    /// Signalled when the last worker leaves a closed batch.
    left: Condvar,
    /// `slot.batch`, readable without the lock by a worker waiting for the next batch.
    opened: AtomicU64,
    stop: AtomicBool,
    /// Times a worker found nothing to do (for the tests: an idle worker must sleep).
    #[cfg(test)]
    idle: AtomicU64,
}

fn lock(slot: &Mutex<Slot>) -> MutexGuard<'_, Slot> {
    slot.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Worker threads, asleep between batches.
pub struct Workers {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
}

impl Workers {
    /// Up to `n` worker threads: no more than one per core besides the caller's, as threads
    /// sharing a core only take turns (and one watching for work takes another's turn).
    pub fn new(n: usize) -> std::io::Result<Self> {
        let cores = thread::available_parallelism().map_or(1, |c| c.get());
        Self::start(n.min(cores - 1))
    }

    /// Starts `n` worker threads.
    fn start(n: usize) -> std::io::Result<Self> {
        let slot = Slot { batch: 0, job: None, inside: 0, panicked: false };
        let shared = Arc::new(Shared {
            slot: Mutex::new(slot),
            left: Condvar::new(),
            opened: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            #[cfg(test)]
            idle: AtomicU64::new(0),
        });
        let handles = (0..n)
            .map(|i| {
                let shared = Arc::clone(&shared);
                thread::Builder::new().name(format!("vl-gym-worker-{i}")).spawn(move || work(&shared))
            })
            .collect::<std::io::Result<_>>()?;
        Ok(Self { shared, handles })
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for h in self.handles.drain(..) {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// A worker's life: join each open batch once, else sleep.
fn work(shared: &Shared) {
    let mut seen = 0;
    loop {
        let job = {
            let mut slot = lock(&shared.slot);
            match slot.job {
                Some(job) if slot.batch != seen => {
                    (seen, slot.inside) = (slot.batch, slot.inside + 1);
                    Some(job)
                }
                // Done with this batch, or it closed before this worker got in: either way
                // the next one to watch for is the one after it.
                _ => {
                    seen = slot.batch;
                    None
                }
            }
        };
        let Some(job) = job else {
            if shared.stop.load(Ordering::Acquire) {
                return;
            }
            #[cfg(test)]
            shared.idle.fetch_add(1, Ordering::Relaxed);
            let since = Instant::now();
            while shared.opened.load(Ordering::Acquire) == seen && since.elapsed() < WATCH {
                thread::yield_now();
            }
            if shared.opened.load(Ordering::Acquire) == seen {
                // An unpark since the check above makes this return at once.
                thread::park();
            }
            continue;
        };
        // SAFETY: the batch was open when this worker entered it, and the caller keeps what
        // `job` borrows alive until `inside` is back at zero.
        let ok = catch_unwind(AssertUnwindSafe(|| unsafe { (*job)() })).is_ok();
        let mut slot = lock(&shared.slot);
        slot.inside -= 1;
        slot.panicked |= !ok;
        if slot.inside == 0 && slot.job.is_none() {
            shared.left.notify_one();
        }
    }
}

impl Workers {
    /// The threads that step a batch: the workers started and the caller.
    pub fn threads(&self) -> usize {
        self.handles.len() + 1
    }
}

/// Calls `f` on every row of `rows`, on the calling thread and on whichever `workers` wake
/// in time (on the calling thread alone without workers or for a single row). A panic in a row
/// reaches the caller. The workers serve one batch at a time, hence `&mut`.
pub fn for_each_shared<I, F>(workers: Option<&mut Workers>, rows: I, f: F)
where
    I: DoubleEndedIterator + ExactSizeIterator + Send,
    I::Item: Send,
    F: Fn(I::Item) + Sync,
{
    let Some(w) = workers.filter(|w| rows.len() > 1 && !w.handles.is_empty()) else {
        return rows.for_each(f);
    };
    let (rows, threads) = (Mutex::new(rows), w.handles.len() + 1);
    let drain = |front: bool| loop {
        let claim: [Option<I::Item>; GROUP] = {
            let mut it = rows.lock().unwrap_or_else(PoisonError::into_inner);
            let n = (it.len() / (4 * threads)).clamp(1, GROUP);
            std::array::from_fn(|k| {
                if k >= n {
                    None
                } else if front {
                    it.next()
                } else {
                    it.next_back()
                }
            })
        };
        if claim[0].is_none() {
            return;
        }
        // In increasing order either way, as memory is best read forwards.
        if front {
            claim.into_iter().flatten().for_each(&f);
        } else {
            claim.into_iter().rev().flatten().for_each(&f);
        }
    };
    let back = || drain(false);
    let back: &(dyn Fn() + Sync) = &back;
    // SAFETY: only the lifetime changes; the batch is closed, and no worker runs `back`, before
    // this function returns (also when a row panics).
    let job: Job = unsafe { std::mem::transmute::<*const (dyn Fn() + Sync + '_), Job>(back) };
    {
        let mut slot = lock(&w.shared.slot);
        (slot.batch, slot.job) = (slot.batch + 1, Some(job));
        w.shared.opened.store(slot.batch, Ordering::Release);
    }
    w.handles.iter().for_each(|h| h.thread().unpark());
    let mine = catch_unwind(AssertUnwindSafe(|| drain(true)));
    // Close the batch, then wait for the workers inside it (they are finishing their last
    // claims: a row or so): watching a while, then asleep, so that with more threads than
    // cores a worker that lost its core gets it back.
    lock(&w.shared.slot).job = None;
    let since = Instant::now();
    let mut slot = lock(&w.shared.slot);
    while slot.inside > 0 {
        if since.elapsed() < WATCH {
            drop(slot);
            thread::yield_now();
            slot = lock(&w.shared.slot);
        } else {
            slot = w.shared.left.wait(slot).unwrap_or_else(PoisonError::into_inner);
        }
    }
    let worker_panicked = std::mem::take(&mut slot.panicked);
    drop(slot);
    if let Err(p) = mine {
        resume_unwind(p);
    }
    assert!(!worker_panicked, "a batch row panicked on a worker thread");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_runs_once() {
        // Three workers at work, whatever the cores.
        let mut w = Workers::start(3).unwrap();
        for n in [0, 1, 3, 4, 5, 9, 17, 1000] {
            for _ in 0..20 {
                let mut hits = vec![0u32; n];
                for_each_shared(Some(&mut w), hits.iter_mut(), |h| *h += 1);
                assert!(hits.iter().all(|&h| h == 1), "n = {n}");
            }
        }
    }

    #[test]
    fn caller_and_worker_both_take_rows() {
        let mut w = Workers::start(1).unwrap();
        let mut by = vec![None; 400];
        for_each_shared(Some(&mut w), by.iter_mut(), |t| {
            thread::sleep(std::time::Duration::from_micros(50));
            *t = Some(thread::current().id());
        });
        let caller = thread::current().id();
        assert_eq!(by[0], Some(caller));
        assert!(by[399].is_some_and(|t| t != caller));
    }

    #[test]
    fn tiny_batches_end_before_the_workers_wake() {
        // Mostly done by the caller before a worker gets in; the late ones find them closed.
        let mut w = Workers::start(2).unwrap();
        for _ in 0..2000 {
            let mut hits = [0u32; 6];
            for_each_shared(Some(&mut w), hits.iter_mut(), |h| *h += 1);
            assert_eq!(hits, [1; 6]);
        }
    }

    #[test]
    fn idle_workers_sleep() {
        let mut w = Workers::start(2).unwrap();
        // Batches that end before a worker gets in, then batches it joins.
        for n in [6, 6, 6, 400] {
            let mut hits = vec![0u32; n];
            for_each_shared(Some(&mut w), hits.iter_mut(), |h| *h += 1);
        }
        // Settled means no idle round in 50 ms (a loaded machine may take a while to get there).
        let settled = (0..20).any(|_| {
            let before = w.shared.idle.load(Ordering::Relaxed);
            thread::sleep(Duration::from_millis(50));
            w.shared.idle.load(Ordering::Relaxed) == before
        });
        assert!(settled, "a worker kept looking for work");
    }

    #[test]
    fn at_most_one_thread_per_core_steps() {
        let cores = thread::available_parallelism().map_or(1, |c| c.get());
        let mut w = Workers::new(cores + 2).unwrap();
        assert_eq!(w.handles.len(), cores - 1);
        let mut by = vec![None; 200];
        for_each_shared(Some(&mut w), by.iter_mut(), |t| {
            thread::sleep(std::time::Duration::from_micros(50));
            *t = Some(thread::current().id());
        });
        let threads: std::collections::HashSet<_> = by.iter().flatten().collect();
        assert!(threads.len() <= cores);
    }

    #[test]
    fn a_panicking_row_reaches_the_caller() {
        let mut w = Workers::start(1).unwrap();
        let rows: Vec<usize> = (0..64).collect();
        for bad in [2, 60] {
            let run = || for_each_shared(Some(&mut w), rows.iter(), |&i| assert!(i != bad));
            assert!(catch_unwind(AssertUnwindSafe(run)).is_err(), "row {bad}");
        }
        // Still usable afterwards.
        let mut hits = vec![0u32; 64];
        for_each_shared(Some(&mut w), hits.iter_mut(), |h| *h += 1);
        assert!(hits.iter().all(|&h| h == 1));
    }
}
