//! The Learner's checkpoints, written so that a kill at any moment leaves a set a run can resume from: each record
//! goes to a hidden temporary file that is synced and renamed into place, and a resume takes the latest epoch whose
//! model, optimizer and scheduler records all exist and read back.

use std::io::Write;
use std::path::{Path, PathBuf};

use burn::optim::OptimizerRecord;
use burn::optim::lr_scheduler::LrSchedulerRecord;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use burn::train::checkpoint::{Checkpoint, Checkpointer, CheckpointerError};
use burn::train::{LearnerModel, SupervisedTraining};

/// The three records the Learner keeps per epoch, by file prefix.
pub const RECORDS: [&str; 3] = ["model", "optim", "scheduler"];

/// `dir/checkpoint`, where the Learner's checkpoints of a training folder live.
pub fn checkpoint_dir(dir: &Path) -> PathBuf {
    dir.join("checkpoint")
}

/// `dir/checkpoint.earlier`, where a fresh start moves the checkpoints an earlier, unfinished run left in `dir`.
pub fn earlier_checkpoint_dir(dir: &Path) -> PathBuf {
    dir.join("checkpoint.earlier")
}

/// One record kind's files, `<name>-<epoch>.bpk`, written atomically.
pub struct AtomicFileCheckpointer {
    directory: PathBuf,
    name: &'static str,
}

impl AtomicFileCheckpointer {
    pub fn new(directory: &Path, name: &'static str) -> Self {
        Self {
            directory: directory.to_path_buf(),
            name,
        }
    }

    fn path(&self, epoch: usize) -> PathBuf {
        record_path(&self.directory, self.name, epoch)
    }
}

fn record_path(directory: &Path, name: &str, epoch: usize) -> PathBuf {
    directory.join(format!("{name}-{epoch}.bpk"))
}

impl<R: Checkpoint> Checkpointer<R> for AtomicFileCheckpointer {
    fn save(&self, epoch: usize, record: R) -> Result<(), CheckpointerError> {
        std::fs::create_dir_all(&self.directory).map_err(CheckpointerError::IOError)?;
        let path = self.path(epoch);
        let tmp = self
            .directory
            .join(format!(".{}-{epoch}.bpk.tmp", self.name));
        let bytes = record
            .checkpoint_into_bytes()
            .map_err(CheckpointerError::Record)?;
        let written = (|| {
            let mut file = std::fs::File::create(&tmp)?;
            file.write_all(&bytes)?;
            file.sync_all()?;
            std::fs::rename(&tmp, &path)
        })();
        written.map_err(|e| {
            // A full disk leaves no half-written record to be mistaken for a checkpoint.
            let _ = std::fs::remove_file(&tmp);
            CheckpointerError::IOError(std::io::Error::new(
                e.kind(),
                format!("{}: {e}", path.display()),
            ))
        })
    }

    fn delete(&self, epoch: usize) -> Result<(), CheckpointerError> {
        let path = self.path(epoch);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(CheckpointerError::IOError(e))
            }
            _ => Ok(()),
        }
    }

    fn restore(&self, epoch: usize) -> Result<R, CheckpointerError> {
        let bytes = std::fs::read(self.path(epoch)).map_err(CheckpointerError::IOError)?;
        R::checkpoint_from_bytes(Bytes::from_bytes_vec(bytes)).map_err(CheckpointerError::Record)
    }
}

/// Whether all three records of `epoch` exist and parse, so that the Learner's restore cannot fail on them.
fn complete(directory: &Path, epoch: usize) -> bool {
    let read = |name: &str| std::fs::read(record_path(directory, name, epoch)).ok();
    let (Some(model), Some(optim), Some(scheduler)) =
        (read("model"), read("optim"), read("scheduler"))
    else {
        return false;
    };
    ModuleRecord::checkpoint_from_bytes(Bytes::from_bytes_vec(model)).is_ok()
        && OptimizerRecord::checkpoint_from_bytes(Bytes::from_bytes_vec(optim)).is_ok()
        && LrSchedulerRecord::checkpoint_from_bytes(Bytes::from_bytes_vec(scheduler)).is_ok()
}

/// The latest epoch with a complete checkpoint under `dir/checkpoint`: an epoch whose records were being written
/// when the run was killed is passed over for the one before.
pub fn latest_checkpoint(dir: &Path) -> Option<usize> {
    let directory = checkpoint_dir(dir);
    let mut epochs: Vec<usize> = std::fs::read_dir(&directory)
        .ok()?
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            name.strip_prefix("model-")?
                .strip_suffix(".bpk")?
                .parse()
                .ok()
        })
        .collect();
    epochs.sort_unstable();
    epochs
        .into_iter()
        .rev()
        .find(|&epoch| complete(&directory, epoch))
}

/// Registers the atomic checkpointers for the model, optimizer and scheduler under `dir/checkpoint`.
pub fn with_atomic_checkpointers<M: LearnerModel>(
    training: SupervisedTraining<M>,
    dir: &Path,
) -> SupervisedTraining<M> {
    let directory = checkpoint_dir(dir);
    let [model, optim, scheduler] =
        RECORDS.map(|name| AtomicFileCheckpointer::new(&directory, name));
    training.with_custom_checkpointers(model, optim, scheduler)
}
