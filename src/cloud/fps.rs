//! Farthest-point sampling on the host: it needs no gradients and is a tight loop over f32 triples.

use crate::parallel::wide;

/// Picks `n` indices of `points`, each the farthest from those already picked. `seeds` are picked first, in
/// order (this is how every part keeps a point); with no seeds the first point starts.
///
/// # Shapes
/// `points`: [num_points, 3]; returns [min(n, num_points)].
pub fn farthest_point_sampling(points: &[[f32; 3]], n: usize, seeds: &[usize]) -> Vec<usize> {
    let n = n.min(points.len());
    let mut picked = Vec::with_capacity(n);
    if n == 0 {
        return picked;
    }
    let mut dist = vec![f32::INFINITY; points.len()];
    // Coordinate columns, so that the distance pass loads whole registers.
    let [xs, ys, zs] = [0, 1, 2].map(|c| points.iter().map(|p| p[c]).collect::<Vec<f32>>());
    // Folds the new point into the distances, then returns the farthest point (the first, on ties). Two plain
    // passes, each over lanes, so that both vectorise; the one-pass loop's running argmax was a branch per point.
    let take = |i: usize, dist: &mut [f32]| -> usize {
        let c = points[i];
        wide(
            #[inline(always)]
            || {
                for (((d, &x), &y), &z) in dist.iter_mut().zip(&xs).zip(&ys).zip(&zs) {
                    let (dx, dy, dz) = (x - c[0], y - c[1], z - c[2]);
                    *d = d.min(dx * dx + dy * dy + dz * dz);
                }
                farthest(dist)
            },
        )
    };
    let mut next = 0;
    for &s in seeds.iter().take(n) {
        picked.push(s);
        next = take(s, &mut dist);
    }
    if picked.is_empty() {
        picked.push(0);
        next = take(0, &mut dist);
    }
    while picked.len() < n {
        picked.push(next);
        next = take(next, &mut dist);
    }
    picked
}

/// The index of the largest of `dist`, the first of equals; 0 for an empty slice.
#[inline(always)]
fn farthest(dist: &[f32]) -> usize {
    const LANES: usize = 16;
    let body = dist.len() - dist.len() % LANES;
    // Each lane keeps its first maximum; the lanes' maxima then go to the lowest index among the largest.
    let mut value = [f32::NEG_INFINITY; LANES];
    let mut index = [0usize; LANES];
    for (c, chunk) in dist[..body].chunks_exact(LANES).enumerate() {
        for l in 0..LANES {
            if chunk[l] > value[l] {
                value[l] = chunk[l];
                index[l] = c * LANES + l;
            }
        }
    }
    let (mut far, mut far_d) = (0, f32::NEG_INFINITY);
    for l in 0..LANES {
        if value[l] > far_d || (value[l] == far_d && index[l] < far) {
            far = index[l];
            far_d = value[l];
        }
    }
    for (k, &d) in dist.iter().enumerate().skip(body) {
        if d > far_d {
            far = k;
            far_d = d;
        }
    }
    far
}

/// Farthest-point sampling of `n` points in which every part keeps at least `per_part` of its points (all of
/// them when it has fewer). The floors take at most half of `n`, at least one point a part: a keyboard of 116
/// keys keeps 4 points a key and half the cloud for the whole surface, where 8 a key would leave its frame 96 of
/// 1024. Each part's share is picked first by farthest-point sampling within the part. A part of one point has no
/// shape to name and no extent to tell which neighbour it hangs on.
///
/// # Shapes
/// `points`, `labels`: [num_points]; labels in 0..num_parts; returns [min(n, num_points)].
pub fn part_seeded_fps(
    points: &[[f32; 3]],
    labels: &[u32],
    num_parts: usize,
    n: usize,
    per_part: usize,
) -> Vec<usize> {
    let per_part = per_part.min(n / (2 * num_parts.max(1))).max(1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); num_parts];
    for (i, &l) in labels.iter().enumerate() {
        if let Some(m) = members.get_mut(l as usize) {
            m.push(i);
        }
    }
    let mut seeds = Vec::with_capacity(num_parts * per_part);
    for part in members.iter().filter(|m| !m.is_empty()) {
        let own: Vec<[f32; 3]> = part.iter().map(|&i| points[i]).collect();
        seeds.extend(
            farthest_point_sampling(&own, per_part, &[])
                .into_iter()
                .map(|k| part[k]),
        );
    }
    farthest_point_sampling(points, n, &seeds)
}
