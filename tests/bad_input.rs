//! Bad input gets a typed error that names the file and the item at fault, never a panic.

mod common;

use artigraph::Error;
use artigraph::asset::{load_object, supply_limit_attributes};
use artigraph::cloud::{CaptureConfig, SurfaceModel, rest_state};
use artigraph::graph::{GraphSample, NameTable};
use common::{GOOD_JOINT, GOOD_SEMANTICS, two_part_urdf, write_object};

fn load(urdf: &str, semantics: &str) -> Result<SurfaceModel, Error> {
    let dir = tempfile::tempdir().unwrap().keep();
    write_object(&dir, urdf, semantics);
    SurfaceModel::load(&dir)
}

#[test]
fn the_fixture_itself_loads() {
    let model = load(&two_part_urdf(GOOD_JOINT), GOOD_SEMANTICS).unwrap();
    assert_eq!(model.parts.parts.len(), 2);
    assert_eq!(model.object.joints()[0].limits.unwrap().upper, 0.5);
    assert_eq!(
        model.object.category(),
        artigraph::asset::UNKNOWN_CATEGORY,
        "no meta.json"
    );
}

#[test]
fn missing_effort_and_velocity_are_supplied_before_parsing() {
    let fixed = supply_limit_attributes(
        r#"<limit lower="0" upper="1"/><limit lower="0" upper="1" effort="5"></limit>"#,
    );
    assert_eq!(
        fixed,
        r#"<limit lower="0" upper="1" effort="0" velocity="0"/><limit lower="0" upper="1" effort="5" velocity="0"></limit>"#
    );
}

#[test]
fn malformed_xml_names_the_file() {
    let err = load("<robot name=\"x\"><link name=\"a\">", GOOD_SEMANTICS).unwrap_err();
    assert!(matches!(err, Error::Urdf { .. }), "{err}");
    assert!(err.to_string().contains("mobility.urdf"), "{err}");
}

#[test]
fn a_missing_mesh_names_the_link_and_the_mesh() {
    let urdf =
        two_part_urdf(GOOD_JOINT).replacen("textured_objs/cube.obj", "textured_objs/gone.obj", 1);
    let err = load(&urdf, GOOD_SEMANTICS).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("link_0") && text.contains("gone.obj"),
        "{text}"
    );
}

#[test]
fn a_joint_cycle_is_refused() {
    let cycle = r#"<joint name="joint_0" type="fixed"><child link="link_0"/><parent link="link_1"/></joint>
        <joint name="joint_2" type="fixed"><child link="link_1"/><parent link="link_0"/></joint>"#;
    let urdf = two_part_urdf(cycle).replace(
        r#"<joint name="joint_1" type="fixed"><origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/><child link="link_1"/><parent link="base"/></joint>"#,
        "",
    );
    let err = load(&urdf, GOOD_SEMANTICS).unwrap_err();
    // `base` is then the only root, and the cycle link_0 <-> link_1 hangs off nothing.
    assert!(matches!(err, Error::Cycle { .. }), "{err}");
}

