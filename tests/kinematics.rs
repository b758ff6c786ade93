//! Forward-kinematics properties on synthetic objects loaded back through the URDF loader.

mod common;

use artigraph::asset::JointKind;
use artigraph::asset::synthetic::Category;
use artigraph::cloud::{forward_kinematics, rest_state};
use nalgebra::Point3;

/// World positions of a link's mesh vertices in joint state `q`.
fn vertices(model: &artigraph::cloud::SurfaceModel, link: usize, q: &[f64]) -> Vec<Point3<f64>> {
    let pose = forward_kinematics(&model.object, q)[link];
    model.meshes[link]
        .vertices
        .iter()
        .map(|v| pose * v)
        .collect()
}

#[test]
fn prismatic_motion_moves_every_child_point_by_q_along_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for index in 0..12 {
        let model = common::synthetic_model(dir.path(), Category::StorageFurniture, index, 3);
        for (j, joint) in model.object.joints().iter().enumerate() {
            if joint.kind != JointKind::Prismatic {
                continue;
            }
            let (_, child) = model.object.joint_links(j);
            let limits = joint.limits.unwrap();
            let mut q = rest_state(&model.object);
            let rest = vertices(&model, child, &q);
            q[j] = 0.3 * limits.lower + 0.7 * limits.upper;
            let moved = vertices(&model, child, &q);
            // The parent is the body at rest, so the axis in the object frame is the joint's own axis.
            let expected = joint.axis.into_inner() * q[j];
            for (a, b) in rest.iter().zip(&moved) {
                assert!(((b - a) - expected).norm() < 1e-9);
            }
            checked += 1;
        }
    }
    assert!(checked > 3, "only {checked} drawers checked");
}

#[test]
fn revolute_motion_keeps_distances_to_the_axis_and_doors_open_outwards() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    let cases = [
        (Category::StorageFurniture, 0..16),
        (Category::Door, 0..4),
        (Category::Laptop, 0..4),
    ]
    .into_iter()
    .chain(Category::ALL.map(|c| (c, 0..2)));
    for (category, index) in cases.flat_map(|(c, r)| r.map(move |i| (c, i))) {
        let model = common::synthetic_model(dir.path(), category, index, 5);
        for (j, joint) in model.object.joints().iter().enumerate() {
            if joint.kind != JointKind::Revolute {
                continue;
            }
            let (parent, child) = model.object.joint_links(j);
            let mut q = rest_state(&model.object);
            let frame = forward_kinematics(&model.object, &q)[parent] * joint.origin;
            let point = Point3::from(frame.translation.vector);
            let axis = frame.rotation * joint.axis.into_inner();
            let distance = |p: &Point3<f64>| (p - point).cross(&axis).norm();
            let rest = vertices(&model, child, &q);
            q[j] = joint.limits.unwrap().upper * 0.8;
            let moved = vertices(&model, child, &q);
            for (a, b) in rest.iter().zip(&moved) {
                assert!((distance(a) - distance(b)).abs() < 1e-9);
            }
            if category == Category::StorageFurniture {
                // Doors swing out of the front face (−x, PartNet-Mobility's front), never into the body.
                let mean_x =
                    |v: &[Point3<f64>]| v.iter().map(|p| p.x).sum::<f64>() / v.len() as f64;
                assert!(
                    mean_x(&moved) < mean_x(&rest) - 1e-3,
                    "{} opens inwards",
                    model.object.id()
                );
            }
            if category == Category::Laptop {
                let mean_z =
                    |v: &[Point3<f64>]| v.iter().map(|p| p.z).sum::<f64>() / v.len() as f64;
                assert!(mean_z(&moved) > mean_z(&rest), "the screen must lift");
            }
            checked += 1;
        }
    }
    assert!(checked > 8, "only {checked} hinges checked");
}

#[test]
fn lower_limit_reproduces_the_rest_pose() {
    let dir = tempfile::tempdir().unwrap();
    for category in Category::ALL {
        let model = common::synthetic_model(dir.path(), category, 0, 9);
        let lower: Vec<f64> = model
            .object
            .joints()
            .iter()
            .map(|j| j.limits.map_or(0.0, |l| l.lower))
            .collect();
        let rest = forward_kinematics(&model.object, &rest_state(&model.object));
        let at_lower = forward_kinematics(&model.object, &lower);
        for (a, b) in rest.iter().zip(&at_lower) {
            assert!((a.to_homogeneous() - b.to_homogeneous()).norm() < 1e-12);
        }
        // Rest poses put every mesh where the generator built it: link frames cancel the visual origins.
        let object = artigraph::asset::synthetic::generate(category, 0, 9);
        for (i, link) in object.links.iter().enumerate() {
            let l = model.object.link_index(&format!("link_{i}")).unwrap();
            let pose = forward_kinematics(&model.object, &rest_state(&model.object))[l];
            let loaded = &model.meshes[l];
            assert_eq!(loaded.triangles.len(), link.mesh.triangles.len());
            // The OBJ reader renumbers vertices, so compare triangle by triangle.
            for t in 0..loaded.triangles.len() {
                for (a, b) in link.mesh.triangle(t).iter().zip(loaded.triangle(t)) {
                    assert!(
                        (a - pose * b).norm() < 1e-5,
                        "{} link_{i}: {a} vs {b}",
                        model.object.id()
                    );
                }
            }
        }
    }
}
