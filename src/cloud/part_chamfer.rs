//! The Chamfer distance between every group and every part of one cloud, on the host.
//!
//! Chamfer part pooling needs it for every cloud, and it needs no gradients: it is geometry, like FPS and kNN.
//! The tensor form ([`ChamferPooling::chamfer_matrix`](crate::model::pooling::ChamferPooling::chamfer_matrix))
//! builds a [N, K, N] masked distance tensor; these loops touch each point pair once and took pooling from
//! 36 ms to under 3 ms per 1024-point cloud on ndarray.

use rayon::prelude::*;

/// [G, K] row-major: CD(group_j, part_k) = mean over the group's points of the squared distance to the nearest
/// point of part k, plus mean over part k's points of the squared distance to the nearest point of the group.
/// A part with no points gets 0 from every group, so its pooling weights are uniform, as in the tensor form. `members` holds each group's `group_size` point indices.
pub fn group_part_chamfer(
    points: &[[f32; 3]],
    labels: &[u32],
    members: &[u32],
    group_size: usize,
    num_parts: usize,
) -> Vec<f32> {
    let m = group_size.max(1);
    let groups = members.len() / m;
    let parts = part_columns(points, labels, num_parts);
    let mut out = vec![0.0f32; groups * num_parts];
    let row = |j: usize, row: &mut [f32], group: &mut [Vec<f32>; 3]| {
        let idx = &members[j * m..(j + 1) * m];
        for (s, &i) in idx.iter().enumerate() {
            let p = points[i as usize];
            for c in 0..3 {
                group[c][s] = p[c];
            }
        }
        for (k, part) in parts.iter().enumerate() {
            let n = part[0].len();
            if n == 0 {
                continue;
            }
            // Group → part: each group point's nearest part point.
            let g2p: f32 = (0..m)
                .map(|s| nearest(group[0][s], group[1][s], group[2][s], part))
                .sum::<f32>()
                / m as f32;
            // Part → group: each part point's nearest group point.
            let p2g: f32 = (0..n)
                .map(|t| nearest(part[0][t], part[1][t], part[2][t], group))
                .sum::<f32>()
                / n as f32;
            row[k] = g2p + p2g;
        }
    };
    let width = num_parts.max(1);
    // Each task's rows are its own, so the split changes no value; inside a one-thread pool it runs in place.
    out.par_chunks_mut(width * GROUPS_PER_TASK)
        .enumerate()
        .for_each(|(t, rows)| {
            let mut group = [vec![0.0f32; m], vec![0.0f32; m], vec![0.0f32; m]];
            for (r, out) in rows.chunks_mut(width).enumerate() {
                row(t * GROUPS_PER_TASK + r, out, &mut group);
            }
        });
    out
}

/// Each part's points (labels in 0..num_parts; others are skipped) as three coordinate columns, so that
/// [`nearest`] runs over contiguous floats.
pub(crate) fn part_columns(
    points: &[[f32; 3]],
    labels: &[u32],
    num_parts: usize,
) -> Vec<[Vec<f32>; 3]> {
    let mut parts: Vec<[Vec<f32>; 3]> = vec![Default::default(); num_parts];
    for (p, &l) in points.iter().zip(labels) {
        if let Some(part) = parts.get_mut(l as usize) {
            for c in 0..3 {
                part[c].push(p[c]);
            }
        }
    }
    parts
}

/// Groups whose Chamfer rows one task computes, when [`group_part_chamfer`] splits its groups over rayon.
const GROUPS_PER_TASK: usize = 8;

/// The squared distance from (x, y, z) to the nearest point of `set` (three coordinate columns); ∞ for an empty
/// set.
pub(crate) fn nearest(x: f32, y: f32, z: f32, set: &[Vec<f32>; 3]) -> f32 {
    set[0]
        .iter()
        .zip(&set[1])
        .zip(&set[2])
        .map(|((&a, &b), &c)| (a - x) * (a - x) + (b - y) * (b - y) + (c - z) * (c - z))
        .fold(f32::INFINITY, f32::min)
}
