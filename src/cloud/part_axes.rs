//! Where a joint's axis can lie. A real object's joints turn or slide along a principal direction of the parts
//! they join (a door's hinge along its long edge, a drawer along its depth, a lid along its back edge, a knob
//! along its face's normal) or along the vertical. A regressed axis near one of them is read as that one.

use nalgebra::{Matrix3, SymmetricEigen};

use super::capture::principal_angle;

/// Directions per part: its three principal axes, largest spread first, then its two principal axes in the
/// horizontal plane, the major one first (a flat part's horizontal edges, which its 3-D axes mix with the
/// vertical when it stands at an angle).
pub const PART_DIRECTIONS: usize = 5;

/// [num_parts] of [`PART_DIRECTIONS`] unit vectors from each part's points. A part of fewer than two points
/// gets the frame's axes.
pub fn part_directions(
    points: &[[f32; 3]],
    labels: &[u32],
    num_parts: usize,
) -> Vec<[[f32; 3]; PART_DIRECTIONS]> {
    let mut count = vec![0usize; num_parts];
    let mut sum = vec![[0f64; 3]; num_parts];
    for (p, &l) in points.iter().zip(labels) {
        if let Some(s) = sum.get_mut(l as usize) {
            count[l as usize] += 1;
            (0..3).for_each(|a| s[a] += f64::from(p[a]));
        }
    }
    let mean: Vec<[f64; 3]> = sum
        .iter()
        .zip(&count)
        .map(|(s, &n)| s.map(|v| v / n.max(1) as f64))
        .collect();
    let mut cov = vec![Matrix3::<f64>::zeros(); num_parts];
    for (p, &l) in points.iter().zip(labels) {
        let k = l as usize;
        if k < num_parts {
            let d = nalgebra::Vector3::from_fn(|a, _| f64::from(p[a]) - mean[k][a]);
            cov[k] += d * d.transpose();
        }
    }
    cov.iter()
        .zip(&count)
        .map(|(c, &n)| {
            if n < 2 || !c.iter().all(|v| v.is_finite()) {
                return [
                    [1.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0],
                    [1.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                ];
            }
            let eigen = SymmetricEigen::new(*c);
            // Largest spread first, so that a feature built from them keeps its order.
            let mut order = [0, 1, 2];
            order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
            let v = |k: usize| {
                let e = eigen.eigenvectors.column(order[k]);
                [e[0] as f32, e[1] as f32, e[2] as f32]
            };
            let angle = principal_angle(c[(0, 0)], c[(1, 1)], c[(0, 1)]);
            let (cos, sin) = (angle.cos() as f32, angle.sin() as f32);
            [v(0), v(1), v(2), [cos, sin, 0.0], [-sin, cos, 0.0]]
        })
        .collect()
}

/// The directions a joint between parts `parent` and `child` may lie along: both parts' directions, then the
/// vertical.
pub fn joint_axis_candidates(
    directions: &[[[f32; 3]; PART_DIRECTIONS]],
    parent: usize,
    child: usize,
) -> impl Iterator<Item = [f32; 3]> + '_ {
    directions[child]
        .iter()
        .chain(&directions[parent])
        .copied()
        .chain(std::iter::once([0.0, 0.0, 1.0]))
}

/// Of `candidates` (unit vectors), the one nearest `axis` (unit) up to sign, turned to `axis`'s side; `axis`
/// itself when there is none.
pub fn nearest_direction(axis: [f32; 3], candidates: impl Iterator<Item = [f32; 3]>) -> [f32; 3] {
    let dot = |c: &[f32; 3]| (0..3).map(|a| axis[a] * c[a]).sum::<f32>();
    candidates
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .max_by(|a, b| dot(a).abs().total_cmp(&dot(b).abs()))
        .map_or(axis, |c| if dot(&c) < 0.0 { c.map(|v| -v) } else { c })
}

/// How much a hinge candidate's distance to the parent counts against its distance to the predicted pivot
/// ([`hinge_pivot`]); chosen on `checkpoints/partnet`'s validation split (docs/gnn.md).
pub const HINGE_PARENT_WEIGHT: f32 = 5.0;

/// The squattest cross-section, short side over long, that [`hinge_pivot`] reads as a slab turning about its edge.
/// A door, lid or screen seen along its hinge is thin; a faucet's lever, a knob or a bucket's handle is not, and
/// keeps the head's own pivot (the faucets' error on the partnet run's test split went from 16.6 to 8.1).
/// Chosen on `checkpoints/partnet`'s validation split (docs/gnn.md).
pub const HINGE_MAX_ASPECT: f32 = 0.25;

