//! A training loader whose order is a pure function of (seed, epoch), so that a resumed run sees the same
//! batches as one never interrupted. Burn's own shuffling draws each epoch's order from one RNG that lives only
//! in memory, so after a resume epoch k+1 would get epoch 1's order.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, RwLock};

use burn::data::dataloader::batcher::Batcher;
use burn::data::dataloader::{DataLoader, DataLoaderBuilder, DataLoaderIterator};
use burn::data::dataset::{Dataset, DatasetError};
use burn::prelude::*;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use crate::graph::stable_hash;

/// The order of `len` items in `epoch` (1-based, as the Learner counts) of a run seeded with `seed`.
pub fn epoch_order(seed: u64, epoch: usize, len: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..len).collect();
    let mut rng = StdRng::seed_from_u64(stable_hash(&[
        b"epoch order",
        &seed.to_le_bytes(),
        &(epoch as u64).to_le_bytes(),
    ]));
    order.shuffle(&mut rng);
    order
}

/// The seed of the random draws (Gumbel noise, sampled points) of training step `step` (0-based, counted over
/// the whole run), so that a resumed run draws what an uninterrupted one would.
pub fn step_seed(seed: u64, step: usize) -> u64 {
    stable_hash(&[b"step", &seed.to_le_bytes(), &(step as u64).to_le_bytes()])
}

/// The current epoch's permutation, shared between the loader (which sets it) and the dataset view the
/// workers read through.
struct EpochOrder {
    seed: u64,
    len: usize,
    /// The last epoch started.
    epoch: AtomicUsize,
    order: RwLock<Vec<usize>>,
}

impl EpochOrder {
    fn new(seed: u64, len: usize, done_epochs: usize) -> Self {
        Self {
            seed,
            len,
            epoch: AtomicUsize::new(done_epochs),
            order: RwLock::new((0..len).collect()),
        }
    }

    fn start_next_epoch(&self) {
        let epoch = self.epoch.fetch_add(1, Ordering::SeqCst) + 1;
        let order = epoch_order(self.seed, epoch, self.len);
        *self.order.write().unwrap_or_else(|e| e.into_inner()) = order;
    }

    fn index(&self, i: usize) -> Option<usize> {
        self.order
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(i)
            .copied()
    }
}

/// `base` read through the current epoch's permutation.
struct Permuted<D> {
    base: Arc<D>,
    order: Arc<EpochOrder>,
}

impl<I, D: Dataset<I>> Dataset<I> for Permuted<D> {
    fn get(&self, index: usize) -> Result<I, DatasetError> {
        let i = self.order.index(index).ok_or_else(|| {
            DatasetError::new(std::io::Error::other(format!(
                "index {index} is past the epoch's {} items",
                self.base.len()
            )))
        })?;
        self.base.get(i)
    }

    fn len(&self) -> usize {
        self.base.len()
    }
}

/// Burn's unshuffled loader over a [`Permuted`] view; each `iter` starts the next epoch's order first.
pub struct EpochShuffledLoader<O> {
    inner: Arc<dyn DataLoader<O>>,
    order: Arc<EpochOrder>,
}

impl<O: Send + 'static> DataLoader<O> for EpochShuffledLoader<O> {
    fn iter<'a>(&'a self) -> Box<dyn DataLoaderIterator<O> + 'a> {
        self.order.start_next_epoch();
        self.inner.iter()
    }

    fn num_items(&self) -> usize {
        self.inner.num_items()
    }

    fn to_device(&self, device: &Device) -> Arc<dyn DataLoader<O>> {
        Arc::new(Self {
            inner: self.inner.to_device(device),
            order: self.order.clone(),
        })
    }

    fn slice(&self, start: usize, end: usize) -> Arc<dyn DataLoader<O>> {
        Arc::new(Self {
            inner: self.inner.slice(start, end),
            order: self.order.clone(),
        })
    }
}

/// A training loader over `dataset` in batches of `batch_size`, shuffled per epoch from `seed`, that starts after
/// `done_epochs` epochs (the checkpoint a run resumes from). One worker prepares batches beside the step, as
/// Burn's own loader does with `num_workers(1)`.
pub fn shuffled_loader<I, O, B, D>(
    batcher: B,
    batch_size: usize,
    seed: u64,
    done_epochs: usize,
    dataset: D,
) -> Arc<dyn DataLoader<O>>
where
    I: Send + Sync + Clone + std::fmt::Debug + 'static,
    O: Send + Clone + std::fmt::Debug + 'static,
    B: Batcher<I, O> + 'static,
    D: Dataset<I> + 'static,
{
    let order = Arc::new(EpochOrder::new(seed, dataset.len(), done_epochs));
    let view = Permuted {
        base: Arc::new(dataset),
        order: order.clone(),
    };
    let inner = DataLoaderBuilder::new(batcher)
        .batch_size(batch_size)
        .num_workers(1)
        .build(view);
    Arc::new(EpochShuffledLoader { inner, order })
}
