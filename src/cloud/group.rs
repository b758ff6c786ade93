//! Point-BERT's grouping, on the host: farthest-point sampling picks G centres and kNN takes M points around each,
//! recentred on its centre. Neither needs gradients, and a host loop beats tensor round trips at this size.

use burn::config::Config;

use super::fps::farthest_point_sampling;
use crate::parallel::wide;

#[derive(Config, Debug)]
pub struct GroupingConfig {
    /// G: groups per cloud.
    #[config(default = 64)]
    pub num_groups: usize,
    /// M: points per group.
    #[config(default = 32)]
    pub group_size: usize,
}

/// The groups of one cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Grouping {
    /// [G, 3]: group centres, in cloud coordinates.
    pub centres: Vec<[f32; 3]>,
    /// [G, M]: indices into the cloud of each group's points, nearest first.
    pub members: Vec<u32>,
    pub group_size: usize,
}

impl Grouping {
    /// Groups `points`. FPS starts at `start`, so the first pick is the caller's (seeded) choice.
    pub fn new(points: &[[f32; 3]], config: &GroupingConfig, start: usize) -> Self {
        let start = start.min(points.len().saturating_sub(1));
        let centre_idx = farthest_point_sampling(points, config.num_groups, &[start]);
        let centres: Vec<[f32; 3]> = centre_idx.iter().map(|&i| points[i]).collect();
        let members = knn(&centres, points, config.group_size);
        Self {
            centres,
            members,
            group_size: config.group_size.min(points.len()),
        }
    }

    pub fn num_groups(&self) -> usize {
        self.centres.len()
    }

    /// [G, M, 3]: each group's points minus its centre, flattened.
    pub fn neighbourhoods(&self, points: &[[f32; 3]]) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.members.len() * 3);
        for (g, centre) in self.centres.iter().enumerate() {
            for &i in &self.members[g * self.group_size..(g + 1) * self.group_size] {
                let p = points[i as usize];
                out.extend([p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]]);
            }
        }
        out
    }
}

/// Every how many points [`knn`] samples to bound the k-th distance before its exact selection.
const SAMPLE_STRIDE: usize = 4;

/// For every query, the indices of its `k` nearest `points`, nearest first (ties by lower index).
///
/// # Shapes
/// `queries`: [Q, 3], `points`: [P, 3]; returns [Q, min(k, P)].
pub fn knn(queries: &[[f32; 3]], points: &[[f32; 3]], k: usize) -> Vec<u32> {
    let k = k.min(points.len());
    let mut out = Vec::with_capacity(queries.len() * k);
    if k == 0 {
        return out;
    }
    // Coordinate columns, so that the distance pass loads whole registers. Each distance's bits are remapped so
    // that integer order is `f32::total_cmp`'s; beside its index in a u64, integer order is (distance, index),
    // and the selections run on plain integers.
    let [xs, ys, zs] = [0, 1, 2].map(|c| points.iter().map(|p| p[c]).collect::<Vec<f32>>());
    let mut keys = vec![0u32; points.len()];
    let mut sample: Vec<u32> = Vec::with_capacity(points.len() / SAMPLE_STRIDE + 1);
    let mut candidates: Vec<u64> = Vec::with_capacity(points.len());
    for q in queries {
        wide(
            #[inline(always)]
            || {
                for (((key, &x), &y), &z) in keys.iter_mut().zip(&xs).zip(&ys).zip(&zs) {
                    let (dx, dy, dz) = (x - q[0], y - q[1], z - q[2]);
                    let bits = (dx * dx + dy * dy + dz * dz).to_bits();
                    *key = if bits >> 31 == 1 {
                        !bits
                    } else {
                        bits | 1 << 31
                    };
                }
            },
        );
        // The k-th nearest of every SAMPLE_STRIDE-th point bounds the k-th nearest of all, so only points within
        // it (about SAMPLE_STRIDE · k of them) go to the exact selection.
        sample.clear();
        sample.extend(keys.iter().step_by(SAMPLE_STRIDE));
        let bound = if sample.len() >= k && k < keys.len() {
            *sample.select_nth_unstable(k - 1).1
        } else {
            u32::MAX
        };
        candidates.clear();
        candidates.extend(
            keys.iter()
                .enumerate()
                .filter(|&(_, &key)| key <= bound)
                .map(|(i, &key)| (key as u64) << 32 | i as u64),
        );
        if k < candidates.len() {
            candidates.select_nth_unstable(k - 1);
            candidates.truncate(k);
        }
        candidates.sort_unstable();
        out.extend(candidates.iter().map(|&c| c as u32));
    }
    out
}
