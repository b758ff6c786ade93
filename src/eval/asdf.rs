//! A-SDF's joint-state error on test poses, measured as ours is: each pose's codes fitted to its SDF samples by
//! [`fit_codes`], the articulation clamped to the limits, and the error |θ' − θ'_true| times the joint's range,
//! in degrees for revolute joints and cm for prismatic ones (object units are metres).

use std::time::Instant;

use burn::prelude::*;

use crate::asset::JointKind;
use crate::cloud::{SurfaceModel, sample_state};
use crate::error::Error;
use crate::graph::pose_rng;
use crate::model::asdf::{Asdf, FitConfig, fit_codes};
use crate::sdf::{PosedMesh, SdfSamplesConfig};

use crate::train::asdf::articulation_code;

/// Mean errors over every movable joint of every test pose, and the fitting time.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AsdfReport {
    pub poses: usize,
    /// `None` where the group has no joint of that kind.
    pub rev_err_deg: Option<f64>,
    pub pris_err_cm: Option<f64>,
    /// Wall time of one pose's test-time optimisation, sampling excluded.
    pub seconds_per_pose: f64,
}

#[derive(Config, Debug)]
pub struct AsdfEvalConfig {
    /// Poses per test object, drawn as training poses are, from `seed` and `pose_offset` on.
    #[config(default = 10)]
    pub poses: usize,
    #[config(default = 0)]
    pub pose_offset: usize,
    /// The test poses' SDF samples, which the codes are fitted to.
    #[config(default = "SdfSamplesConfig::new()")]
    pub samples: SdfSamplesConfig,
    #[config(default = "FitConfig::new()")]
    pub fit: FitConfig,
    #[config(default = 0)]
    pub seed: u64,
}

/// Fits every pose of every test object and reports A-SDF's errors. A test object whose joints do not match the
/// model's is an error naming it.
pub fn evaluate_asdf(
    model: &Asdf,
    test: &[SurfaceModel],
    config: &AsdfEvalConfig,
    device: &Device,
) -> crate::Result<AsdfReport> {
    let (poses, fit) = (config.poses, &config.fit);
    let joints = model.decoder.num_joints();
    let limits = vec![(0.0, 1.0); joints];
    let (mut rev, mut pris) = ((0.0, 0usize), (0.0, 0usize));
    let mut fit_seconds = 0.0;
    let total = (test.len() * poses) as u64;
    let progress = crate::progress::bar(
        total * (fit.iterations * fit.phases) as u64,
        "A-SDF fitting",
    );
    for object in test {
        let invalid = |problem: String| Error::Invalid {
            path: object.object.source().to_path_buf(),
            problem,
        };
        let movable: Vec<_> = object
            .object
            .joints()
            .iter()
            .filter(|j| j.kind.is_movable())
            .collect();
        for pose in config.pose_offset..config.pose_offset + poses {
            let mut rng = pose_rng(config.seed, object.object.id(), pose);
            let q = sample_state(&object.object, &mut rng);
            let truth = articulation_code(object, &q).ok_or_else(|| {
                invalid("a movable joint has no finite range, which A-SDF cannot fit".into())
            })?;
            if truth.len() != joints {
                return Err(invalid(format!(
                    "{} movable joints against the model's {joints}",
                    truth.len()
                )));
            }
            let s = PosedMesh::new(object, &q).samples(&config.samples, &mut rng)?;
            let start = Instant::now();
            let (_, fitted) = fit_codes(
                &model.decoder,
                &s.points,
                &s.sdf,
                &limits,
                fit,
                device,
                || progress.inc(1),
            )
            .map_err(invalid)?;
            fit_seconds += start.elapsed().as_secs_f64();
            for ((joint, &t), f) in movable.iter().zip(&truth).zip(&fitted) {
                let Some(range) = joint.finite_range() else {
                    continue;
                };
                let err = (f - t as f64).abs() * range.span();
                match joint.kind {
                    JointKind::Prismatic => {
                        pris.0 += err * 100.0;
                        pris.1 += 1;
                    }
                    _ => {
                        rev.0 += err.to_degrees();
                        rev.1 += 1;
                    }
                }
            }
        }
    }
    progress.finish_and_clear();
    let mean = |(sum, n): (f64, usize)| (n > 0).then(|| sum / n as f64);
    Ok(AsdfReport {
        poses: test.len() * poses,
        rev_err_deg: mean(rev),
        pris_err_cm: mean(pris),
        seconds_per_pose: fit_seconds / (test.len() * poses).max(1) as f64,
    })
}
