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
