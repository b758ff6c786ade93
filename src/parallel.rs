//! Independent jobs spread over the machine's cores, their results in the jobs' order.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` of every job, in order, or the first error in job order. Each core takes the next job as it becomes free,
/// so jobs of very different costs (a failed door episode runs to the horizon, a success stops early) still share
/// the cores. Callers give every job its own seeded generator, so that results do not depend on the core count.
pub fn try_map<J: Sync, T: Send>(
    jobs: &[J],
    f: impl Fn(&J) -> crate::Result<T> + Sync,
) -> crate::Result<Vec<T>> {
    map(jobs, f).into_iter().collect()
}

/// `f` of every job, in order, spread over the cores as [`try_map`] does.
pub fn map<J: Sync, T: Send>(jobs: &[J], f: impl Fn(&J) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len())
        .max(1);
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<T>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let result = f(job);
                    if let Ok(mut slot) = slots[k].lock() {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|slot| {
            slot.into_inner()
                .ok()
                .flatten()
                .expect("every job ran: a panicking job re-raises its panic when the scope ends")
        })
        .collect()
}

/// Runs `pass`, a pass over a chunk of rows, compiled for AVX2 and FMA where the CPU has them. The crate is built
/// for baseline x86-64 (SSE2), where the passes' selects became branches; `pass` is inlined here, so its loops
/// take the wider instructions. Elsewhere it runs as built.
#[inline(always)]
pub fn wide<R>(pass: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn avx2<R>(pass: impl FnOnce() -> R) -> R {
            pass()
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: both features were detected on this CPU.
            return unsafe { avx2(pass) };
        }
    }
    pass()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_and_the_first_error_come_in_job_order() {
        // Unequal costs: the early jobs are slow, so later ones finish first.
        let jobs: Vec<u64> = (0..12).collect();
        let slow = |&k: &u64| {
            std::thread::sleep(std::time::Duration::from_millis(12u64.saturating_sub(k)));
            Ok(k * k)
        };
        let squares = try_map(&jobs, slow).unwrap();
        assert_eq!(squares, jobs.iter().map(|k| k * k).collect::<Vec<_>>());
        let failing = |&k: &u64| {
            if k % 5 == 4 {
                Err(crate::Error::Invalid {
                    path: format!("job{k}").into(),
                    problem: "fails".into(),
                })
            } else {
                Ok(k)
            }
        };
        let err = try_map(&jobs, failing).unwrap_err().to_string();
        assert!(err.contains("job4"), "{err}");
        assert!(try_map(&[] as &[u64], slow).unwrap().is_empty());
    }
}
