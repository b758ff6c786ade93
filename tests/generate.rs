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
fn two_instances_of_six_categories_load_without_failure() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(write_dataset(dir.path(), &Category::ALL, 2, 1).unwrap(), 12);
    let summary = DatasetSummary::of_folder(dir.path()).unwrap();
    assert_eq!(summary.objects, 12);
    assert!(summary.failed.is_empty(), "{:?}", summary.failed);
    assert_eq!(summary.categories.len(), 6);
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
