//! Where a joint's axis can lie. A real object's joints turn or slide along a principal direction of the parts
//! they join (a door's hinge along its long edge, a drawer along its depth, a lid along its back edge, a knob
//! along its face's normal) or along the vertical. A regressed axis near one of them is read as that one.

use nalgebra::{Matrix3, SymmetricEigen};

/// Directions per part: its three principal axes, then its two principal axes in the horizontal plane (a flat
/// part's horizontal edges, which its 3-D axes mix with the vertical when it stands at an angle).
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
            let v = |k: usize| {
                let e = eigen.eigenvectors.column(k);
                [e[0] as f32, e[1] as f32, e[2] as f32]
            };
            let angle = 0.5 * (2.0 * c[(0, 1)]).atan2(c[(0, 0)] - c[(1, 1)]);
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
