//! Which CPU backend runs the tensors: chosen explicitly, since `Device::default()` prefers flex.

use burn::tensor::Device;

/// The `--device` option.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum DeviceChoice {
    /// Burn's ndarray backend, the one the design card names.
    #[default]
    Ndarray,
    /// Burn's flex backend: newer, and about twice as fast at training the tokenizer.
    Flex,
}

impl DeviceChoice {
    pub fn device(self) -> Device {
        match self {
            // Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both stay.
            #[allow(deprecated)]
            DeviceChoice::Ndarray => Device::ndarray(),
            DeviceChoice::Flex => Device::flex(),
        }
    }
}

/// Runs `f` on a worker of a rayon pool of `threads` threads (all cores when `None`).
///
/// Both backends split element-wise ops over rayon. Called from outside a pool, every op hands its work to the
/// global pool and sleeps until it is done; on a worker it runs in place and idle workers steal. At this
/// project's tensor sizes the hand-off cost more than the op.
pub fn on_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> T {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n.max(1));
    }
    match builder.build() {
        Ok(pool) => pool.install(f),
        // No pool (threads could not be spawned): run in place, on the global pool as before.
        Err(_) => f(),
    }
}

/// Keeps freed tensor buffers in the process for the next step, where glibc would hand each one back to the
/// kernel.
///
/// By default glibc gives every allocation above 128 KiB its own mapping and unmaps it on free, and trims the
/// heap's top past 128 KiB; the next step's buffers of the same sizes then fault in fresh zeroed pages, and the
/// kernel's zeroing and page bookkeeping cost more than the step's own passes over them. This turns mappings off
/// (every buffer comes from the heap, where a freed one is reused) and heap trimming off, so the process keeps
/// its peak until it exits, as a training process reaches it again each step anyway. It also keeps every
/// thread on the one heap (one arena): a worker thread's arena is a mapped heap of at most 64 MiB, so glibc
/// still maps, and unmaps on free, each larger buffer a rayon worker allocates, whatever the mapping limit.
/// - `mpnn_train`: 141,437 page faults per bench run before, 9,924 after.
/// - `dvae_train` at Point-BERT's sizes, whose largest buffers are 134 MB: flex 3.0–3.4 → 4.2–4.6 clouds/s,
///   peak resident 3.0 → 3.2 GB. A 64 MiB or 512 MiB trim threshold gave back half of that gain.
/// - One arena, on a later machine: the same case's page faults per bench run went 5.3 M → 0.7 M, and flex
///   2.0–2.1 → 2.6–3.0 clouds/s (alternating runs), peak resident 2.26 → 2.36 GB.
///
/// Process-wide, so the binaries call it first; other code may too. Returns whether every setting took (false off glibc, where it does nothing).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets three of glibc's malloc parameters; it takes no pointers. A maximum of 0
        // mappings sends every request to the heap (glibc still maps if the heap cannot grow); a trim
        // threshold of -1 disables trimming, as mallopt(3) documents; one arena is the main heap for every
        // thread.
        unsafe {
            libc::mallopt(libc::M_MMAP_MAX, 0) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, -1) == 1
                && libc::mallopt(libc::M_ARENA_MAX, 1) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_every_allocator_setting() {
        assert!(super::keep_freed_memory());
    }
}
