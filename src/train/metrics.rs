//! Learner metrics for the tokenizer: Chamfer-L1 in units of 10⁻³, KL, and the distinct tokens an epoch used.

use std::collections::HashSet;
use std::marker::PhantomData;
use std::sync::Arc;

use burn::prelude::*;
use burn::tensor::TensorReadError;
use burn::train::metric::state::{FormatOptions, NumericMetricState};
use burn::train::metric::{
    Metric, MetricAttributes, MetricMetadata, MetricName, Numeric, NumericAttributes, NumericEntry,
    SerializedEntry,
};

/// A scalar per batch, averaged over the epoch by the number of clouds.
pub trait ScalarInput: Send + Sync + 'static {
    fn value(&self) -> &Tensor<1>;
    fn count(&self) -> usize;
}

macro_rules! scalar_input {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone)]
        pub struct $name {
            /// [1].
            pub value: Tensor<1>,
            pub count: usize,
        }

        impl ScalarInput for $name {
            fn value(&self) -> &Tensor<1> {
                &self.value
            }
            fn count(&self) -> usize {
                self.count
            }
        }
    };
}

pub(crate) use scalar_input;

scalar_input!(
    /// Chamfer-L1 of the fine reconstruction.
    CdL1Input
);
scalar_input!(
    /// KL(mean token distribution ‖ uniform).
    KlInput
);

/// A scalar metric with a name, a scale and a direction; the Learner shows and logs it.
pub struct ScalarMetric<I> {
    name: MetricName,
    scale: f64,
    higher_is_better: bool,
    state: NumericMetricState,
    input: PhantomData<fn() -> I>,
}

impl<I> Clone for ScalarMetric<I> {
    fn clone(&self) -> Self {
        Self {
            name: self.name.clone(),
            scale: self.scale,
            higher_is_better: self.higher_is_better,
            state: self.state.clone(),
            input: PhantomData,
        }
    }
}

impl<I> ScalarMetric<I> {
    pub fn new(name: &str, scale: f64, higher_is_better: bool) -> Self {
        Self {
            name: Arc::new(name.to_string()),
            scale,
            higher_is_better,
            state: NumericMetricState::new(),
            input: PhantomData,
        }
    }
}

impl<I: ScalarInput> Metric for ScalarMetric<I> {
    type Input = I;

    fn name(&self) -> MetricName {
        self.name.clone()
    }

    fn update(
        &mut self,
        item: &I,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        let value = item.value().clone().mean().try_into_scalar::<f64>()? * self.scale;
        self.state.update(value, item.count());
        Ok(self
            .state
            .compute_update(FormatOptions::new(self.name()).precision(3)))
    }

    fn compute(&mut self) -> Result<SerializedEntry, TensorReadError> {
        Ok(self
            .state
            .compute_final(FormatOptions::new(self.name()).precision(3)))
    }

    fn clear(&mut self) {
        self.state.reset()
    }

    fn attributes(&self) -> MetricAttributes {
        NumericAttributes {
            unit: None,
            higher_is_better: self.higher_is_better,
        }
        .into()
    }
}

impl<I: ScalarInput> Numeric for ScalarMetric<I> {
    fn value(&self) -> Option<NumericEntry> {
        Some(self.state.current_value())
    }
    fn running_value(&self) -> Option<NumericEntry> {
        Some(self.state.running_value())
    }
    fn final_value(&self) -> NumericEntry {
        self.state.final_value()
    }
}

/// The hard tokens of a batch.
#[derive(Debug, Clone)]
pub struct TokensInput {
    /// [batch · G].
    pub tokens: Tensor<1, Int>,
}

/// The number of distinct codebook entries chosen over an epoch: a collapsed codebook shows here first.
#[derive(Clone, Default)]
pub struct TokensUsedMetric {
    seen: HashSet<i64>,
}

impl Metric for TokensUsedMetric {
    type Input = TokensInput;

    fn name(&self) -> MetricName {
        Arc::new("tokens used".to_string())
    }

    fn update(
        &mut self,
        item: &TokensInput,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        let tokens: Vec<i64> = item.tokens.clone().into_data().try_to_vec_as()?;
        self.seen.extend(tokens);
        Ok(self.entry())
    }

    fn compute(&mut self) -> Result<SerializedEntry, TensorReadError> {
        Ok(self.entry())
    }

    fn clear(&mut self) {
        self.seen.clear()
    }

    fn attributes(&self) -> MetricAttributes {
        NumericAttributes {
            unit: None,
            higher_is_better: true,
        }
        .into()
    }
}

impl TokensUsedMetric {
    fn entry(&self) -> SerializedEntry {
        let n = self.seen.len();
        SerializedEntry {
            formatted: format!("{n}"),
            serialized: NumericEntry::Value(n as f64).serialize(),
        }
    }
}

impl Numeric for TokensUsedMetric {
    fn value(&self) -> Option<NumericEntry> {
        Some(NumericEntry::Value(self.seen.len() as f64))
    }
    fn running_value(&self) -> Option<NumericEntry> {
        self.value()
    }
    fn final_value(&self) -> NumericEntry {
        NumericEntry::Value(self.seen.len() as f64)
    }
}
