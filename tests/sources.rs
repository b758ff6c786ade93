//! A run's data from several folders: the config round-trips, broken objects are skipped and reported rather
//! than fatal, and a source can be pointed elsewhere by name.

mod common;

use std::path::Path;

use artigraph::asset::synthetic::{Category, write_dataset};
use artigraph::cloud::CaptureConfig;
use artigraph::graph::{DataSource, DatasetConfig};
use artigraph::train::run::{GenerateConfig, RunConfig, ensure_data};

fn name_table() -> String {
    format!(
        "{}/datasets/part_name_embeddings.json",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// A data config over `sources`, small clouds, the shipped name table.
fn config(sources: Vec<DataSource>) -> DatasetConfig {
    let mut config = DatasetConfig::new()
        .with_sources(Some(sources))
        .with_poses_per_instance(2)
        .with_capture(CaptureConfig::new().with_num_points(64));
    config.name_table = name_table();
    config
}

#[test]
fn a_multi_source_config_round_trips() {
    let data = config(vec![
        DataSource::new("datasets/synthetic")
            .with_categories(vec!["laptop".into()])
            .with_synthetic(true),
        DataSource::new("../shared/partnet-mobility")
            .with_name("partnet")
            .with_poses_per_instance(5),
    ]);
    let run = RunConfig::new()
        .with_tokenizer_data(data.clone())
        .with_parts_data(data);
    let text = run.to_string();
    let back: RunConfig = serde_json::from_str(&text).unwrap();
    assert_eq!(back.to_string(), text);
    let sources = back.parts_data.effective_sources();
    assert_eq!(sources.len(), 2);
    assert_eq!(sources[1].name, "partnet");
    assert_eq!(sources[1].poses_per_instance, Some(5));
    assert!(sources[0].synthetic && !sources[1].synthetic);

    // A config without sources is its one `root`, which the generator fills: the configs written before
    // sources existed read as they did.
    let single = DatasetConfig::new();
    let sources = single.effective_sources();
    assert_eq!(sources.len(), 1);
    assert_eq!(sources[0].root, single.root);
    assert!(sources[0].synthetic);

    // The shipped partnet config reads every real object; the GNN's data adds synthetic objects for training
    // only, so the real objects' validation and test splits are theirs alone.
    let partnet =
        RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/partnet.json"))
            .unwrap();
    for data in [&partnet.tokenizer_data, &partnet.parts_data] {
        let sources = data.effective_sources();
        assert!(sources.iter().any(|s| s.name == "partnet" && !s.synthetic));
        assert!(sources.iter().all(|s| s.synthetic == s.train_only));
    }
    let added = partnet.parts_data.effective_sources();
    assert!(added.iter().any(|s| s.synthetic && s.train_only));
}

#[test]
fn samples_come_from_every_source_with_its_own_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    write_dataset(&a, &[Category::Laptop], 5, 0).unwrap();
    write_dataset(&b, &[Category::TrashCan], 5, 1).unwrap();
    let data = config(vec![
        DataSource::new(a.display().to_string()),
        DataSource::new(b.display().to_string()).with_poses_per_instance(3),
    ]);
    let splits = data.build().unwrap();
    let all: Vec<_> = [&splits.train, &splits.valid, &splits.test]
        .iter()
        .flat_map(|d| d.samples.iter())
        .collect();
    let count = |category: &str| all.iter().filter(|s| s.category == category).count();
    assert_eq!(count("Laptop"), 5 * 2);
    assert_eq!(count("TrashCan"), 5 * 3);
}

#[test]
fn a_broken_object_is_skipped_and_reported_not_fatal() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), &[Category::Laptop], 6, 0).unwrap();
    // A URDF that is not XML, and a well-formed object whose part name the table lacks.
    let garbage = dir.path().join("zz_garbage");
    std::fs::create_dir_all(&garbage).unwrap();
    std::fs::write(garbage.join("mobility.urdf"), "\u{0}\u{1} not a urdf").unwrap();
    let unnamed = common::write_object(
        &dir.path().join("zz_unnamed"),
        &common::two_part_urdf(common::GOOD_JOINT),
        "link_0 slider no_such_part_name\nlink_1 heavy furniture_body\n",
    );
    std::fs::write(unnamed.join("meta.json"), r#"{"model_cat": "Laptop"}"#).unwrap();

    let data = config(vec![DataSource::new(dir.path().display().to_string())]);
    let (splits, skipped) = data.build_reporting().unwrap();
    let paths: Vec<String> = skipped
        .iter()
        .map(|s| s.path.display().to_string())
        .collect();
    assert_eq!(skipped.len(), 2, "{skipped:?}");
    assert!(paths.iter().any(|p| p.contains("zz_garbage")), "{paths:?}");
    assert!(paths.iter().any(|p| p.contains("zz_unnamed")), "{paths:?}");
    let unnamed = skipped
        .iter()
        .find(|s| s.path.display().to_string().contains("zz_unnamed"));
    let reason = &unnamed.unwrap().reason;
    assert!(reason.contains("no_such_part_name"), "{reason}");
    // The six good laptops are all there, none of the broken two.
    let objects: std::collections::BTreeSet<_> = [&splits.train, &splits.valid, &splits.test]
        .iter()
        .flat_map(|d| d.samples.iter().map(|s| s.object_id.clone()))
        .collect();
    assert_eq!(objects.len(), 6);
    assert!(objects.iter().all(|id| !id.starts_with("zz_")));
}

