//! A quiet renderer for the Learner when stdout is no terminal (CI, logs): one line per split and epoch with its
//! metrics, instead of a line per batch. In a terminal the Learner's own TUI renders.

use std::collections::BTreeMap;
use std::io::IsTerminal;

use burn::train::logger::{EvaluationProgressLogger, TrainingProgressLogger};
use burn::train::metric::MetricDefinition;
use burn::train::renderer::{
    EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation,
    MetricsRendererTraining,
};

/// Prints `epoch e/n <split>: name value, ...` when a split ends.
#[derive(Default)]
pub struct EpochLineRenderer {
    names: BTreeMap<String, String>,
    latest: BTreeMap<String, String>,
    epoch: usize,
    epochs: usize,
    split: String,
}

impl EpochLineRenderer {
    fn record(&mut self, state: MetricState) {
        let entry = match state {
            MetricState::Generic(entry) | MetricState::Numeric(entry, _) => entry,
        };
        let id = format!("{:?}", entry.metric_id);
        let name = self.names.get(&id).cloned().unwrap_or(id);
        // The serialized form is "value,count" or "value,final"; the value is what a reader wants.
        let serialized = entry.serialized_entry.serialized;
        let value = serialized.split(',').next().unwrap_or_default();
        let value = value
            .parse::<f64>()
            .map_or(value.to_string(), |v| format!("{v:.4}"));
        self.latest.insert(name, value);
    }
}

impl MetricsRendererTraining for EpochLineRenderer {
    fn update_train(&mut self, state: MetricState) {
        self.record(state)
    }
    fn update_valid(&mut self, state: MetricState) {
        self.record(state)
    }
}

impl MetricsRendererEvaluation for EpochLineRenderer {
    fn update_test(&mut self, _name: EvaluationName, state: MetricState) {
        self.record(state)
    }
}

impl TrainingProgressLogger for EpochLineRenderer {
    fn start(
        &mut self,
        total_epochs: usize,
        starting_epoch: usize,
        _items: Option<usize>,
        label: Option<&str>,
    ) {
        self.epochs = total_epochs;
        self.epoch = starting_epoch.saturating_sub(1);
        println!(
            "{}: epochs {}..{}",
            label.unwrap_or("training"),
            starting_epoch.max(1),
            total_epochs
        );
    }
    fn update_epoch(&mut self, _epoch: usize) {}
    fn start_split(&mut self, split: &str, _total_items: usize) {
        // Each epoch opens with its training split.
        if split.eq_ignore_ascii_case("train") {
            self.epoch += 1;
        }
        self.split = split.to_string();
        self.latest.clear();
    }
    fn update_split(&mut self, _items_processed: usize) {}
    fn end_split(&mut self) {
        let values: Vec<String> = self
            .latest
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        println!(
            "epoch {}/{} {}: {}",
            self.epoch,
            self.epochs,
            self.split,
            values.join(", ")
        );
    }
    fn end(&mut self) {}
    /// Per-iteration events would print a line per batch, which is what this renderer avoids.
    fn log_event_training(&mut self, _event: String) {}
}

impl EvaluationProgressLogger for EpochLineRenderer {
    fn start_global_progress(&mut self, _total_tests: usize) {}
    fn start_test(&mut self, name: &str, _total_items: usize) {
        self.split = name.to_string();
        self.latest.clear();
    }
    fn update_test_progress(&mut self, _items_processed: usize) {}
    fn end_test(&mut self) {
        self.end_split()
    }
    fn end_global_progress(&mut self) {}
    fn log_event_evaluation(&mut self, _event: String) {}
}

impl MetricsRenderer for EpochLineRenderer {
    fn manual_close(&mut self) {}
    fn register_metric(&mut self, definition: MetricDefinition) {
        self.names.insert(
            format!("{:?}", definition.metric_id),
            definition.name.to_string(),
        );
    }
}

/// The quiet renderer when stdout is not a terminal; `None` lets the Learner pick its TUI.
pub fn quiet_renderer() -> Option<Box<dyn MetricsRenderer>> {
    if std::io::stdout().is_terminal() {
        None
    } else {
        Some(Box::new(EpochLineRenderer::default()))
    }
}
