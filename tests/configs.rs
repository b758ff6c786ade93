//! The shipped configs parse, and `configs/default.json` is exactly the code's defaults.

use artigraph::train::run::RunConfig;

fn config(name: &str) -> RunConfig {
    RunConfig::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs")
            .join(name),
    )
    .unwrap()
}

#[test]
fn default_json_is_the_code_default() {
    assert_eq!(
        config("default.json").to_string(),
        RunConfig::new().to_string()
    );
    assert_eq!(
        RunConfig::embedded().to_string(),
        RunConfig::new().to_string()
    );
}

#[test]
fn the_paper_configs_have_the_authors_sizes() {
    for name in ["dvae_paper.json", "paper.json", "paper_partnet.json"] {
        let paper = config(name);
        let m = &paper.tokenizer.model;
        assert_eq!((m.grouping.num_groups, m.grouping.group_size), (64, 32));
        assert_eq!((m.num_tokens, m.token_dim), (8192, 768));
        assert_eq!(paper.tokenizer_data.capture.num_points, 1024);
        assert_eq!(paper.tokenizer_data.poses_per_instance, 10);
    }
    assert_eq!(config("paper.json").parts_data.poses_per_instance, 100);
    // The paper's sizes on partnet.json's real objects: its data and heads, with the paper's model and poses.
    // partnet.json's train-only synthetic objects are left out there: that file's cost was measured without.
    let (real, partnet, paper) = (
        config("paper_partnet.json"),
        config("partnet.json"),
        config("paper.json"),
    );
    assert_eq!(real.parts_data.poses_per_instance, 100);
    for (a, b) in [
        (&real.tokenizer_data, &partnet.tokenizer_data),
        (&real.parts_data, &partnet.parts_data),
    ] {
        let real_sources = |d: &artigraph::graph::DatasetConfig| {
            let sources = d.sources.clone().unwrap_or_default();
            sources
                .into_iter()
                .filter(|s| !s.train_only)
                .collect::<Vec<_>>()
        };
        assert_eq!(a.sources, Some(real_sources(b)));
        assert_eq!(a.capture.to_string(), b.capture.to_string());
    }
    assert_eq!(
        real.tokenizer.model.to_string(),
        paper.tokenizer.model.to_string()
    );
    assert_eq!(
        real.gnn.weights.to_string(),
        partnet.gnn.weights.to_string()
    );
    // The benchmark's paper tokenizer is that file's.
    assert_eq!(
        artigraph::bench::paper_dvae().to_string(),
        config("dvae_paper.json").tokenizer.model.to_string()
    );
}

#[test]
fn each_table3_category_config_is_the_default_on_that_category() {
    use artigraph::eval::table3::{TABLE3, category_config};
    for group in TABLE3 {
        let category = group.category;
        let shipped: serde_json::Value =
            serde_json::from_str(&config(&format!("{category}.json")).to_string()).unwrap();
        let expected: serde_json::Value =
            serde_json::from_str(&category_config(&RunConfig::embedded(), category).to_string())
                .unwrap();
        assert_eq!(shipped, expected, "{category}");
    }
}

#[test]
fn a_config_with_a_typo_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.json");
    std::fs::write(&path, "{\"run_dir\": 3}").unwrap();
    let err = RunConfig::load(&path).unwrap_err();
    assert!(err.to_string().contains("bad.json"), "{err}");
}

#[test]
fn every_shipped_config_feeds_the_gnn_the_tokenizers_dimension() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if !name.ends_with(".json") {
            continue;
        }
        let c = config(&name);
        assert_eq!(c.gnn.model.input_dim, c.tokenizer.model.token_dim, "{name}");
    }
}