#[test]
fn a_source_is_pointed_elsewhere_by_name_and_a_real_one_is_never_generated() {
    let dir = tempfile::tempdir().unwrap();
    let mut data = config(vec![
        DataSource::new("somewhere/else").with_name("partnet"),
        DataSource::new("datasets/synthetic").with_synthetic(true),
    ]);
    // A source of real objects is read, never written: a missing folder is an error naming it.
    let err = ensure_data(&data, &GenerateConfig::new())
        .unwrap_err()
        .to_string();
    assert!(err.contains("somewhere/else"), "{err}");
    assert_eq!(
        data.set_source_root("partnet", &dir.path().display().to_string()),
        1
    );
    assert_eq!(data.set_source_root("no_such_source", "x"), 0);
    assert_eq!(
        data.sources.as_ref().unwrap()[0].root,
        dir.path().display().to_string()
    );
    assert_eq!(data.sources.as_ref().unwrap()[1].root, "datasets/synthetic");
}

#[test]
fn train_points_a_named_source_elsewhere_and_refuses_an_unknown_name() {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/partnet.json");
    let train = |spec: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_train"))
            .args(["--config", config.to_str().unwrap(), "--source-root", spec])
            .arg("--print-config")
            .output()
            .unwrap()
    };
    let moved = train("partnet=/data/partnet-mobility-full");
    assert!(moved.status.success());
    let printed: RunConfig = serde_json::from_slice(&moved.stdout).unwrap();
    for data in [&printed.tokenizer_data, &printed.parts_data] {
        let sources = data.sources.as_ref().unwrap();
        let partnet = sources.iter().find(|s| s.name == "partnet").unwrap();
        assert_eq!(partnet.root, "/data/partnet-mobility-full");
    }
    let unknown = train("nosuch=/x");
    assert!(!unknown.status.success());
    let err = String::from_utf8_lossy(&unknown.stderr);
    assert!(err.contains("no data source named `nosuch`"), "{err}");
}

