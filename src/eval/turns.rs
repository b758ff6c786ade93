//! Test-time turns: one cloud read at several headings about z, the answers averaged in the cloud's own frame.
//! The tokenizer and the part geometry are not invariant to heading, so each turn is another view of the object.

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Vector3};

use super::metrics::{JointAxis, ObjectPrediction};
use crate::cloud::{CaptureConfig, principal_heading, turn_about_z};
use crate::graph::{GraphDataset, GraphSample};

/// The headings of `turns` readings, a whole turn apart divided evenly: 0, 2π/turns, ….
pub fn turn_angles(turns: usize) -> Vec<f64> {
    (0..turns.max(1))
        .map(|k| TAU * k as f64 / turns.max(1) as f64)
        .collect()
}

pub use crate::cloud::turn_vector;

/// `sample` with its cloud, axes and pivots turned by `angle` about z (the normalised cloud's centre, the origin).
pub fn turned_sample(sample: &GraphSample, angle: f64) -> GraphSample {
    let mut turned = sample.clone();
    turned.points = turn_about_z(&sample.points, angle);
    for edge in &mut turned.edges {
        edge.axis = edge.axis.map(|a| turn_vector(a, angle));
        edge.pivot = edge.pivot.map(|p| turn_vector(p, angle));
    }
    turned
}

/// Every sample of `data` turned to its own principal heading ([`principal_heading`]), as [`crate::Decomposer`]
/// turns a scan for a run trained at random headings: the clouds as such a run reads them, so that its figures
/// are the ones a scan at any heading gets.
pub fn at_principal_headings(data: &GraphDataset) -> GraphDataset {
    GraphDataset {
        samples: data
            .samples
            .iter()
            .map(|s| turned_sample(s, -principal_heading(&s.points)))
            .collect(),
    }
}

/// `data` as a run trained on clouds captured with `capture` reads a scan: at each cloud's principal heading for a
/// run trained at random headings ([`at_principal_headings`]), else as it stands.
pub fn read_as_trained(capture: &CaptureConfig, data: GraphDataset) -> GraphDataset {
    if capture.reads_at_principal_heading() {
        at_principal_headings(&data)
    } else {
        data
    }
}

/// Every sample of `data` turned by `angle`.
pub fn turned_dataset(data: &GraphDataset, angle: f64) -> GraphDataset {
    GraphDataset {
        samples: data
            .samples
            .iter()
            .map(|s| turned_sample(s, angle))
            .collect(),
    }
}

/// One answer from `readings`, each taken of the same cloud turned by its angle: name embeddings, logits, states
/// and spans are averaged as they stand; axes and pivots are turned back first. An axis and its negative are the
/// same joint, so the axes' mean is the principal direction of their scatter Σ a·aᵀ, pointing the way most of
/// them point: the same answer in any order of the readings.
///
/// # Panics
/// When `readings` is empty or its answers differ in size; both are the caller's own construction.
pub fn average_turned(readings: &[(f64, ObjectPrediction)]) -> ObjectPrediction {
    let (_, first) = &readings[0];
    if readings.len() == 1 {
        return first.clone();
    }
    let n = readings.len() as f32;
    let mut mean = ObjectPrediction {
        lang: vec![0.0; first.lang.len()],
        conf_logit: vec![0.0; first.conf_logit.len()],
        type_logits: vec![[0.0; 2]; first.type_logits.len()],
        states: vec![[0.0; 2]; first.states.len()],
        joint_axis: Vec::new(),
    };
    let pairs = first.joint_axis.len();
    let mut axes = vec![Vec::with_capacity(readings.len()); pairs];
    let mut pivots = vec![[0.0f32; 3]; pairs];
    let mut spans = vec![0.0f32; pairs];
    for (angle, p) in readings {
        add(&mut mean.lang, &p.lang, n);
        add(&mut mean.conf_logit, &p.conf_logit, n);
        add(
            mean.type_logits.as_flattened_mut(),
            p.type_logits.as_flattened(),
            n,
        );
        add(mean.states.as_flattened_mut(), p.states.as_flattened(), n);
        for (e, head) in p.joint_axis.iter().enumerate() {
            axes[e].push(turn_vector(head.axis, -angle));
            add(&mut pivots[e], &turn_vector(head.pivot, -angle), n);
            spans[e] += head.span / n;
        }
    }
    mean.joint_axis = (0..pairs)
        .map(|e| JointAxis {
            axis: axial_mean(&axes[e]),
            pivot: pivots[e],
            span: spans[e],
        })
        .collect();
    mean
}

/// The principal direction of unit vectors' scatter, signed to agree with their sum; z when they cancel out.
fn axial_mean(axes: &[[f32; 3]]) -> [f32; 3] {
    let mut scatter = Matrix3::<f64>::zeros();
    let mut sum = Vector3::<f64>::zeros();
    for a in axes {
        let v = Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        scatter += v * v.transpose();
        sum += v;
    }
    let eigen = scatter.symmetric_eigen();
    let top = eigen.eigenvalues.imax();
    let mut v: Vector3<f64> = eigen.eigenvectors.column(top).into_owned();
    if !(v.norm() > 0.0 && v.iter().all(|c| c.is_finite())) {
        return [0.0, 0.0, 1.0];
    }
    if v.dot(&sum) < 0.0 {
        v = -v;
    }
    let v = v.normalize();
    [v.x as f32, v.y as f32, v.z as f32]
}

/// `sum += part / n`, element-wise.
fn add(sum: &mut [f32], part: &[f32], n: f32) {
    for (s, &p) in sum.iter_mut().zip(part) {
        *s += p / n;
    }
}
