//! `with-predicted-arti`'s perception: the door object the decomposer sees moves as the simulated door does, the
//! estimator's readings stay within the joints' ranges, and only a with-arti policy is given them.

mod common;

use artigraph::Decomposer;
use artigraph::cloud::{CaptureConfig, SurfaceModel, forward_kinematics};
use artigraph::device::DeviceChoice;
use artigraph::rl::door_cloud::{
    ArtiEstimator, DoorGeometry, PerceptionConfig, PerceptionStats, door_object,
};
use artigraph::rl::door_env::{DoorConfig, DoorEnv, Setting};
use artigraph::rl::run::{Reader, RlConfig, evaluate_with};
use artigraph::train::run::RunConfig;

#[test]
fn the_door_object_moves_as_the_simulated_door() {
    let config = DoorConfig::default();
    let mut env = DoorEnv::new(config.clone(), Setting::WithArti, 3);
    // Pull the door and turn the handle, as the latch test does, so both joints are well away from zero.
    env.push(false, 5.0);
    env.push(true, 0.5);
    env.simulate(150);
    let (handle, hinge) = (env.handle_angle(), env.hinge_angle());
    assert!(
        handle > 0.3 && hinge > 0.05,
        "handle {handle}, hinge {hinge}"
    );

    let dir = tempfile::tempdir().unwrap();
    let object = door_object("door", &DoorGeometry::environment(), &config);
    object.write(dir.path()).unwrap();
    let model = SurfaceModel::load(&dir.path().join("door")).unwrap();
    let o = &model.object;
    let joint_to = |link: &str| o.parent_joint(o.link_index(link).unwrap()).unwrap();
    let mut q = vec![0.0; o.joints().len()];
    q[joint_to("link_1")] = hinge;
    q[joint_to("link_2")] = handle;
    let poses = forward_kinematics(o, &q);
    let [frame, panel, lever] = env.door_poses();
    for (body, link) in [(panel, "link_1"), (lever, "link_2")] {
        let simulated = frame.inverse() * body;
        let modelled = poses[o.link_index(link).unwrap()];
        let offset = (simulated.translation.vector - modelled.translation.vector).norm();
        let turn = simulated.rotation.angle_to(&modelled.rotation);
        assert!(
            offset < 2e-3 && turn < 2e-3,
            "{link}: {offset} m, {turn} rad"
        );
    }
}

/// A decomposer of tiny shapes with initial weights: its readings mean nothing, their plumbing is real.
fn untrained_decomposer() -> Decomposer {
    let mut c = RunConfig::new();
    c.tokenizer_data.capture = CaptureConfig::new().with_num_points(128).with_oversample(2);
    c.tokenizer.model = common::tiny_tokenizer();
    c.gnn.model = common::tiny_mpnn();
    Decomposer::with_initial_weights(c, common::name_table(), &DeviceChoice::Flex.device())
}

#[test]
fn readings_stay_within_the_joint_ranges() {
    let config = DoorConfig::default();
    let run = std::path::Path::new("<untrained>");
    for resample in [false, true] {
        let perception = PerceptionConfig {
            read_every: 1,
            resample,
        };
        let estimator =
            ArtiEstimator::new(&config, untrained_decomposer(), run, 0, &perception).unwrap();
        check_readings(&config, estimator);
    }
}

fn check_readings(config: &DoorConfig, mut estimator: ArtiEstimator) {
    let mut stats = PerceptionStats::default();
    for (handle, hinge) in [(0.0, 0.0), (0.7, 0.01), (1.2, 0.9)] {
        let e = estimator.estimate(handle, hinge).unwrap();
        assert!((0.0..=config.handle_limit).contains(&e.handle), "{e:?}");
        assert!((0.0..=config.hinge_limit).contains(&e.hinge), "{e:?}");
        assert!(e.seconds > 0.0);
        stats.add(&e, handle, hinge);
    }
    assert_eq!(stats.readings, 3);
    assert!(stats.hinge_error_deg.is_finite() && stats.handle_error_deg.is_finite());
    assert!((0.0..=1.0).contains(&stats.tree_accuracy));
}

