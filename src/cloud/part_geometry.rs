//! Where each part sits and how large it is, read straight off the labeled cloud.
//!
//! The tokenizer's φ are codebook vectors of recentred groups: they say what a part looks like, not where it is.
//! A drawer's opening, which handle belongs to which door, and a hinge's angle are questions of position, so the
//! GNN may take these descriptors beside ψ (`MpnnConfig::geometry_dim`; 0 is the paper's ψ alone).

use rayon::prelude::*;

use crate::parallel::wide;

use super::part_chamfer::{nearest as nearest_sq, part_columns};

/// Centroid (3), bounding-box minimum (3) and maximum (3), standard deviation per axis (3), fraction of points (1),
/// and the correlations of (x, y), (x, z), (y, z) (3). The standard deviations of a hinged panel are the same at
/// θ and 180° − θ; the correlations' signs tell them apart.
pub const PART_GEOMETRY_DIM: usize = 16;

const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// Points whose nearest-part distances one task of [`pair_geometry_with`] computes.
const POINTS_PER_TASK: usize = 64;

/// [num_parts, PART_GEOMETRY_DIM], row-major, in cloud units. A part with no points gets zeros.
pub fn part_geometry(points: &[[f32; 3]], labels: &[u32], num_parts: usize) -> Vec<f32> {
    let mut count = vec![0usize; num_parts];
    let mut sum = vec![[0f64; 3]; num_parts];
    let mut sum_sq = vec![[0f64; 3]; num_parts];
    let mut sum_cross = vec![[0f64; 3]; num_parts];
    let mut min = vec![[f32::INFINITY; 3]; num_parts];
    let mut max = vec![[f32::NEG_INFINITY; 3]; num_parts];
    for (p, &l) in points.iter().zip(labels) {
        let k = l as usize;
        if k >= num_parts {
            continue;
        }
        count[k] += 1;
        for a in 0..3 {
            sum[k][a] += p[a] as f64;
            sum_sq[k][a] += (p[a] as f64).powi(2);
            min[k][a] = min[k][a].min(p[a]);
            max[k][a] = max[k][a].max(p[a]);
        }
        for (c, (a, b)) in PAIRS.iter().enumerate() {
            sum_cross[k][c] += p[*a] as f64 * p[*b] as f64;
        }
    }
    let total = points.len().max(1) as f64;
    let mut out = vec![0f32; num_parts * PART_GEOMETRY_DIM];
    for k in 0..num_parts {
        if count[k] == 0 {
            continue;
        }
        let row = &mut out[k * PART_GEOMETRY_DIM..(k + 1) * PART_GEOMETRY_DIM];
        let n = count[k] as f64;
        let mean = sum[k].map(|s| s / n);
        let mut std = [0f64; 3];
        for a in 0..3 {
            std[a] = (sum_sq[k][a] / n - mean[a] * mean[a]).max(0.0).sqrt();
            row[a] = mean[a] as f32;
            row[3 + a] = min[k][a];
            row[6 + a] = max[k][a];
            row[9 + a] = std[a] as f32;
        }
        row[12] = (n / total) as f32;
        for (c, &(a, b)) in PAIRS.iter().enumerate() {
            let cov = sum_cross[k][c] / n - mean[a] * mean[b];
            let denominator = std[a] * std[b];
            row[13 + c] = if denominator > 1e-12 {
                (cov / denominator).clamp(-1.0, 1.0) as f32
            } else {
                0.0
            };
        }
    }
    out
}

/// Centroid offset c_j − c_i (3), the smallest distance between the two parts' points (1), the mean distance
/// from j's points to part i (1), and the last two less their minimum over every candidate parent i of j (2).
/// The relative pair says how i compares with j's other candidates: a part hangs on the one it touches most, and
/// a per-pair network cannot see the competition otherwise.
pub const PAIR_GEOMETRY_DIM: usize = 7;

/// [num_parts · (num_parts − 1), PAIR_GEOMETRY_DIM] over the ordered pairs (i, j), i ≠ j, row-major, in cloud
/// units. Parts joined by a joint touch: the distances tell a handle's drawer from its neighbour's.
pub fn pair_geometry(points: &[[f32; 3]], labels: &[u32], num_parts: usize) -> Vec<f32> {
    pair_geometry_with(points, labels, &part_geometry(points, labels, num_parts))
}

/// [`pair_geometry`] given the cloud's [`part_geometry`], which holds the centroids, when it is at hand.
pub fn pair_geometry_with(points: &[[f32; 3]], labels: &[u32], geometry: &[f32]) -> Vec<f32> {
    let num_parts = geometry.len() / PART_GEOMETRY_DIM;
    let part_of = |l: u32| (l as usize) < num_parts;
    // nearest[p · K + k]: point p's squared distance to the nearest point of part k, taken over the part's
    // coordinate columns. Rows are split over rayon; each is its own, so the split changes no value.
    let columns = part_columns(points, labels, num_parts);
    let width = num_parts.max(1);
    let mut nearest = vec![f32::INFINITY; points.len() * num_parts];
    nearest
        .par_chunks_mut(width * POINTS_PER_TASK)
        .enumerate()
        .for_each(|(t, rows)| {
            wide(
                #[inline(always)]
                || {
                    for (r, row) in rows.chunks_mut(width).enumerate() {
                        let a = points[t * POINTS_PER_TASK + r];
                        for (slot, part) in row.iter_mut().zip(&columns) {
                            *slot = nearest_sq(a[0], a[1], a[2], part);
                        }
                    }
                },
            );
        });
    let mut min = vec![f32::INFINITY; num_parts * num_parts];
    let mut sum = vec![0f64; num_parts * num_parts];
    let mut count = vec![0usize; num_parts];
    for (p, &l) in labels.iter().enumerate() {
        if !part_of(l) {
            continue;
        }
        let j = l as usize;
        count[j] += 1;
        for i in 0..num_parts {
            let d = nearest[p * num_parts + i].sqrt();
            min[i * num_parts + j] = min[i * num_parts + j].min(d);
            sum[i * num_parts + j] += d as f64;
        }
    }
    // min(i, j) is symmetric: each direction saw the other's points.
    let gap = |i: usize, j: usize| {
        let m = min[i * num_parts + j].min(min[j * num_parts + i]);
        if m.is_finite() { m } else { 0.0 }
    };
    let mean = |i: usize, j: usize| (sum[i * num_parts + j] / count[j].max(1) as f64) as f32;
    // The closest candidate parent of each j, by either distance.
    let best = |j: usize, f: &dyn Fn(usize, usize) -> f32| {
        (0..num_parts)
            .filter(|&i| i != j)
            .map(|i| f(i, j))
            .fold(f32::INFINITY, f32::min)
    };
    let best_gap: Vec<f32> = (0..num_parts).map(|j| best(j, &gap)).collect();
    let best_mean: Vec<f32> = (0..num_parts).map(|j| best(j, &mean)).collect();
    let mut out = Vec::with_capacity(num_parts * num_parts.saturating_sub(1) * PAIR_GEOMETRY_DIM);
    for i in 0..num_parts {
        for j in (0..num_parts).filter(|&j| j != i) {
            let (ci, cj) = (i * PART_GEOMETRY_DIM, j * PART_GEOMETRY_DIM);
            for a in 0..3 {
                out.push(geometry[cj + a] - geometry[ci + a]);
            }
            let (g, m) = (gap(i, j), mean(i, j));
            out.extend([g, m, g - best_gap[j], m - best_mean[j]]);
        }
    }
    out
}
