//! Independent jobs spread over the machine's cores, their results in the jobs' order.

/// `f` of every job, in order, or the first error in job order. Jobs are cut into one contiguous chunk per core;
/// callers give every job its own seeded generator, so that results do not depend on the core count.
pub fn try_map<J: Sync, T: Send>(
    jobs: &[J],
    f: impl Fn(&J) -> crate::Result<T> + Sync,
) -> crate::Result<Vec<T>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = jobs.len().div_ceil(threads).max(1);
    let parts: Vec<crate::Result<Vec<T>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| scope.spawn(|| part.iter().map(&f).collect()))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    });
    let mut out = Vec::with_capacity(jobs.len());
    for part in parts {
        out.extend(part?);
    }
    Ok(out)
}
