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

/// The current epoch's permutation, shared between the loaders (which set it) and the dataset view the
/// workers read through.
struct EpochOrder {
    seed: u64,
    len: usize,
    /// The epoch whose order `order` holds (0 before the first).
    order: RwLock<(usize, Vec<usize>)>,
}

impl EpochOrder {
    fn new(seed: u64, len: usize) -> Self {
        Self {
            seed,
            len,
            order: RwLock::new((0, (0..len).collect())),
        }
    }

    /// Makes `epoch`'s order the current one. The slices of one loader (one per device of a multi-device run)
    /// each start every epoch; the first to arrive sets its order, and the others find it set.
    fn start_epoch(&self, epoch: usize) {
        let mut current = self.order.write().unwrap_or_else(|e| e.into_inner());
        if current.0 < epoch {
            *current = (epoch, epoch_order(self.seed, epoch, self.len));
        }
    }

    fn index(&self, i: usize) -> Option<usize> {
        self.order
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .1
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
///
/// A slice (the Learner gives each device of a multi-device run one) counts its own epochs and reads its range
/// of the shared order, so the slices of an epoch together cover that epoch's permutation once.
pub struct EpochShuffledLoader<O> {
    inner: Arc<dyn DataLoader<O>>,
    order: Arc<EpochOrder>,
    /// The last epoch this loader started.
    epoch: Arc<AtomicUsize>,
}

impl<O: Send + 'static> DataLoader<O> for EpochShuffledLoader<O> {
    fn iter<'a>(&'a self) -> Box<dyn DataLoaderIterator<O> + 'a> {
        let epoch = self.epoch.fetch_add(1, Ordering::SeqCst) + 1;
        self.order.start_epoch(epoch);
        self.inner.iter()
    }

    fn num_items(&self) -> usize {
        self.inner.num_items()
    }

    fn to_device(&self, device: &Device) -> Arc<dyn DataLoader<O>> {
        Arc::new(Self {
            inner: self.inner.to_device(device),
            order: self.order.clone(),
            epoch: self.epoch.clone(),
        })
    }

    fn slice(&self, start: usize, end: usize) -> Arc<dyn DataLoader<O>> {
        let epoch = self.epoch.load(Ordering::SeqCst);
        Arc::new(Self {
            inner: self.inner.slice(start, end),
            order: self.order.clone(),
            epoch: Arc::new(AtomicUsize::new(epoch)),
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
    let order = Arc::new(EpochOrder::new(seed, dataset.len()));
    let view = Permuted {
        base: Arc::new(dataset),
        order: order.clone(),
    };
    let inner = DataLoaderBuilder::new(batcher)
        .batch_size(batch_size)
        .num_workers(1)
        .build(view);
    Arc::new(EpochShuffledLoader {
        inner,
        order,
        epoch: Arc::new(AtomicUsize::new(done_epochs)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::data::dataset::InMemDataset;

    #[derive(Clone)]
    struct Items;

    impl Batcher<usize, Vec<usize>> for Items {
        fn batch(&self, items: Vec<usize>, _: &Device) -> Vec<usize> {
            items
        }
    }

    fn epoch_items(loader: &dyn DataLoader<Vec<usize>>) -> Vec<usize> {
        let mut items = Vec::new();
        for batch in loader.iter() {
            items.extend(batch.expect("an in-memory item reads"));
        }
        items
    }

    fn loader(done_epochs: usize) -> Arc<dyn DataLoader<Vec<usize>>> {
        shuffled_loader(
            Items,
            3,
            9,
            done_epochs,
            InMemDataset::new((0..10).collect()),
        )
    }

    /// Each epoch is `epoch_order`'s permutation, and a loader resumed after one epoch gives the second.
    #[test]
    fn each_epoch_is_its_own_permutation_and_a_resumed_loader_continues() {
        let whole = loader(0);
        let (first, second) = (epoch_items(&*whole), epoch_items(&*whole));
        assert_eq!(first, epoch_order(9, 1, 10));
        assert_eq!(second, epoch_order(9, 2, 10));
        assert_ne!(first, second);
        assert_eq!(epoch_items(&*loader(1)), second);
    }

    /// The slices a multi-device run reads (one per device, each starting every epoch) cover each epoch's
    /// permutation once between them, in its order.
    #[test]
    fn slices_share_each_epochs_permutation() {
        let whole = loader(0);
        let slices = [whole.slice(0, 5), whole.slice(5, 10)];
        for epoch in 1..=3 {
            let mut items = epoch_items(&*slices[0]);
            items.extend(epoch_items(&*slices[1]));
            assert_eq!(items, epoch_order(9, epoch, 10), "epoch {epoch}");
        }
    }
}
