//! The synthetic generator: the format round-trips, output is deterministic per seed, and the category
//! statistics look like the paper's data.

mod common;

use artigraph::asset::synthetic::{Category, generate, write_dataset};
use artigraph::asset::{DatasetSummary, JointKind, object_dirs};

fn read_tree(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().display().to_string();
                files.push((rel, std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn two_instances_of_every_category_load_without_failure() {
    let dir = tempfile::tempdir().unwrap();
    let n = Category::ALL.len();
    assert_eq!(
        write_dataset(dir.path(), &Category::ALL, 2, 1).unwrap(),
        2 * n
    );
    let summary = DatasetSummary::of_folder(dir.path()).unwrap();
    assert_eq!(summary.objects, 2 * n);
    assert!(summary.failed.is_empty(), "{:?}", summary.failed);
    assert_eq!(summary.categories.len(), n);
    assert!(summary.categories.values().all(|&n| n == 2));
}

#[test]
fn output_is_deterministic_per_seed() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    write_dataset(a.path(), &Category::ALL, 2, 7).unwrap();
    write_dataset(b.path(), &Category::ALL, 2, 7).unwrap();
    write_dataset(c.path(), &Category::ALL, 2, 8).unwrap();
    let tree = read_tree(a.path());
    assert_eq!(tree, read_tree(b.path()));
    let other = read_tree(c.path());
    assert_ne!(
        tree.iter().map(|(_, bytes)| bytes).collect::<Vec<_>>(),
        other.iter().map(|(_, bytes)| bytes).collect::<Vec<_>>()
    );
}

#[test]
fn an_interrupted_generation_resumes() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), &[Category::Laptop], 3, 0).unwrap();
    let before = read_tree(dir.path());
    // A kill leaves a hidden partial folder and a missing object: both are mended on the rerun.
    let victim = object_dirs(dir.path()).unwrap().remove(1);
    std::fs::remove_dir_all(&victim).unwrap();
    let partial = dir.path().join(format!(
        ".{}.partial",
        victim.file_name().unwrap().to_string_lossy()
    ));
    std::fs::create_dir_all(partial.join("textured_objs")).unwrap();
    std::fs::write(partial.join("textured_objs/link_0.obj"), "v 0 0").unwrap();
    write_dataset(dir.path(), &[Category::Laptop], 3, 0).unwrap();
    assert!(!partial.exists());
    assert_eq!(read_tree(dir.path()), before);
}

#[test]
fn objects_an_earlier_generator_wrote_are_written_again() {
    use artigraph::asset::synthetic::is_generated;
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), &[Category::Laptop], 2, 0).unwrap();
    let before = read_tree(dir.path());
    assert!(is_generated(dir.path(), Category::Laptop, 1, 0));
    // Version 1 wrote no version and built its objects facing +x: such a folder is stale, not whole.
    let stale = object_dirs(dir.path()).unwrap().remove(1);
    let meta = stale.join("meta.json");
    let text = std::fs::read_to_string(&meta).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value.as_object_mut().unwrap().remove("generator_version");
    std::fs::write(&meta, value.to_string()).unwrap();
    std::fs::write(stale.join("textured_objs/link_1.obj"), "v 0 0 0\n").unwrap();
    assert!(!is_generated(dir.path(), Category::Laptop, 1, 0));
    assert!(is_generated(dir.path(), Category::Laptop, 0, 0));
    write_dataset(dir.path(), &[Category::Laptop], 2, 0).unwrap();
    assert_eq!(read_tree(dir.path()), before);
}

#[test]
fn storage_furniture_statistics_are_near_the_papers_test_set() {
    let n = 400;
    let (mut parts, mut prismatic, mut revolute, mut max_movable) = (0, 0, 0, 0);
    for index in 0..n {
        let object = generate(Category::StorageFurniture, index, 0);
        parts += object.links.len();
        let (p, r) = (
            object.count(JointKind::Prismatic),
            object.count(JointKind::Revolute),
        );
        prismatic += p;
        revolute += r;
        max_movable = max_movable.max(p + r);
        assert!((1..=6).contains(&(p + r)));
    }
    let per = |x: usize| x as f64 / n as f64;
    println!(
        "per cabinet: {:.2} parts, {:.2} prismatic, {:.2} revolute",
        per(parts),
        per(prismatic),
        per(revolute)
    );
    // The paper's StorageFurniture test set: 3.1 parts, 1.1 prismatic and 1.0 revolute joints per object.
    assert!((per(parts) - 3.1).abs() < 0.25, "parts {}", per(parts));
    assert!(
        (per(prismatic) - 1.1).abs() < 0.2,
        "prismatic {}",
        per(prismatic)
    );
    assert!(
        (per(revolute) - 1.0).abs() < 0.2,
        "revolute {}",
        per(revolute)
    );
    assert_eq!(max_movable, 6);
}

