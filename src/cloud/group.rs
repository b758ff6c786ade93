//! Point-BERT's grouping, on the host: farthest-point sampling picks G centres and kNN takes M points around each,
//! recentred on its centre. Neither needs gradients, and a host loop beats tensor round trips at this size.

use burn::config::Config;

use super::fps::farthest_point_sampling;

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

/// For every query, the indices of its `k` nearest `points`, nearest first (ties by lower index).
///
/// # Shapes
/// `queries`: [Q, 3], `points`: [P, 3]; returns [Q, min(k, P)].
pub fn knn(queries: &[[f32; 3]], points: &[[f32; 3]], k: usize) -> Vec<u32> {
    let k = k.min(points.len());
    let mut out = Vec::with_capacity(queries.len() * k);
    let mut scored: Vec<(f32, u32)> = Vec::with_capacity(points.len());
    for q in queries {
        scored.clear();
        scored.extend(points.iter().enumerate().map(|(i, p)| {
            let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            (dx * dx + dy * dy + dz * dz, i as u32)
        }));
        if k < scored.len() {
            scored.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            scored.truncate(k);
        }
        scored.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.extend(scored.iter().map(|&(_, i)| i));
    }
    out
}
