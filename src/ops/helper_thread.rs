//! A second thread that takes half of a small matrix product, and stays awake for a while after each one.
//!
//! The message-passing network's products are a few hundred rows and take 20 to 400 µs. Rayon's idle workers
//! sleep, and on this machine's virtual cores waking one took about 40 µs, so splitting a product over the pool
//! made an `mpnn_train` step slower. A thread that is still awake when the next product comes starts on it at
//! once: split in two that way, a [128, 768] · [768, 256] product went from 331 to 196 µs. It polls, yielding
//! the core between polls so that a rayon worker woken meanwhile is not kept off it, for [`SPIN`] after its last
//! job, then parks until the next.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How long the helper polls after a job before it parks: longer than the gaps between one step's products,
/// short enough that the core is free again soon after training stops.
const SPIN: Duration = Duration::from_micros(500);

/// A job whose borrows [`join`] keeps alive until it has finished.
type Job = Box<dyn FnOnce() + Send + 'static>;

struct Helper {
    /// Set while a caller owns the helper; a second caller runs both halves itself.
    busy: AtomicBool,
    slot: Mutex<Option<Job>>,
    /// Jobs posted and jobs finished; they are equal when the helper is idle.
    posted: AtomicUsize,
    finished: AtomicUsize,
    /// Whether the last finished job panicked.
    panicked: AtomicBool,
    parked: Mutex<bool>,
    wake: Condvar,
}

impl Helper {
    fn run(&self) {
        let mut seen = 0;
        loop {
            let idle = Instant::now();
            while self.posted.load(Ordering::Acquire) == seen {
                if idle.elapsed() < SPIN {
                    // Yielding, not spinning on the core: a rayon worker woken meanwhile gets it at once.
                    std::thread::yield_now();
                    continue;
                }
                let Ok(mut parked) = self.parked.lock() else {
                    return;
                };
                *parked = true;
                while self.posted.load(Ordering::Acquire) == seen {
                    parked = match self.wake.wait(parked) {
                        Ok(guard) => guard,
                        Err(_) => return,
                    };
                }
                *parked = false;
            }
            seen = self.posted.load(Ordering::Acquire);
            let job = self.slot.lock().ok().and_then(|mut slot| slot.take());
            let panicked = job.is_some_and(|job| catch_unwind(AssertUnwindSafe(job)).is_err());
            self.panicked.store(panicked, Ordering::Relaxed);
            self.finished.store(seen, Ordering::Release);
        }
    }
}

/// The helper, started on first use; `None` where no thread could be spawned.
fn helper() -> Option<&'static Helper> {
    static HELPER: OnceLock<Option<&'static Helper>> = OnceLock::new();
    *HELPER.get_or_init(|| {
        let helper: &'static Helper = Box::leak(Box::new(Helper {
            busy: AtomicBool::new(false),
            slot: Mutex::new(None),
            posted: AtomicUsize::new(0),
            finished: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            parked: Mutex::new(false),
            wake: Condvar::new(),
        }));
        std::thread::Builder::new()
            .name("artigraph-helper".into())
            .spawn(|| helper.run())
            .ok()
            .map(|_| helper)
    })
}

/// Waits for the posted job before the borrows it holds end, even when the caller's half unwinds, and notes
/// whether it panicked before another caller can take the helper.
struct Finish<'a> {
    helper: &'a Helper,
    generation: usize,
    panicked: &'a Cell<bool>,
}

impl Drop for Finish<'_> {
    fn drop(&mut self) {
        // Spin while the other half is likely still running, then yield: on a busy machine (parallel tests) the
        // helper may be waiting for this core.
        let mut polls = 0u32;
        while self.helper.finished.load(Ordering::Acquire) != self.generation {
            if polls < 1 << 14 {
                polls += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        self.panicked
            .set(self.helper.panicked.load(Ordering::Relaxed));
        self.helper.busy.store(false, Ordering::Release);
    }
}

/// Runs `a` here and `b` on the helper, and returns when both are done; both here, in order, when the helper
/// is taken or the pool the caller runs in has one thread (`--threads 1` means one core).
pub fn join(a: impl FnOnce(), b: impl FnOnce() + Send) {
    let helper = helper().filter(|_| rayon::current_num_threads() > 1);
    let Some(helper) = helper.filter(|h| !h.busy.swap(true, Ordering::Acquire)) else {
        a();
        b();
        return;
    };
    let job: Box<dyn FnOnce() + Send + '_> = Box::new(b);
    // SAFETY: `Finish` waits, in `drop`, until the helper has run the job (or caught its panic), so nothing it
    // borrows is released before it is done with it.
    let job: Job = unsafe { std::mem::transmute(job) };
    if let Ok(mut slot) = helper.slot.lock() {
        *slot = Some(job);
    }
    let generation = helper.posted.fetch_add(1, Ordering::AcqRel) + 1;
    if let Ok(parked) = helper.parked.lock()
        && *parked
    {
        helper.wake.notify_one();
    }
    let panicked = Cell::new(false);
    {
        let _finish = Finish {
            helper,
            generation,
            panicked: &panicked,
        };
        a();
    }
    if panicked.get() {
        resume_unwind(Box::new("a job on the helper thread panicked"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_halves_run_and_see_their_borrows() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let mut left = vec![0u32; 1000];
            let mut right = vec![0u32; 1000];
            for round in 0..200u32 {
                join(
                    || left.iter_mut().for_each(|v| *v += round),
                    || right.iter_mut().for_each(|v| *v += 2 * round),
                );
            }
            let total: u32 = (0..200).sum();
            assert!(left.iter().all(|&v| v == total));
            assert!(right.iter().all(|&v| v == 2 * total));
        });
    }

    #[test]
    fn a_panic_on_the_helper_reaches_the_caller_and_the_helper_goes_on() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let caught = catch_unwind(|| join(|| (), || panic!("on the helper")));
            assert!(caught.is_err());
            let mut ran = false;
            join(|| (), || ran = true);
            assert!(ran);
        });
    }
}
