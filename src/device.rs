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
    /// Burn's flex backend: newer, and about twice as fast on a GINE step.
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
/// heap's top past 128 KiB; the next step's buffers of the same sizes then fault in fresh zeroed pages. A
/// `mpnn_train` step frees and reallocates hundreds of them: its bench run took 141,437 page faults before and
/// 9,924 after. This raises the mapping threshold to glibc's maximum (32 MiB) and the trim threshold to 64 MiB,
/// so what one step frees stays for the next; the default `train` run's peak went from 421 to 439 MiB.
/// Process-wide, so the binaries call it first; other code may too. Returns whether both settings took (false off glibc, where it does nothing).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets two of glibc's malloc parameters; it takes no pointers.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_both_allocator_settings() {
        assert!(super::keep_freed_memory());
    }
}