#[test]
fn a_train_only_source_trains_and_leaves_the_others_splits_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    // The same category in both folders, as synthetic laptops beside real ones are.
    write_dataset(&a, &[Category::Laptop], 10, 0).unwrap();
    write_dataset(&b, &[Category::Laptop], 10, 1).unwrap();
    let split_of = |splits: &artigraph::graph::SplitDatasets| {
        let ids = |d: &artigraph::graph::GraphDataset| {
            let mut ids: Vec<String> = d.samples.iter().map(|s| s.object_id.clone()).collect();
            ids.sort();
            ids.dedup();
            ids
        };
        [ids(&splits.train), ids(&splits.valid), ids(&splits.test)]
    };
    let alone = split_of(
        &config(vec![DataSource::new(a.display().to_string())])
            .build()
            .unwrap(),
    );
    let source_b = DataSource::new(b.display().to_string()).with_train_only(true);
    let beside = config(vec![
        DataSource::new(a.display().to_string()),
        source_b.clone(),
    ]);
    let [train, valid, test] = split_of(&beside.build().unwrap());
    // Folder b's objects are all in training; folder a's valid and test objects are those it has alone.
    let b_ids: Vec<String> = artigraph::asset::object_dirs(&b)
        .unwrap()
        .iter()
        .map(|d| artigraph::asset::load_object(d).unwrap().id().to_string())
        .collect();
    assert_eq!(b_ids.len(), 10);
    assert!(b_ids.iter().all(|id| train.contains(id)));
    assert_eq!([&valid, &test], [&alone[1], &alone[2]]);
    assert!(!test.is_empty());
    assert_eq!(train.len(), alone[0].len() + 10);
    // Without the flag, b's objects are drawn into the splits with a's.
    let drawn = config(vec![
        DataSource::new(a.display().to_string()),
        source_b.with_train_only(false),
    ]);
    let [_, _, test] = split_of(&drawn.build().unwrap());
    assert!(test.iter().any(|id| b_ids.contains(id)), "{test:?}");

    // The flag round-trips, and a config without it reads as before.
    let text = serde_json::to_string(&beside).unwrap();
    assert!(text.contains("\"train_only\":true"), "{text}");
    let back: DatasetConfig = serde_json::from_str(&text).unwrap();
    assert!(back.sources.unwrap()[1].train_only);
    assert!(
        !serde_json::to_string(&config(vec![DataSource::new("x")]))
            .unwrap()
            .contains("train_only")
    );
}

#[test]
fn a_source_can_draw_its_joints_closed() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("a").display().to_string();
    write_dataset(Path::new(&root), &[Category::Laptop], 5, 0).unwrap();
    // Every joint's state fraction over every split's samples.
    let states = |source: DataSource| -> Vec<f32> {
        let splits = config(vec![source])
            .with_poses_per_instance(20)
            .build()
            .unwrap();
        [splits.train, splits.valid, splits.test]
            .iter()
            .flat_map(|d| d.samples.iter())
            .flat_map(|s| s.edges.iter().filter_map(|e| e.state))
            .collect()
    };
    let uniform = states(DataSource::new(root.clone()));
    assert_eq!(uniform.len(), 100);
    assert!(uniform.iter().all(|&s| s > 0.0), "{uniform:?}");
    // A share of 0 draws exactly what no share draws; 1 shuts every joint; 0.3 about three in ten.
    assert_eq!(
        states(DataSource::new(root.clone()).with_closed_share(0.0)),
        uniform
    );
    let shut = states(DataSource::new(root.clone()).with_closed_share(1.0));
    assert!(shut.iter().all(|&s| s == 0.0), "{shut:?}");
    let some = states(DataSource::new(root.clone()).with_closed_share(0.3));
    let closed = some.iter().filter(|&&s| s == 0.0).count();
    assert!((20..=40).contains(&closed), "{closed} of 100 closed");

    let err = config(vec![DataSource::new(root.clone()).with_closed_share(1.5)])
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains(&root) && err.contains("closed_share"), "{err}");

    // The share round-trips, and a source without it is written as before.
    let data = config(vec![DataSource::new(root.clone()).with_closed_share(0.3)]);
    let back: DatasetConfig = serde_json::from_str(&serde_json::to_string(&data).unwrap()).unwrap();
    assert_eq!(back.sources.unwrap()[0].closed_share, Some(0.3));
    assert!(
        !serde_json::to_string(&config(vec![DataSource::new("x")]))
            .unwrap()
            .contains("closed_share")
    );
}