#[test]
fn an_unknown_parent_names_the_joint_and_the_link() {
    let err = load(
        &two_part_urdf(&GOOD_JOINT.replace(r#"parent link="link_1""#, r#"parent link="link_9""#)),
        GOOD_SEMANTICS,
    )
    .unwrap_err();
    match err {
        Error::UnknownLink { joint, link, .. } => {
            assert_eq!((joint.as_str(), link.as_str()), ("joint_0", "link_9"))
        }
        other => panic!("{other}"),
    }
}

#[test]
fn lower_above_upper_is_refused() {
    let err = load(
        &two_part_urdf(&GOOD_JOINT.replace(r#"lower="0""#, r#"lower="0.9""#)),
        GOOD_SEMANTICS,
    )
    .unwrap_err();
    assert!(
        matches!(err, Error::InvertedLimits { ref joint, .. } if joint == "joint_0"),
        "{err}"
    );
}

#[test]
fn nan_in_an_origin_is_refused() {
    let err = load(
        &two_part_urdf(&GOOD_JOINT.replace(r#"xyz="0 0 0""#, r#"xyz="0 NaN 0""#)),
        GOOD_SEMANTICS,
    )
    .unwrap_err();
    assert!(
        matches!(err, Error::NonFinite { ref item, .. } if item.contains("joint_0")),
        "{err}"
    );
}

#[test]
fn a_zero_axis_is_refused() {
    let err = load(
        &two_part_urdf(&GOOD_JOINT.replace(r#"xyz="0 0 1""#, r#"xyz="0 0 0""#)),
        GOOD_SEMANTICS,
    )
    .unwrap_err();
    assert!(matches!(err, Error::ZeroAxis { .. }), "{err}");
}

#[test]
fn an_empty_obj_names_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    write_object(dir.path(), &two_part_urdf(GOOD_JOINT), GOOD_SEMANTICS);
    std::fs::write(
        dir.path().join("textured_objs/cube.obj"),
        "# nothing\nmtllib a.mtl\n",
    )
    .unwrap();
    let err = SurfaceModel::load(dir.path()).unwrap_err();
    assert!(
        matches!(err, Error::Mesh { .. }) && err.to_string().contains("cube.obj"),
        "{err}"
    );
}

#[test]
fn a_zero_area_part_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_object(dir.path(), &two_part_urdf(GOOD_JOINT), GOOD_SEMANTICS);
    std::fs::write(
        dir.path().join("textured_objs/flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    )
    .unwrap();
    let urdf =
        two_part_urdf(GOOD_JOINT).replacen("textured_objs/cube.obj", "textured_objs/flat.obj", 1);
    std::fs::write(dir.path().join("mobility.urdf"), urdf).unwrap();
    let err = SurfaceModel::load(dir.path()).unwrap_err();
    assert!(
        err.to_string().contains("zero surface area") && err.to_string().contains("link_0"),
        "{err}"
    );
}

#[test]
fn a_bad_semantics_line_names_the_line() {
    let err = load(
        &two_part_urdf(GOOD_JOINT),
        "link_0 slider\nlink_1 heavy furniture_body\n",
    )
    .unwrap_err();
    assert!(matches!(err, Error::Semantics { line: 1, .. }), "{err}");
    let err = load(&two_part_urdf(GOOD_JOINT), "link_0 wobble drawer\n").unwrap_err();
    assert!(err.to_string().contains("wobble"), "{err}");
}

#[test]
fn names_missing_from_the_table_or_the_object_are_errors() {
    let table = common::name_table();
    let capture = CaptureConfig::new().with_num_points(64);
    let mut rng = artigraph::graph::pose_rng(0, "x", 0);

    let model = load(
        &two_part_urdf(GOOD_JOINT),
        "link_0 slider flux_capacitor\nlink_1 heavy furniture_body\n",
    )
    .unwrap();
    let q = rest_state(&model.object);
    let cloud = model.capture(&q, &capture, &mut rng).unwrap();
    match GraphSample::new(&model, cloud, &q, &table).unwrap_err() {
        Error::MissingName { name, table, .. } => {
            assert_eq!(name, "flux_capacitor");
            assert!(table.ends_with("part_name_embeddings.json"));
        }
        other => panic!("{other}"),
    }

    let model = load(&two_part_urdf(GOOD_JOINT), "link_1 heavy furniture_body\n").unwrap();
    let cloud = model.capture(&q, &capture, &mut rng).unwrap();
    let err = GraphSample::new(&model, cloud, &q, &table).unwrap_err();
    assert!(
        matches!(err, Error::UnnamedPart { ref link, .. } if link == "link_0"),
        "{err}"
    );
}

#[test]
fn a_bad_name_table_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("names.json");
    std::fs::write(&path, r#"{"dim": 3, "names": {"drawer": [1, 0]}}"#).unwrap();
    let err = NameTable::load(&path).unwrap_err();
    assert!(
        err.to_string().contains("names.json") && err.to_string().contains("drawer"),
        "{err}"
    );
}

#[test]
fn a_folder_without_urdf_fails_alone_in_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    write_object(
        &dir.path().join("good"),
        &two_part_urdf(GOOD_JOINT),
        GOOD_SEMANTICS,
    );
    std::fs::create_dir_all(dir.path().join("empty")).unwrap();
    let summary = artigraph::asset::DatasetSummary::of_folder(dir.path()).unwrap();
    assert_eq!(summary.objects, 1);
    assert_eq!(summary.failed.len(), 1);
    assert!(summary.failed[0].path.ends_with("empty"));
    assert!(load_object(&dir.path().join("empty")).is_err());
}

#[test]
fn a_semantics_line_for_an_unknown_link_names_its_line() {
    let err = load(
        &two_part_urdf(GOOD_JOINT),
        "link_0 slider drawer\n\nlink_7 hinge door\n",
    )
    .unwrap_err();
    assert!(
        matches!(err, Error::Semantics { line: 3, .. }) && err.to_string().contains("link_7"),
        "{err}"
    );
}

#[test]
fn a_link_with_two_parents_names_both_joints() {
    let second =
        r#"<joint name="joint_2" type="fixed"><child link="link_0"/><parent link="base"/></joint>"#;
    let err = load(
        &two_part_urdf(&format!("{GOOD_JOINT}{second}")),
        GOOD_SEMANTICS,
    )
    .unwrap_err();
    match err {
        Error::TwoParents {
            link,
            first,
            second,
            ..
        } => {
            assert_eq!(
                (link.as_str(), first.as_str(), second.as_str()),
                ("link_0", "joint_0", "joint_2")
            )
        }
        other => panic!("{other}"),
    }
}
