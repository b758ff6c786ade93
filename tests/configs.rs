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
fn the_paper_tokenizer_has_the_authors_sizes() {
    let paper = config("dvae_paper.json");
    let m = &paper.tokenizer.model;
    assert_eq!((m.grouping.num_groups, m.grouping.group_size), (64, 32));
    assert_eq!((m.num_tokens, m.token_dim), (8192, 768));
    assert_eq!(paper.tokenizer_data.capture.num_points, 1024);
    assert_eq!(paper.tokenizer_data.poses_per_instance, 10);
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
    for name in ["default.json", "dvae_paper.json"] {
        let c = config(name);
        assert_eq!(c.gnn.model.input_dim, c.tokenizer.model.token_dim, "{name}");
    }
}
