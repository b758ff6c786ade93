//! Checkpoint records: `Decomposer::load` on a run folder one of whose files (config, tokenizer, GNN, name table)
//! is mutated by the input. A run that loads must also decompose a small cloud, or refuse it with an error.
//!
//! The first byte picks the file (low two bits) and the mode: with the high bit set the rest of the input replaces
//! the file; without it the rest patches the real file, five bytes a patch (a little-endian offset, taken modulo the
//! length, and a byte XORed in there), and four bytes left over cut the file to that length (modulo its length + 1).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use artigraph::atomic::save_module_atomic;
use artigraph::cloud::GroupingConfig;
use artigraph::model::dvae::DvaeConfig;
use artigraph::model::mpnn::MpnnConfig;
use artigraph::train::gnn::GnnModel;
use artigraph::train::run::RunConfig;
use artigraph::{Decomposer, PartCloud};
use artigraph::device::DeviceChoice;
use libfuzzer_sys::fuzz_target;

const FILES: [&str; 4] = [
    "config.json",
    "tokenizer/tokenizer.bpk",
    "gnn/gnn.bpk",
    "names.json",
];

/// A run folder of tiny untrained models, and each file's original bytes.
fn run() -> &'static (PathBuf, Vec<Vec<u8>>) {
    static RUN: OnceLock<(PathBuf, Vec<Vec<u8>>)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("artigraph-fuzz-run-{}", std::process::id()));
        let device = DeviceChoice::Ndarray.device();
        let mut config = RunConfig::new();
        config.run_dir = dir.display().to_string();
        config.tokenizer.model = DvaeConfig::new()
            .with_grouping(GroupingConfig::new().with_num_groups(16).with_group_size(8))
            .with_encoder_hidden([8, 8, 16])
            .with_encoder_dim(8)
            .with_num_tokens(16)
            .with_token_dim(8)
            .with_dgcnn_width(4)
            .with_decoder_dim(8)
            .with_decoder_mlp_hidden(16)
            .with_decoder_fold_hidden(8);
        config.gnn.model = MpnnConfig::new()
            .with_input_dim(8)
            .with_hidden(16)
            .with_edge_hidden(16)
            .with_iterations(1);
        std::fs::create_dir_all(dir.join("tokenizer")).unwrap();
        std::fs::create_dir_all(dir.join("gnn")).unwrap();
        std::fs::write(dir.join("config.json"), config.to_string()).unwrap();
        let tokenizer = config.tokenizer.model.init(&device);
        save_module_atomic(tokenizer, &dir.join("tokenizer/tokenizer.bpk")).unwrap();
        let gnn = GnnModel::new(config.gnn.model.init(&device), &config.gnn.weights);
        save_module_atomic(gnn, &dir.join("gnn/gnn.bpk")).unwrap();
        let names = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../datasets/part_name_embeddings.json"
        );
        std::fs::copy(names, dir.join("names.json")).unwrap();
        let originals = FILES
            .iter()
            .map(|f| std::fs::read(dir.join(f)).unwrap())
            .collect();
        (dir, originals)
    })
}

fn cloud() -> PartCloud {
    let mut cloud = PartCloud::default();
    for i in 0..96 {
        let t = i as f32 / 96.0;
        let (s, c) = (t * 37.0).sin_cos();
        cloud.push([s * 0.5 + (i % 2) as f32, c * 0.5, t], (i % 2) as u32);
    }
    cloud
}

fn mutate(original: &[u8], patches: &[u8]) -> Vec<u8> {
    let mut bytes = original.to_vec();
    let mut chunks = patches.chunks_exact(5);
    for patch in &mut chunks {
        let at = u32::from_le_bytes([patch[0], patch[1], patch[2], patch[3]]) as usize;
        if !bytes.is_empty() {
            let at = at % bytes.len();
            bytes[at] ^= patch[4];
        }
    }
    if let [a, b, c, d] = *chunks.remainder() {
        let len = u32::from_le_bytes([a, b, c, d]) as usize % (bytes.len() + 1);
        bytes.truncate(len);
    }
    bytes
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, body)) = data.split_first() else {
        return;
    };
    let (dir, originals) = run();
    let k = which as usize % FILES.len();
    let path = dir.join(FILES[k]);
    let bytes = if which & 0x80 != 0 {
        body.to_vec()
    } else {
        mutate(&originals[k], body)
    };
    std::fs::write(&path, bytes).unwrap();
    if let Ok(decomposer) = Decomposer::load(dir, &DeviceChoice::Ndarray.device()) {
        let _ = decomposer.decompose(&cloud());
    }
    std::fs::write(&path, &originals[k]).unwrap();
});