#[test]
fn only_a_with_arti_policy_is_given_predicted_states() {
    let dir = tempfile::tempdir().unwrap();
    let config = RlConfig::new().with_setting(Setting::WithoutArti);
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_string(&config).unwrap(),
    )
    .unwrap();
    let perception = PerceptionConfig::default();
    let estimator = ArtiEstimator::new(
        &config.env,
        untrained_decomposer(),
        std::path::Path::new("<untrained>"),
        0,
        &perception,
    )
    .unwrap();
    let device = DeviceChoice::Flex.device();
    let reader = Reader::new(estimator, &perception);
    let err = evaluate_with(dir.path(), 1, &device, true, Some(reader))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("config.json") && err.contains("with-arti"),
        "{err}"
    );
}

/// Posing one capture's points gives back that capture at its own state, and moves each part's points rigidly
/// with its link at another: what a reading sees is the door at the asked state.
#[test]
fn a_posed_capture_moves_its_parts_rigidly() {
    use artigraph::cloud::RigidCapture;
    use rand::SeedableRng;
    let dir = tempfile::tempdir().unwrap();
    let config = DoorConfig::default();
    let object = door_object("door", &DoorGeometry::environment(), &config);
    object.write(dir.path()).unwrap();
    let model = SurfaceModel::load(&dir.path().join("door")).unwrap();
    let capture = CaptureConfig::new().with_num_points(256);
    let closed = vec![0.0; model.object.joints().len()];
    let direct = model
        .capture(&closed, &capture, &mut rand::rngs::StdRng::seed_from_u64(4))
        .unwrap();
    let rigid = RigidCapture::new(
        &model,
        &closed,
        &capture,
        &mut rand::rngs::StdRng::seed_from_u64(4),
    )
    .unwrap();
    let again = rigid.pose(&model.object, &closed).unwrap();
    assert_eq!(again.labels, direct.labels);
    for (a, b) in again.points.iter().zip(&direct.points) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-5), "{a:?} {b:?}");
    }
    // Opened, the frame's points stay where they were in object units and the panel's keep their distances.
    let mut open = closed.clone();
    let hinge = model
        .object
        .parent_joint(model.object.link_index("link_1").unwrap())
        .unwrap();
    open[hinge] = 0.8;
    let moved = rigid.pose(&model.object, &open).unwrap();
    assert!(moved.scale.is_finite() && moved.scale > 0.0);
    let world = |c: &artigraph::cloud::LabeledCloud, i: usize| {
        let p = c.points[i];
        [0, 1, 2].map(|k| p[k] as f64 * c.scale + c.centre[k])
    };
    let label_of = |link: &str| {
        let part = model.parts.part_of_link[model.object.link_index(link).unwrap()].unwrap();
        direct.label_part.iter().position(|&p| p == part).unwrap() as u32
    };
    let (frame, panel) = (label_of("link_0"), label_of("link_1"));
    let of = |label: u32| -> Vec<usize> {
        (0..direct.labels.len())
            .filter(|&i| direct.labels[i] == label)
            .collect()
    };
    let dist = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
    for i in of(frame) {
        assert!(dist(world(&moved, i), world(&direct, i)) < 1e-5);
    }
    let panel_points = of(panel);
    let (i, j) = (panel_points[0], *panel_points.last().unwrap());
    let before = dist(world(&direct, i), world(&direct, j));
    let after = dist(world(&moved, i), world(&moved, j));
    assert!((before - after).abs() < 1e-5, "{before} then {after}");
    assert!(
        dist(world(&moved, i), world(&direct, i)) + dist(world(&moved, j), world(&direct, j))
            > 1e-2
    );
}
