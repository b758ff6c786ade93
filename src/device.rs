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
