//! Test-time turns: readings of one cloud at several headings, averaged in the cloud's own frame.

mod common;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, sample_state};
use artigraph::eval::metrics::{JointAxis, ObjectPrediction};
use artigraph::eval::turns::{
    at_principal_headings, average_turned, turn_angles, turn_vector, turned_sample,
};
use artigraph::graph::{GraphDataset, GraphSample, pose_rng};

fn prediction(axis: [f32; 3], pivot: [f32; 3], conf: f32) -> ObjectPrediction {
    ObjectPrediction {
        lang: vec![0.5, -1.0, 2.0],
        conf_logit: vec![conf, -conf],
        type_logits: vec![[1.0, -1.0], [0.0, 3.0]],
        states: vec![[0.2, 0.4], [0.6, 0.8]],
        joint_axis: vec![
            JointAxis {
                axis,
                pivot,
                span: 1.5,
            },
            JointAxis {
                axis: [0.0, 0.0, 1.0],
                pivot: [0.1, 0.2, 0.3],
                span: 0.5,
            },
        ],
    }
}

/// The reading a turned cloud would give if the network were equivariant: directions and points turned with it.
fn turned(p: &ObjectPrediction, angle: f64) -> ObjectPrediction {
    let mut q = p.clone();
    for head in &mut q.joint_axis {
        head.axis = turn_vector(head.axis, angle);
        head.pivot = turn_vector(head.pivot, angle);
    }
    q
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
}

#[test]
fn turn_angles_divide_a_whole_turn_evenly_from_zero() {
    assert_eq!(turn_angles(1), [0.0]);
    assert_eq!(turn_angles(0), [0.0]);
    let four = turn_angles(4);
    assert_eq!(four.len(), 4);
    for (k, a) in four.iter().enumerate() {
        assert!((a - k as f64 * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}

#[test]
fn equivariant_readings_average_to_the_one_reading() {
    let axis = [0.6, 0.0, 0.8];
    let one = prediction(axis, [0.3, -0.2, 0.1], 2.0);
    let readings: Vec<_> = turn_angles(5)
        .into_iter()
        .map(|a| (a, turned(&one, a)))
        .collect();
    let mean = average_turned(&readings);
    assert!(close(&mean.lang, &one.lang));
    assert!(close(&mean.conf_logit, &one.conf_logit));
    assert!(close(mean.states.as_flattened(), one.states.as_flattened()));
    for (m, o) in mean.joint_axis.iter().zip(&one.joint_axis) {
        assert!(close(&m.axis, &o.axis), "{m:?} against {o:?}");
        assert!(close(&m.pivot, &o.pivot), "{m:?} against {o:?}");
        assert!((m.span - o.span).abs() < 1e-6);
    }
    // One reading is that reading.
    assert_eq!(average_turned(&[(0.0, one.clone())]), one);
}

#[test]
fn an_axis_read_backwards_counts_as_the_same_axis() {
    let a = prediction([1.0, 0.0, 0.0], [0.0; 3], 1.0);
    let mut b = a.clone();
    b.joint_axis[0].axis = [-0.8, 0.6, 0.0];
    let mean = average_turned(&[(0.0, a), (0.0, b)]);
    // (1, 0, 0) and (−0.8, 0.6, 0) are lines 37° apart: their mean is the line between them, not near zero.
    let got = mean.joint_axis[0].axis;
    let expected = [0.9f32, -0.3, 0.0].map(|v| v / 0.9f32.hypot(0.3));
    let cos: f32 = (0..3).map(|i| got[i] * expected[i]).sum();
    assert!(cos.abs() > 0.99999, "{got:?}");
    // Three readings one way and one the other point the mean the way of the three.
    let c = prediction([0.0, 1.0, 0.0], [0.0; 3], 1.0);
    let mut d = c.clone();
    d.joint_axis[0].axis = [0.0, -1.0, 0.0];
    let readings = [(0.0, c.clone()), (0.0, c.clone()), (0.0, d), (0.0, c)];
    let got = average_turned(&readings).joint_axis[0].axis;
    assert!(close(&got, &[0.0, 1.0, 0.0]), "{got:?}");
    assert!(close(&mean.conf_logit, &[1.0, -1.0]));
}

/// A captured cabinet with its joints' axes and pivots.
fn cabinet_sample(dir: &std::path::Path) -> GraphSample {
    let model = common::synthetic_model(dir, Category::StorageFurniture, 0, 3);
    let mut rng = pose_rng(0, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    let cloud = model
        .capture(&q, &CaptureConfig::new().with_num_points(128), &mut rng)
        .unwrap();
    GraphSample::new(&model, cloud, &q, &common::name_table()).unwrap()
}

#[test]
fn a_turned_sample_turns_its_cloud_axes_and_pivots_and_keeps_its_targets() {
    let dir = tempfile::tempdir().unwrap();
    let sample = cabinet_sample(dir.path());
    assert!(sample.edges.iter().any(|e| e.axis.is_some()));
    let angle = 0.7;
    let t = turned_sample(&sample, angle);
    assert_eq!(t.labels, sample.labels);
    assert_eq!(t.node_names, sample.node_names);
    for (p, q) in sample.points.iter().zip(&t.points) {
        assert!(close(&turn_vector(*p, angle), q));
    }
    for (e, f) in sample.edges.iter().zip(&t.edges) {
        assert_eq!(
            (e.connected, e.joint_type, e.state),
            (f.connected, f.joint_type, f.state)
        );
        if let (Some(a), Some(b)) = (e.axis, f.axis) {
            assert!(close(&turn_vector(a, angle), &b));
        }
        if let (Some(a), Some(b)) = (e.pivot, f.pivot) {
            assert!(close(&turn_vector(a, angle), &b));
        }
    }
}

/// A run trained at random headings reads its held-out clouds at their principal headings, as `Decomposer` reads a
/// scan: the same cloud at any heading is then read as the same points, axes and pivots.
#[test]
fn a_cloud_at_any_heading_is_read_at_the_same_principal_heading() {
    let dir = tempfile::tempdir().unwrap();
    let sample = cabinet_sample(dir.path());
    let read = |angle: f64| {
        at_principal_headings(&GraphDataset {
            samples: vec![turned_sample(&sample, angle)],
        })
        .samples
        .remove(0)
    };
    let at_own = read(0.0);
    // The cabinet's own heading is not its principal one, so the reading turns it.
    assert!(!close(
        at_own.points.as_flattened(),
        sample.points.as_flattened()
    ));
    for angle in [0.4, 1.9, -2.6] {
        let other = read(angle);
        let near = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-4);
        assert!(
            near(other.points.as_flattened(), at_own.points.as_flattened()),
            "{angle}"
        );
        for (e, f) in at_own.edges.iter().zip(&other.edges) {
            assert_eq!(e.axis.is_some(), f.axis.is_some());
            if let (Some(a), Some(b)) = (e.axis, f.axis) {
                assert!(near(&a, &b), "{angle}: {a:?} against {b:?}");
            }
            if let (Some(a), Some(b)) = (e.pivot, f.pivot) {
                assert!(near(&a, &b), "{angle}: {a:?} against {b:?}");
            }
        }
    }
}