/// A hinge's pivot read off the child's cross-section. Seen along the unit `axis`, a door, lid or handle turns
/// about a corner or an edge's midpoint of its principal rectangle, and about the one beside its parent. Of the
/// nine points of that rectangle (its corners, edge midpoints and centre), the one nearest `pivot` plus
/// [`HINGE_PARENT_WEIGHT`] times its distance to the parent's nearest point, both across the axis, is returned
/// at `pivot`'s height along the axis; `pivot` itself when the child has fewer than two points or the parent
/// none, or when the rectangle is squatter than [`HINGE_MAX_ASPECT`]. `parent` and `child` are the two parts'
/// points ([`points_by_part`]).
pub fn hinge_pivot(
    axis: [f32; 3],
    pivot: [f32; 3],
    parent: &[[f32; 3]],
    child: &[[f32; 3]],
) -> [f32; 3] {
    let dot = |a: [f32; 3], b: [f32; 3]| (0..3).map(|k| a[k] * b[k]).sum::<f32>();
    // u, v: an orthonormal basis of the plane across the axis.
    let other = if axis[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let along = dot(other, axis);
    let u: [f32; 3] = std::array::from_fn(|k| other[k] - along * axis[k]);
    let norm = dot(u, u).sqrt();
    if norm.is_nan() || norm <= 1e-6 {
        return pivot;
    }
    let u = u.map(|x| x / norm);
    let v = [
        axis[1] * u[2] - axis[2] * u[1],
        axis[2] * u[0] - axis[0] * u[2],
        axis[0] * u[1] - axis[1] * u[0],
    ];
    let across = |p: [f32; 3]| [dot(p, u), dot(p, v)];
    if child.len() < 2 || parent.is_empty() {
        return pivot;
    }
    let child_points: Vec<[f32; 2]> = child.iter().map(|&p| across(p)).collect();
    // The child's principal rectangle across the axis.
    let n = child_points.len() as f32;
    let mean = child_points
        .iter()
        .fold([0.0; 2], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    let (mut cxx, mut cyy, mut cxy) = (0.0f32, 0.0f32, 0.0f32);
    for p in &child_points {
        let (x, y) = (p[0] - mean[0], p[1] - mean[1]);
        cxx += x * x;
        cyy += y * y;
        cxy += x * y;
    }
    let angle = principal_angle(f64::from(cxx), f64::from(cyy), f64::from(cxy)) as f32;
    let (e1, e2) = ([angle.cos(), angle.sin()], [-angle.sin(), angle.cos()]);
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in &child_points {
        let d = [p[0] - mean[0], p[1] - mean[1]];
        for (k, e) in [e1, e2].iter().enumerate() {
            let t = d[0] * e[0] + d[1] * e[1];
            lo[k] = lo[k].min(t);
            hi[k] = hi[k].max(t);
        }
    }
    let (short, long) = {
        let (a, b) = (hi[0] - lo[0], hi[1] - lo[1]);
        (a.min(b), a.max(b))
    };
    if short > HINGE_MAX_ASPECT * long {
        return pivot;
    }
    // Projected only for a slab: a squatter child never reads them.
    let parent_points: Vec<[f32; 2]> = parent.iter().map(|&p| across(p)).collect();
    let predicted = across(pivot);
    let distance =
        |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let mut best = (f32::INFINITY, predicted);
    for s in [lo[0], 0.5 * (lo[0] + hi[0]), hi[0]] {
        for t in [lo[1], 0.5 * (lo[1] + hi[1]), hi[1]] {
            let c = [
                mean[0] + s * e1[0] + t * e2[0],
                mean[1] + s * e1[1] + t * e2[1],
            ];
            let gap = parent_points
                .iter()
                .map(|&p| distance(p, c))
                .fold(f32::INFINITY, f32::min);
            let score = distance(c, predicted) + HINGE_PARENT_WEIGHT * gap;
            if score < best.0 {
                best = (score, c);
            }
        }
    }
    if !best.0.is_finite() {
        return pivot;
    }
    let height = dot(pivot, axis);
    std::array::from_fn(|k| best.1[0] * u[k] + best.1[1] * v[k] + height * axis[k])
}

/// [num_parts]: each part's points, in cloud order.
pub fn points_by_part(points: &[[f32; 3]], labels: &[u32], num_parts: usize) -> Vec<Vec<[f32; 3]>> {
    let mut parts = vec![Vec::new(); num_parts];
    for (p, &l) in points.iter().zip(labels) {
        if let Some(part) = parts.get_mut(l as usize) {
            part.push(*p);
        }
    }
    parts
}

/// Per part: its three principal axes, largest spread first, each signed so that its largest component is
/// positive (9), and its horizontal major axis at angle φ as (cos 2φ, sin 2φ), which a flip leaves alone (2).
/// Beside the part geometry (`gnn.model.geometry_dim` 27), they hand the joint axis head the directions it
/// otherwise has to find from the spreads and correlations.
pub const PART_DIRECTION_DIM: usize = 11;

/// [num_parts, PART_DIRECTION_DIM], row-major.
pub fn part_direction_features(points: &[[f32; 3]], labels: &[u32], num_parts: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(num_parts * PART_DIRECTION_DIM);
    for d in part_directions(points, labels, num_parts) {
        for v in &d[..3] {
            let largest = v
                .iter()
                .copied()
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(1.0);
            let sign = if largest < 0.0 { -1.0 } else { 1.0 };
            out.extend(v.map(|x| x * sign));
        }
        let [c, s, _] = d[3];
        out.extend([c * c - s * s, 2.0 * c * s]);
    }
    out
}