#[test]
fn every_generated_part_name_is_in_the_shipped_table() {
    let table = common::name_table();
    for category in Category::ALL {
        for name in category.part_names() {
            assert!(table.contains(name), "{name}");
        }
        for index in 0..20 {
            for link in generate(category, index, 3).links {
                assert!(category.part_names().contains(&link.part_name.as_str()));
            }
        }
    }
}

#[test]
fn categories_parse_in_both_spellings() {
    for c in Category::ALL {
        assert_eq!(Category::parse(c.name()), Some(c));
        assert_eq!(Category::parse(c.meta_name()), Some(c));
    }
    assert_eq!(Category::parse("sofa"), None);
}

#[test]
fn doors_come_with_lever_and_pull_handles_and_table3_groups_select_them() {
    use artigraph::eval::table3::TABLE3;
    let dir = tempfile::tempdir().unwrap();
    let single = TABLE3.iter().find(|g| g.category == "door").unwrap();
    let (mut lever, mut pull) = (0, 0);
    for index in 0..20 {
        let model = common::synthetic_model(dir.path(), Category::Door, index, 0);
        let object = &model.object;
        assert!(
            object.joint_count(JointKind::Revolute) >= 1,
            "every door has its hinge"
        );
        if object.joint_count(JointKind::Revolute) == 2 {
            lever += 1;
            assert!(!single.signature.matches(object));
        } else {
            pull += 1;
            assert!(single.signature.matches(object));
        }
    }
    assert!(
        lever > 3 && pull > 3,
        "{lever} lever and {pull} pull handles"
    );
}

#[test]
fn a_prism_approaches_its_cylinder() {
    use artigraph::asset::synthetic::prism;
    let (r, h) = (0.3, 2.0);
    let closed = prism(2, [1.0, 2.0, 0.0], [0.0, h], [r, r], 256, [true, true]);
    let exact = std::f64::consts::TAU * r * h + 2.0 * std::f64::consts::PI * r * r;
    assert!(
        (closed.area() / exact - 1.0).abs() < 1e-3,
        "{}",
        closed.area()
    );
    let open = prism(2, [1.0, 2.0, 0.0], [0.0, h], [r, r], 256, [true, false]);
    let cap = std::f64::consts::PI * r * r;
    assert!(((closed.area() - open.area()) / cap - 1.0).abs() < 1e-3);
    // Along x, centred on the other two coordinates.
    let along_x = prism(0, [0.0, 2.0, 3.0], [-1.0, 1.0], [r, r], 16, [false, false]);
    assert!(
        along_x
            .vertices
            .iter()
            .all(|v| (v.x.abs() - 1.0).abs() < 1e-12)
    );
    assert!(
        along_x
            .vertices
            .iter()
            .all(|v| (((v.y - 2.0).powi(2) + (v.z - 3.0).powi(2)).sqrt() - r).abs() < 1e-12)
    );
}

/// Parts per object over 30 instances of `category`: (least, most), and the deepest chain of joints.
fn part_counts(category: Category) -> (usize, usize, usize) {
    let (mut least, mut most, mut deepest) = (usize::MAX, 0, 0);
    for index in 0..30 {
        let object = generate(category, index, 4);
        least = least.min(object.links.len());
        most = most.max(object.links.len());
        for joint in &object.joints {
            let (mut depth, mut link) = (1, joint.parent);
            while let Some(up) = object.joints.iter().find(|j| j.child == link) {
                depth += 1;
                link = up.parent;
            }
            deepest = deepest.max(depth);
        }
    }
    (least, most, deepest)
}

