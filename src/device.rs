//! Which CPU backend runs the tensors: chosen explicitly, since `Device::default()` prefers flex.

use burn::tensor::Device;

/// The `--device` option: `ndarray`, `flex`, and with the cargo features of the same names `wgpu`, `wgpu:N`
/// (the N-th discrete GPU), `wgpu:cpu` (a software adapter such as lavapipe), `cuda` and `cuda:N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceChoice {
    /// Burn's ndarray backend, the one the design card names.
    #[default]
    Ndarray,
    /// Burn's flex backend: newer, and about twice as fast at training the tokenizer.
    Flex,
    /// A wgpu adapter (Vulkan, Metal, DX12): the modules run their composed tensor-op form.
    #[cfg(feature = "wgpu")]
    Wgpu(WgpuAdapter),
    /// A CUDA GPU by index: the modules run their composed tensor-op form.
    #[cfg(feature = "cuda")]
    Cuda(usize),
}

/// Which wgpu adapter `--device wgpu[:…]` names.
#[cfg(feature = "wgpu")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WgpuAdapter {
    /// wgpu's pick: a high-power GPU first, or `CUBECL_WGPU_DEFAULT_DEVICE`.
    Default,
    /// The N-th discrete GPU.
    Discrete(usize),
    /// A CPU adapter (lavapipe): for tests, not for speed.
    Cpu,
}

impl DeviceChoice {
    pub fn device(self) -> Device {
        match self {
            // Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both stay.
            #[allow(deprecated)]
            DeviceChoice::Ndarray => Device::ndarray(),
            DeviceChoice::Flex => Device::flex(),
            #[cfg(feature = "wgpu")]
            DeviceChoice::Wgpu(adapter) => {
                use burn::tensor::DeviceKind;
                Device::wgpu(match adapter {
                    WgpuAdapter::Default => DeviceKind::DefaultDevice,
                    WgpuAdapter::Discrete(i) => DeviceKind::DiscreteGpu(i),
                    WgpuAdapter::Cpu => DeviceKind::Cpu,
                })
            }
            #[cfg(feature = "cuda")]
            DeviceChoice::Cuda(index) => Device::cuda(index),
        }
    }
}

impl std::fmt::Display for DeviceChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceChoice::Ndarray => f.write_str("ndarray"),
            DeviceChoice::Flex => f.write_str("flex"),
            #[cfg(feature = "wgpu")]
            DeviceChoice::Wgpu(WgpuAdapter::Default) => f.write_str("wgpu"),
            #[cfg(feature = "wgpu")]
            DeviceChoice::Wgpu(WgpuAdapter::Discrete(i)) => write!(f, "wgpu:{i}"),
            #[cfg(feature = "wgpu")]
            DeviceChoice::Wgpu(WgpuAdapter::Cpu) => f.write_str("wgpu:cpu"),
            #[cfg(feature = "cuda")]
            DeviceChoice::Cuda(i) => write!(f, "cuda:{i}"),
        }
    }
}

/// A GPU backend named by a build that does not have it: the message says how to build one that does.
fn not_built(feature: &str) -> String {
    format!(
        "this binary was built without the `{feature}` cargo feature; build with \
         `cargo run --release --features {feature} --bin …`"
    )
}

/// The N of `backend:N` in the device name `text`.
#[cfg_attr(not(any(feature = "wgpu", feature = "cuda")), allow(dead_code))]
fn device_index(text: &str, index: &str) -> Result<usize, String> {
    index
        .parse()
        .map_err(|_| format!("`{text}`: `{index}` is not a device index"))
}

impl std::str::FromStr for DeviceChoice {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let text = text.trim().to_ascii_lowercase();
        let (backend, index) = match text.split_once(':') {
            Some((backend, index)) => (backend, Some(index)),
            None => (text.as_str(), None),
        };
        match (backend, index) {
            ("ndarray", None) => Ok(DeviceChoice::Ndarray),
            ("flex", None) => Ok(DeviceChoice::Flex),
            ("ndarray" | "flex", Some(_)) => Err(format!(
                "`{text}`: {backend} has one device, and takes no index"
            )),
            #[cfg(feature = "wgpu")]
            ("wgpu", None) => Ok(DeviceChoice::Wgpu(WgpuAdapter::Default)),
            #[cfg(feature = "wgpu")]
            ("wgpu", Some("cpu")) => Ok(DeviceChoice::Wgpu(WgpuAdapter::Cpu)),
            #[cfg(feature = "wgpu")]
            ("wgpu", Some(index)) => Ok(DeviceChoice::Wgpu(WgpuAdapter::Discrete(device_index(
                &text, index,
            )?))),
            #[cfg(not(feature = "wgpu"))]
            ("wgpu", _) => Err(not_built("wgpu")),
            #[cfg(feature = "cuda")]
            ("cuda", index) => Ok(DeviceChoice::Cuda(
                index
                    .map(|i| device_index(&text, i))
                    .transpose()?
                    .unwrap_or(0),
            )),
            #[cfg(not(feature = "cuda"))]
            ("cuda", _) => Err(not_built("cuda")),
            _ => Err(format!(
                "`{text}` is no device: use ndarray, flex, wgpu[:N|:cpu] or cuda[:N]"
            )),
        }
    }
}

impl serde::Serialize for DeviceChoice {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for DeviceChoice {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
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
    use super::DeviceChoice;

    #[test]
    fn device_names_round_trip_and_bad_ones_say_why() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            assert_eq!(choice.to_string().parse::<DeviceChoice>(), Ok(choice));
        }
        assert_eq!("NdArray".parse::<DeviceChoice>(), Ok(DeviceChoice::Ndarray));
        let error = "flex:1".parse::<DeviceChoice>().unwrap_err();
        assert!(error.contains("takes no index"), "{error}");
        let error = "tpu".parse::<DeviceChoice>().unwrap_err();
        assert!(error.contains("no device"), "{error}");
        #[cfg(not(feature = "wgpu"))]
        assert!(
            "wgpu:0"
                .parse::<DeviceChoice>()
                .unwrap_err()
                .contains("--features wgpu")
        );
        #[cfg(feature = "wgpu")]
        {
            use super::WgpuAdapter;
            for (text, adapter) in [
                ("wgpu", WgpuAdapter::Default),
                ("wgpu:2", WgpuAdapter::Discrete(2)),
                ("wgpu:cpu", WgpuAdapter::Cpu),
            ] {
                let choice = DeviceChoice::Wgpu(adapter);
                assert_eq!(text.parse::<DeviceChoice>(), Ok(choice));
                assert_eq!(choice.to_string(), text);
            }
            assert!(
                "wgpu:x"
                    .parse::<DeviceChoice>()
                    .unwrap_err()
                    .contains("not a device index")
            );
        }
        let json = serde_json::to_string(&DeviceChoice::Flex).unwrap();
        assert_eq!(json, "\"flex\"");
        assert_eq!(
            serde_json::from_str::<DeviceChoice>(&json).unwrap(),
            DeviceChoice::Flex
        );
    }

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_every_allocator_setting() {
        assert!(super::keep_freed_memory());
    }
}
