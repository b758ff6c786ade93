//! How low a tokenizer's group Chamfer-L1 can reasonably go at a given sampling density.
//!
//! The tokenizer reconstructs each group's M points from one token. Even a decoder that knew the surface exactly
//! could only place points somewhere on it, not on the very points the cloud happened to sample, so a second,
//! independent capture of the same surface is the natural yardstick: its groups around the same centres are what a
//! perfect surface model would output. Its Chamfer-L1 to the first capture, beside the centroid baseline's, gives
//! the ratio `cd_l1 / cd_l1_centroid` near which reconstruction stops measuring shape and starts measuring the
//! sampling.

use rand::Rng;

use super::capture::{CaptureConfig, SurfaceModel};
use super::group::{Grouping, GroupingConfig, knn};
use super::kinematics::sample_state;

/// Sums over groups; divide by `groups` for means.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ChamferFloor {
    pub groups: usize,
    /// Chamfer-L1 of each group to its centre alone (the tokenizer report's `cd_l1_centroid`).
    pub centroid: f64,
    /// Chamfer-L1 of each group to the same centre's M nearest points of an independent capture.
    pub resample: f64,
}

impl ChamferFloor {
    pub fn add(&mut self, other: ChamferFloor) {
        self.groups += other.groups;
        self.centroid += other.centroid;
        self.resample += other.resample;
    }

    /// The resample's Chamfer-L1 over the centroid's.
    pub fn ratio(&self) -> f64 {
        self.resample / self.centroid.max(f64::MIN_POSITIVE)
    }
}

/// One random joint state of `model`, captured twice with independent samples; the first capture grouped as the
/// tokenizer groups it, and both compared group by group in the first capture's normalised frame. Both are taken
/// at the object's own heading, whatever `capture.random_yaw` says: a heading is not resampling noise.
pub fn chamfer_floor(
    model: &SurfaceModel,
    capture: &CaptureConfig,
    grouping: &GroupingConfig,
    rng: &mut impl Rng,
) -> crate::Result<ChamferFloor> {
    let capture = &CaptureConfig {
        random_yaw: None,
        principal_heading: None,
        ..capture.clone()
    };
    let q = sample_state(&model.object, rng);
    let a = model.capture(&q, capture, rng)?;
    let b = model.capture(&q, capture, rng)?;
    // b's points in a's frame: back to object units with b's normalisation, forward with a's.
    let b_points: Vec<[f32; 3]> = b
        .points
        .iter()
        .map(|p| {
            std::array::from_fn(|c| {
                ((p[c] as f64 * b.scale + b.centre[c] - a.centre[c]) / a.scale) as f32
            })
        })
        .collect();
    let groups = Grouping::new(&a.points, grouping, 0);
    let m = groups.group_size;
    let b_members = knn(&groups.centres, &b_points, m);
    let mut floor = ChamferFloor::default();
    for (g, centre) in groups.centres.iter().enumerate() {
        let relative = |points: &[[f32; 3]], idx: &[u32]| -> Vec<[f32; 3]> {
            idx.iter()
                .map(|&i| std::array::from_fn(|c| points[i as usize][c] - centre[c]))
                .collect()
        };
        let ga = relative(&a.points, &groups.members[g * m..(g + 1) * m]);
        let gb = relative(&b_points, &b_members[g * m..(g + 1) * m]);
        floor.centroid += chamfer_l1(&ga, &[[0.0; 3]]);
        floor.resample += chamfer_l1(&ga, &gb);
        floor.groups += 1;
    }
    Ok(floor)
}

/// Point-BERT's Chamfer-L1 on the host: the mean of the two directions' mean Euclidean nearest distances.
fn chamfer_l1(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let one_way = |from: &[[f32; 3]], to: &[[f32; 3]]| {
        from.iter()
            .map(|p| {
                to.iter()
                    .map(|q| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f32>())
                    .fold(f32::INFINITY, f32::min)
                    .sqrt() as f64
            })
            .sum::<f64>()
            / from.len().max(1) as f64
    };
    (one_way(a, b) + one_way(b, a)) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_chamfer_l1_is_zero_on_identical_sets_and_the_centroid_form_is_the_mean_radius_halved() {
        let a = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        assert_eq!(chamfer_l1(&a, &a), 0.0);
        // Centre → nearest point: 1; points → centre: (1 + 2) / 2.
        assert!((chamfer_l1(&a, &[[0.0; 3]]) - (1.0 + 1.5) / 2.0).abs() < 1e-9);
    }
}
