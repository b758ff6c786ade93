//! What every Learner run here shares: resuming from the last complete checkpoint, atomic checkpoints, the quiet
//! renderer off a terminal, and a training that stopped on an error reported as one.

use std::path::Path;

use burn::train::{
    ExecutionStrategy, LearnerModel, LearningResult, MultiDeviceOptim, SupervisedTraining,
};

use super::checkpoint::checkpoint_dir;
use super::checkpoint::with_atomic_checkpointers;
pub use super::checkpoint::{earlier_checkpoint_dir, latest_checkpoint};
use super::renderer::quiet_renderer;
use crate::device::DeviceChoice;
use crate::error::Error;

/// `training` on `devices`: with several, Burn's multi-device strategy, which gives each device a contiguous
/// slice of every epoch and sums one batch's gradients from each into one optimiser step on the first device;
/// with one or none, the model's own device.
pub fn on_devices<M: LearnerModel>(
    training: SupervisedTraining<M>,
    devices: Option<&[DeviceChoice]>,
) -> SupervisedTraining<M> {
    match devices {
        Some(devices) if devices.len() > 1 => {
            let devices = devices.iter().map(|d| d.device()).collect();
            training.with_training_strategy(
                ExecutionStrategy::multi(devices, MultiDeviceOptim::OptimMainDevice).into(),
            )
        }
        _ => training,
    }
}

/// Optimiser steps in an epoch of `items` in batches of `batch_size` over `devices` devices: one per round of a
/// batch from each device's slice, so the largest slice's (the last one's) batch count.
pub fn steps_per_epoch(items: usize, batch_size: usize, devices: usize) -> usize {
    let devices = devices.max(1);
    let last_slice = items - (devices - 1) * (items / devices);
    last_slice.div_ceil(batch_size.max(1))
}

/// Checkpoints every epoch atomically under `dir/checkpoint`, continues from `checkpoint` when given, and prints
/// one line per epoch when stdout is no terminal. A fresh start sets an earlier run's checkpoints aside first.
pub fn resume_and_render<M: LearnerModel>(
    training: SupervisedTraining<M>,
    dir: &Path,
    checkpoint: Option<usize>,
) -> crate::Result<SupervisedTraining<M>> {
    let mut training = with_atomic_checkpointers(training, dir);
    match checkpoint {
        Some(epoch) => training = training.checkpoint(epoch),
        None => set_aside_earlier_checkpoints(dir)?,
    }
    if let Some(renderer) = quiet_renderer() {
        training = training.renderer(renderer);
    }
    Ok(training)
}

/// Moves `dir/checkpoint`, when it holds a complete epoch, to [`earlier_checkpoint_dir`] (replacing what an older
/// fresh start put there), so that it is kept but a later `--resume` of this run cannot take the earlier run's
/// last epoch for its own.
fn set_aside_earlier_checkpoints(dir: &Path) -> crate::Result<()> {
    if latest_checkpoint(dir).is_none() {
        return Ok(());
    }
    let (current, earlier) = (checkpoint_dir(dir), earlier_checkpoint_dir(dir));
    if earlier.exists() {
        std::fs::remove_dir_all(&earlier).map_err(|e| Error::io(&earlier, e))?;
    }
    std::fs::rename(&current, &earlier).map_err(|e| Error::io(&current, e))?;
    eprintln!(
        "{}: an earlier run's checkpoints were moved to {} (train with --resume to continue a run instead)",
        current.display(),
        earlier.display()
    );
    Ok(())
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