#[test]
fn the_real_categories_have_partnet_mobilitys_part_counts_and_trees() {
    // Many small parts on one body, as PartNet-Mobility's keyboards, remotes, cameras and ovens have.
    for (category, at_least) in [
        (Category::Keyboard, 24),
        (Category::Remote, 12),
        (Category::Camera, 6),
        (Category::Oven, 8),
        (Category::Microwave, 5),
    ] {
        let (_, most, deepest) = part_counts(category);
        assert!(most >= at_least, "{category}: at most {most} parts");
        // A camera's lens may carry its cap (`lid`), as one of PartNet-Mobility's does.
        let depth = if category == Category::Camera { 2 } else { 1 };
        assert_eq!(deepest, depth, "{category}: every part on the body");
    }
    let capped = (0..30)
        .map(|i| generate(Category::Camera, i, 4))
        .filter(|camera| {
            camera.joints.iter().any(|j| {
                camera.links[j.child].part_name == "lid"
                    && camera.links[j.parent].part_name == "lens"
                    && j.kind == JointKind::Prismatic
            })
        })
        .count();
    assert!((3..30).contains(&capped), "{capped} of 30 cameras capped");
    // A stapler is a chain: base, top arm (`lid`), magazine (`stapler_body`).
    let stapler = generate(Category::Stapler, 0, 4);
    assert_eq!(part_counts(Category::Stapler), (3, 3, 2));
    let names: Vec<&str> = stapler.links.iter().map(|l| l.part_name.as_str()).collect();
    assert_eq!(names, ["stapler_base", "lid", "stapler_body"]);
    // Some boxes fold a flap in two leaves, the outer hanging from the inner on a parallel fold that the inner
    // leaf's own hinge does not share, as PartNet-Mobility's 100194 hangs lids from lids.
    let (_, _, deepest) = part_counts(Category::Box);
    assert_eq!(deepest, 2);
    let folded = (0..30)
        .map(|i| generate(Category::Box, i, 4))
        .filter(|b| {
            b.joints.iter().any(|outer| {
                let Some(inner) = b.joints.iter().find(|j| j.child == outer.parent) else {
                    return false;
                };
                let parallel = outer.axis.normalize().dot(&inner.axis.normalize()) > 0.999;
                let fold = b.links[outer.child].frame - b.links[inner.child].frame;
                b.links[outer.child].part_name == "rotation_lid"
                    && b.links[inner.child].part_name == "rotation_lid"
                    && parallel
                    && fold.cross(&inner.axis.normalize()).norm() > 0.02
            })
        })
        .count();
    assert!((3..20).contains(&folded), "{folded} of 30 boxes folded");
    // A chair: the leg carries five casters swivelling about the vertical, each carrying one or two wheels on
    // a horizontal axle, and the seat rising along the column.
    assert_eq!(part_counts(Category::Chair), (12, 17, 2));
    for index in 0..4 {
        let chair = generate(Category::Chair, index, 4);
        let named = |link: usize| chair.links[link].part_name.as_str();
        for joint in &chair.joints {
            let (kind, parent, vertical) = match named(joint.child) {
                "caster" => (JointKind::Continuous, "chair_leg", true),
                "wheel" => (JointKind::Continuous, "caster", false),
                "seat" => (JointKind::Prismatic, "chair_leg", true),
                other => panic!("chair {index}: part {other}"),
            };
            assert_eq!(joint.kind, kind, "chair {index}");
            assert_eq!(named(joint.parent), parent, "chair {index}");
            let up = joint.axis.normalize().z.abs();
            assert!(
                if vertical { up > 0.999 } else { up < 1e-9 },
                "chair {index}: axis {:?}",
                joint.axis
            );
        }
    }
    // A faucet's switches turn mostly about the vertical, as PartNet-Mobility's do once its y-up links stand
    // z-up: two handles each about its own stem, a lever about the column or, now and then, lifting.
    let (mut vertical, mut switches) = (0, 0);
    for index in 0..30 {
        let faucet = generate(Category::Faucet, index, 4);
        for joint in &faucet.joints {
            if faucet.links[joint.child].part_name == "switch" {
                switches += 1;
                let up = joint.axis.normalize().z.abs();
                assert!(
                    !(1e-9..=0.999).contains(&up),
                    "faucet {index}: {:?}",
                    joint.axis
                );
                vertical += usize::from(up > 0.999);
            }
        }
    }
    assert!(
        vertical * 4 >= switches * 3 && vertical < switches,
        "{vertical} of {switches} switches vertical"
    );
    for category in [
        Category::Bottle,
        Category::Bucket,
        Category::KitchenPot,
        Category::Knife,
    ] {
        assert_eq!(part_counts(category), (2, 2, 1), "{category}");
    }
    // Knobs, caps and rotors are continuous: no range, so no state target.
    let continuous = Category::ALL
        .iter()
        .flat_map(|&c| (0..10).map(move |i| generate(c, i, 4)))
        .flat_map(|o| o.joints)
        .filter(|j| j.kind == JointKind::Continuous)
        .inspect(|j| assert!(j.limits.is_none()))
        .count();
    assert!(continuous > 10, "{continuous}");
}

#[test]
fn the_gallery_draws_a_panel_per_category() {
    use artigraph::cloud::{CaptureConfig, SurfaceModel, rest_state};
    use artigraph::export::{GalleryPanel, draw_gallery};
    use rand::SeedableRng;
    let dir = tempfile::tempdir().unwrap();
    let categories = [Category::Bucket, Category::Keyboard, Category::Stapler];
    write_dataset(dir.path(), &categories, 1, 0).unwrap();
    let panels: Vec<GalleryPanel> = object_dirs(dir.path())
        .unwrap()
        .iter()
        .map(|d| {
            let model = SurfaceModel::load(d).unwrap();
            let mut rng = rand::rngs::StdRng::seed_from_u64(0);
            let capture = CaptureConfig::new().with_num_points(256);
            let cloud = model
                .capture(&rest_state(&model.object), &capture, &mut rng)
                .unwrap();
            GalleryPanel {
                title: model.object.id().to_string(),
                points: cloud.points,
                labels: cloud.labels,
            }
        })
        .collect();
    let path = dir.path().join("gallery.png");
    draw_gallery(&panels, 2, &path).unwrap();
    // PNG: the signature, then IHDR's width and height, big-endian: 2 columns and 2 rows of 240 pixels.
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!((be(16), be(20)), (480, 480));
    assert!(!dir.path().join(".gallery.png.tmp.png").exists());
}
