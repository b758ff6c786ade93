//! The Chamfer distance between every group and every part of one cloud, on the host.
//!
//! Chamfer part pooling needs it for every cloud, and it needs no gradients: it is geometry, like FPS and kNN.
//! The tensor form ([`ChamferPooling::chamfer_matrix`](crate::model::pooling::ChamferPooling::chamfer_matrix))
//! builds a [N, K, N] masked distance tensor; these loops touch each point pair once and took pooling from
//! 36 ms to under 3 ms per 1024-point cloud on ndarray.

use rayon::prelude::*;

use crate::parallel::wide;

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
    let width = num_parts.max(1);
    // Each task's rows are its own, so the split changes no value; inside a one-thread pool it runs in place.
    out.par_chunks_mut(width * GROUPS_PER_TASK)
        .enumerate()
        .for_each(|(t, rows)| {
            let mut group = [vec![0.0f32; m], vec![0.0f32; m], vec![0.0f32; m]];
            let mut seen = Vec::new();
            // The whole row loop sits in `wide`'s closure, so that its distance loops take the wider instructions.
            wide(
                #[inline(always)]
                || {
                    for (r, row) in rows.chunks_mut(width).enumerate() {
                        let j = t * GROUPS_PER_TASK + r;
                        for (s, &i) in members[j * m..(j + 1) * m].iter().enumerate() {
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
                            // One pass over the group × part distances gives both directions: each group
                            // point's nearest part point (returned) and each part point's nearest group point so
                            // far (`seen`).
                            seen.clear();
                            seen.resize(n, f32::INFINITY);
                            // A plain loop: a closure here would be compiled apart, for baseline x86-64.
                            let mut g2p = 0.0f32;
                            for ((&x, &y), &z) in group[0].iter().zip(&group[1]).zip(&group[2]) {
                                g2p += nearest_both(x, y, z, part, &mut seen);
                            }
                            let g2p = g2p / m as f32;
                            let p2g: f32 = seen.iter().sum::<f32>() / n as f32;
                            row[k] = g2p + p2g;
                        }
                    }
                },
            );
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
#[inline(always)]
pub(crate) fn nearest(x: f32, y: f32, z: f32, set: &[Vec<f32>; 3]) -> f32 {
    let n = set[0].len();
    let (xs, ys, zs) = (&set[0][..n], &set[1][..n], &set[2][..n]);
    let body = n - n % LANES;
    let mut lanes = [f32::INFINITY; LANES];
    for ((a, b), c) in xs[..body]
        .chunks_exact(LANES)
        .zip(ys[..body].chunks_exact(LANES))
        .zip(zs[..body].chunks_exact(LANES))
    {
        for l in 0..LANES {
            let d = (a[l] - x) * (a[l] - x) + (b[l] - y) * (b[l] - y) + (c[l] - z) * (c[l] - z);
            lanes[l] = lesser(lanes[l], d);
        }
    }
    let mut best = lanes.into_iter().fold(f32::INFINITY, lesser);
    for t in body..n {
        best = lesser(
            best,
            (xs[t] - x) * (xs[t] - x) + (ys[t] - y) * (ys[t] - y) + (zs[t] - z) * (zs[t] - z),
        );
    }
    best
}

/// The smaller of two finite values, as a select: `f32::min`'s NaN rule costs a compare and a blend per lane.
#[inline(always)]
fn lesser(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

/// Lanes of [`nearest`]'s running minimum: two AVX2 registers.
const LANES: usize = 16;

/// [`nearest`] from (x, y, z), which also lowers each `seen[t]` to the squared distance to point t of `set`:
/// the pass that finds a group point's nearest part point holds every part point's distance to it.
#[inline(always)]
fn nearest_both(x: f32, y: f32, z: f32, set: &[Vec<f32>; 3], seen: &mut [f32]) -> f32 {
    let n = seen.len();
    let (xs, ys, zs) = (&set[0][..n], &set[1][..n], &set[2][..n]);
    let body = n - n % LANES;
    let mut lanes = [f32::INFINITY; LANES];
    for (((a, b), c), s) in xs[..body]
        .chunks_exact(LANES)
        .zip(ys[..body].chunks_exact(LANES))
        .zip(zs[..body].chunks_exact(LANES))
        .zip(seen[..body].chunks_exact_mut(LANES))
    {
        // Lowered with `f32::min` in a copy and stored whole: a select into `s` itself became a masked store.
        let mut lowered: [f32; LANES] = (&*s).try_into().expect("chunks of LANES");
        for l in 0..LANES {
            let d = (a[l] - x) * (a[l] - x) + (b[l] - y) * (b[l] - y) + (c[l] - z) * (c[l] - z);
            lanes[l] = lesser(lanes[l], d);
            lowered[l] = lowered[l].min(d);
        }
        s.copy_from_slice(&lowered);
    }
    let mut best = lanes.into_iter().fold(f32::INFINITY, lesser);
    for t in body..n {
        let d = (xs[t] - x) * (xs[t] - x) + (ys[t] - y) * (ys[t] - y) + (zs[t] - z) * (zs[t] - z);
        best = lesser(best, d);
        seen[t] = lesser(seen[t], d);
    }
    best
}
