//! What every Learner run here shares: resuming from the last checkpoint, and the quiet renderer off a terminal.

use std::path::Path;

use burn::train::{LearnerModel, SupervisedTraining};

use super::renderer::quiet_renderer;

/// The latest epoch with a model checkpoint under `dir/checkpoint`.
pub fn latest_checkpoint(dir: &Path) -> Option<usize> {
    std::fs::read_dir(dir.join("checkpoint"))
        .ok()?
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            name.strip_prefix("model-")?
                .strip_suffix(".bpk")?
                .parse()
                .ok()
        })
        .max()
}

/// Continues from `checkpoint` when given, and prints one line per epoch when stdout is no terminal.
pub fn resume_and_render<M: LearnerModel>(
    mut training: SupervisedTraining<M>,
    checkpoint: Option<usize>,
) -> SupervisedTraining<M> {
    if let Some(epoch) = checkpoint {
        training = training.checkpoint(epoch);
    }
    if let Some(renderer) = quiet_renderer() {
        training = training.renderer(renderer);
    }
    training
}
