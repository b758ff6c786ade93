//! The real PartNet-Mobility objects in `../shared`: every one loads, and frames map onto parts as documented.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use artigraph::asset::{DatasetSummary, JointKind, load_object, object_dirs};
use artigraph::cloud::{CaptureConfig, SurfaceModel, sample_state};
use artigraph::graph::{GraphSample, pose_rng};

/// What the folder's `INDEX.md` says it holds: one row per object, with its category and its joints by kind.
struct Index {
    objects: usize,
    categories: BTreeSet<String>,
    fixed_joints: usize,
}

fn index(root: &Path) -> Index {
    let text = std::fs::read_to_string(root.join("INDEX.md")).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(2)
        .map(|l| l.split('|').map(str::trim).collect())
        .filter(|cells: &Vec<&str>| cells.len() > 3 && !cells[1].is_empty())
        .collect();
    let fixed_joints = rows
        .iter()
        .map(|cells| {
            cells[3]
                .split(',')
                .filter_map(|kind| kind.trim().strip_prefix("fixed "))
                .map(|n| n.parse::<usize>().unwrap())
                .sum::<usize>()
        })
        .sum();
    Index {
        objects: rows.len(),
        categories: rows.iter().map(|cells| cells[2].to_string()).collect(),
        fixed_joints,
    }
}

#[test]
fn every_real_object_loads_with_meshes_and_captures() {
    let Some(root) = common::partnet_root() else {
        return;
    };
    let table = common::name_table();
    let dirs = object_dirs(&root).unwrap();
    assert_eq!(
        dirs.len(),
        index(&root).objects,
        "one folder per row of INDEX.md"
    );
    let capture = CaptureConfig::new().with_num_points(256);
    for dir in &dirs {
        let model = SurfaceModel::load(dir).unwrap_or_else(|e| panic!("{e}"));
        assert!(!model.parts.parts.is_empty());
        let mut rng = pose_rng(0, model.object.id(), 0);
        let q = sample_state(&model.object, &mut rng);
        if model.parts.parts.len() <= capture.num_points {
            let cloud = model.capture(&q, &capture, &mut rng).unwrap();
            let sample =
                GraphSample::new(&model, cloud, &q, &table).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(sample.num_nodes, model.parts.parts.len());
        }
    }
}

#[test]
fn summary_reports_what_the_index_lists_and_no_failure() {
    let Some(root) = common::partnet_root() else {
        return;
    };
    let index = index(&root);
    let summary = DatasetSummary::of_folder(&root).unwrap();
    assert_eq!(summary.objects, index.objects);
    assert!(summary.failed.is_empty(), "{:?}", summary.failed);
    assert_eq!(summary.categories.len(), index.categories.len());
    assert_eq!(summary.joints.fixed, index.fixed_joints);
}

#[test]
fn base_is_a_frame_and_the_body_is_the_root_part() {
    let Some(root) = common::partnet_root() else {
        return;
    };
    // StorageFurniture 45940: base -fixed-> link_3 (body) -> two doors and a drawer.
    let model = SurfaceModel::load(&root.join("45940")).unwrap();
    let object = &model.object;
    assert_eq!(object.category(), "StorageFurniture");
    let base = object.link_index("base").unwrap();
    assert_eq!(object.root(), base);
    assert_eq!(model.parts.part_of_link[base], None, "base owns no points");
    assert_eq!(model.parts.parts.len(), 4);
    assert_eq!(model.parts.edges.len(), 3);
    let body = model.parts.part_of_link[object.link_index("link_3").unwrap()].unwrap();
    assert!(model.parts.edges.iter().all(|e| e.parent == body));
    assert_eq!(model.parts.count_edges(object, JointKind::Revolute), 2);
    assert_eq!(model.parts.count_edges(object, JointKind::Prismatic), 1);
}

#[test]
fn screw_helper_folds_into_its_part_and_keeps_the_finite_joint() {
    let Some(root) = common::partnet_root() else {
        return;
    };
    // Bottle 3763: link_1 (body) -prismatic joint_2-> link_0_helper -continuous joint_0-> link_0 (cap).
    let object = load_object(&root.join("3763")).unwrap();
    let model = SurfaceModel::load(&root.join("3763")).unwrap();
    let helper = object.link_index("link_0_helper").unwrap();
    assert_eq!(
        model.parts.part_of_link[helper], None,
        "the helper is a frame"
    );
    assert_eq!(model.parts.parts.len(), 2);
    assert_eq!(model.parts.edges.len(), 1);
    let edge = &model.parts.edges[0];
    let cap = model.parts.part_of_link[object.link_index("link_0").unwrap()].unwrap();
    let body = model.parts.part_of_link[object.link_index("link_1").unwrap()].unwrap();
    assert_eq!((edge.parent, edge.child), (body, cap));
    let names: Vec<&str> = edge
        .chain
        .iter()
        .map(|&j| object.joints()[j].name.as_str())
        .collect();
    assert_eq!(names, ["joint_2", "joint_0"]);
    let joint = &object.joints()[edge.joint.unwrap()];
    assert_eq!(
        (joint.name.as_str(), joint.kind),
        ("joint_2", JointKind::Prismatic)
    );
}
