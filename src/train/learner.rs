//! What every Learner run here shares: resuming from the last complete checkpoint, atomic checkpoints, the quiet
//! renderer off a terminal, and a training that stopped on an error reported as one.

use std::path::Path;

use burn::train::{LearnerModel, LearningResult, SupervisedTraining};

pub use super::checkpoint::latest_checkpoint;
use super::checkpoint::with_atomic_checkpointers;
use super::renderer::quiet_renderer;
use crate::error::Error;

/// Checkpoints every epoch atomically under `dir/checkpoint`, continues from `checkpoint` when given, and prints
/// one line per epoch when stdout is no terminal.
pub fn resume_and_render<M: LearnerModel>(
    training: SupervisedTraining<M>,
    dir: &Path,
    checkpoint: Option<usize>,
) -> SupervisedTraining<M> {
    let mut training = with_atomic_checkpointers(training, dir);
    if let Some(epoch) = checkpoint {
        training = training.checkpoint(epoch);
    }
    if let Some(renderer) = quiet_renderer() {
        training = training.renderer(renderer);
    }
    training
}

/// The trained model, or the error that stopped training (a checkpoint that could not be written, a sample that
/// could not be read), named with the training folder: a partly trained model is never saved as the result.
pub fn trained<M>(result: LearningResult<M>, dir: &Path) -> crate::Result<M> {
    if let Some(error) = result.error {
        return Err(Error::Invalid {
            path: dir.to_path_buf(),
            problem: format!("training stopped: {error}"),
        });
    }
    if let Some(stop) = result.interrupted {
        return Err(Error::Invalid {
            path: dir.to_path_buf(),
            problem: format!(
                "training was interrupted ({}); run again with --resume to continue",
                stop.reason.unwrap_or_else(|| "no reason given".into())
            ),
        });
    }
    Ok(result.model)
}

/// Whether a stage that writes `result` after training in `dir` for `num_epochs` is done: its result exists, and
/// a resume has no later epochs to train (a longer config resumed continues from the last checkpoint).
pub fn finished(dir: &Path, result: &Path, num_epochs: usize, resume: bool) -> bool {
    result.exists() && (!resume || latest_checkpoint(dir).is_none_or(|epoch| epoch >= num_epochs))
}
