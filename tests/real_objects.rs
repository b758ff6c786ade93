//! What real PartNet-Mobility objects bring, each on a real object of `../shared`: many parts, continuous joints,
//! parts of very few faces, free bodies, normalised units and names shared by several parts. Each test skips,
//! saying why, when `../shared` is absent.

mod common;

use std::collections::BTreeMap;

use artigraph::cloud::{CaptureConfig, SurfaceModel, sample_state};
use artigraph::graph::{GraphSample, JointType, pose_rng};

/// `id`'s model and one capture of it at its pose 0, as a graph sample.
fn sample(id: &str, capture: &CaptureConfig) -> Option<(SurfaceModel, GraphSample)> {
    let root = common::partnet_root()?;
    let model = SurfaceModel::load(&root.join(id)).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = pose_rng(0, id, 0);
    let q = sample_state(&model.object, &mut rng);
    let cloud = model.capture(&q, capture, &mut rng).unwrap();
    let sample = GraphSample::new(&model, cloud, &q, &common::name_table()).unwrap();
    Some((model, sample))
}

fn points_per_node(sample: &GraphSample) -> Vec<usize> {
    let mut counts = vec![0; sample.num_nodes];
    for &l in &sample.labels {
        counts[l as usize] += 1;
    }
    counts
}

#[test]
fn a_keyboard_of_116_parts_keeps_every_key_and_half_its_cloud_for_the_rest() {
    // Keyboard 7619: a frame and 115 keys on prismatic joints.
    let capture = CaptureConfig::new();
    let Some((model, sample)) = sample("7619", &capture) else {
        return;
    };
    assert_eq!(model.parts.parts.len(), 116);
    let counts = points_per_node(&sample);
    assert!(counts.iter().all(|&c| c >= 4), "{counts:?}");
    // At most half of the 1024 points are the keys' floors; the rest follow the surface, most of which is the
    // frame, so it holds far more than what 8 points a key left it (1024 - 115 · 8 = 104).
    let most = counts.iter().max().unwrap();
    assert!(*most > 200, "{counts:?}");
    assert_eq!(sample.edges.len(), 116 * 115);
}

#[test]
fn a_continuous_joint_gives_connectivity_and_a_type_but_no_state() {
    // Fan 101450: its blades turn on a continuous joint, the only movable one.
    let Some((_, sample)) = sample("101450", &CaptureConfig::new()) else {
        return;
    };
    let joints: Vec<_> = sample.edges.iter().filter(|e| e.connected).collect();
    let continuous: Vec<_> = joints
        .iter()
        .filter(|e| e.joint_type == Some(JointType::Revolute))
        .collect();
    assert!(!continuous.is_empty());
    assert!(
        continuous
            .iter()
            .all(|e| e.state.is_none() && e.range.is_none())
    );
}

#[test]
fn parts_of_four_faces_keep_their_floor_of_points() {
    // Box 100162: its four lid flaps are single quads, 4 triangles each.
    let capture = CaptureConfig::new();
    let Some((_, sample)) = sample("100162", &capture) else {
        return;
    };
    let counts = points_per_node(&sample);
    assert!(
        counts.iter().all(|&c| c >= capture.min_part_points),
        "{counts:?}"
    );
}

#[test]
fn a_free_body_is_the_root_part_and_its_joints_are_read() {
    // KitchenPot 100015: `link_1 free pot_body`, the pot under its lid.
    let Some((model, sample)) = sample("100015", &CaptureConfig::new()) else {
        return;
    };
    let object = &model.object;
    let body = model.parts.part_of_link[object.link_index("link_1").unwrap()].unwrap();
    assert!(
        model.parts.edges.iter().all(|e| e.child != body),
        "the body has no parent part"
    );
    assert_eq!(
        sample.edges.iter().filter(|e| e.connected).count(),
        sample.num_nodes - 1
    );
}

#[test]
fn normalised_mesh_units_give_clouds_of_about_unit_size() {
    // PartNet-Mobility normalises each mesh to about one unit; its prismatic errors are in units × 100.
    let Some((_, sample)) = sample("45940", &CaptureConfig::new()) else {
        return;
    };
    assert!(
        (0.2..5.0).contains(&sample.scale),
        "object units per cloud unit: {}",
        sample.scale
    );
}

#[test]
fn parts_that_share_a_name_share_its_target() {
    // Box 100129: two lids, both `rotation_lid`.
    let Some((_, sample)) = sample("100129", &CaptureConfig::new()) else {
        return;
    };
    let mut by_name: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (name, &row) in sample.node_names.iter().zip(&sample.node_name_index) {
        by_name.entry(name.as_str()).or_default().push(row);
    }
    let lids = &by_name["rotation_lid"];
    assert_eq!(lids.len(), 2);
    assert_eq!(lids[0], lids[1]);
}
