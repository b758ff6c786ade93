//! Fixtures shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use artigraph::asset::synthetic::{Category, generate};
use artigraph::cloud::{GroupingConfig, SurfaceModel};
use artigraph::graph::NameTable;
use artigraph::model::dvae::DvaeConfig;
use artigraph::model::mpnn::MpnnConfig;

/// `../shared/partnet-mobility`, or `None` with a printed reason when this checkout has no such folder.
pub fn partnet_root() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/partnet-mobility");
    if root.is_dir() {
        Some(root)
    } else {
        println!(
            "skipped: {} is absent (the real objects live beside a checkout, never in it)",
            root.display()
        );
        None
    }
}

pub fn name_table() -> NameTable {
    NameTable::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/part_name_embeddings.json"),
    )
    .unwrap()
}

/// Writes one synthetic object into `dir` and loads it back through the PartNet-Mobility loader.
pub fn synthetic_model(dir: &Path, category: Category, index: usize, seed: u64) -> SurfaceModel {
    let object = generate(category, index, seed);
    object.write(dir).unwrap();
    SurfaceModel::load(&dir.join(&object.id)).unwrap()
}

/// A minimal object folder: `urdf` as written, `semantics`, and a unit-cube OBJ at `textured_objs/cube.obj`.
pub fn write_object(dir: &Path, urdf: &str, semantics: &str) -> PathBuf {
    std::fs::create_dir_all(dir.join("textured_objs")).unwrap();
    std::fs::write(dir.join("mobility.urdf"), urdf).unwrap();
    std::fs::write(dir.join("semantics.txt"), semantics).unwrap();
    std::fs::write(dir.join("textured_objs/cube.obj"), CUBE_OBJ).unwrap();
    dir.to_path_buf()
}

pub const CUBE_OBJ: &str = "mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n";

/// A two-part URDF in PartNet-Mobility's style (no effort/velocity), with `joint` spliced in as joint_0.
pub fn two_part_urdf(joint: &str) -> String {
    format!(
        r#"<?xml version="1.0" ?>
<robot name="fixture">
  <link name="base"/>
  <link name="link_0"><visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/cube.obj"/></geometry></visual></link>
  <link name="link_1"><visual><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/cube.obj"/></geometry></visual></link>
  {joint}
  <joint name="joint_1" type="fixed"><origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/><child link="link_1"/><parent link="base"/></joint>
</robot>"#
    )
}

pub const GOOD_JOINT: &str = r#"<joint name="joint_0" type="prismatic"><origin xyz="0 0 0"/><axis xyz="0 0 1"/><child link="link_0"/><parent link="link_1"/><limit lower="0" upper="0.5"/></joint>"#;

pub const GOOD_SEMANTICS: &str = "link_0 slider drawer\nlink_1 heavy furniture_body\n";

/// A tokenizer of tiny shapes (16 groups of 8 points, 8-dimensional tokens), for whole runs that train in seconds.
pub fn tiny_tokenizer() -> DvaeConfig {
    DvaeConfig::new()
        .with_grouping(GroupingConfig::new().with_num_groups(16).with_group_size(8))
        .with_encoder_hidden([8, 8, 16])
        .with_encoder_dim(8)
        .with_num_tokens(16)
        .with_token_dim(8)
        .with_dgcnn_width(4)
        .with_decoder_dim(8)
        .with_decoder_mlp_hidden(16)
        .with_decoder_fold_hidden(8)
}

/// The GNN over [`tiny_tokenizer`]'s tokens: hidden 16, one iteration.
pub fn tiny_mpnn() -> MpnnConfig {
    MpnnConfig::new()
        .with_input_dim(8)
        .with_hidden(16)
        .with_edge_hidden(16)
        .with_iterations(1)
}

/// A whole run at test size: 6 synthetic cabinets, 2 poses, 128-point clouds, [`tiny_tokenizer`] for one
/// epoch and [`tiny_mpnn`] for two, all under `dir`.
pub fn tiny_run_config(dir: &Path) -> artigraph::train::run::RunConfig {
    let mut c = artigraph::train::run::RunConfig::new();
    c.run_dir = dir.join("run").display().to_string();
    c.generate.instances = 6;
    let capture = artigraph::cloud::CaptureConfig::new()
        .with_num_points(128)
        .with_oversample(2);
    for data in [&mut c.tokenizer_data, &mut c.parts_data] {
        data.root = dir.join("data").display().to_string();
        data.categories = vec!["storage_furniture".into()];
        data.sources = None;
        data.poses_per_instance = 2;
        data.capture = capture.clone();
        data.valid_fraction = 0.2;
        data.test_fraction = 0.2;
    }
    c.tokenizer.model = tiny_tokenizer();
    c.tokenizer.num_epochs = 1;
    c.tokenizer.batch_size = 4;
    c.gnn.model = tiny_mpnn();
    c.gnn.num_epochs = 2;
    c.gnn.batch_size = 4;
    c
}

/// Every float parameter of `module`, as bits in visiting order: equal only when the weights are bit for bit
/// equal (a record's bytes also hold per-process parameter ids, so files of equal weights differ).
pub fn weight_bits<M: burn::module::Module>(module: &M) -> Vec<u32> {
    struct Bits(Vec<u32>);
    impl burn::module::ModuleVisitor for Bits {
        fn visit_float<const D: usize>(
            &mut self,
            param: &burn::module::Param<burn::prelude::Tensor<D>>,
        ) {
            let values: Vec<f32> = param.val().into_data().try_to_vec_as().unwrap();
            self.0.extend(values.iter().map(|v| v.to_bits()));
        }
    }
    let mut bits = Bits(Vec::new());
    module.visit(&mut bits);
    bits.0
}

/// A labeled cloud of `points` points of a synthetic cabinet that no test run trains on (instance 0 of seed 99),
/// written under `dir`, at a sampled pose, in object units, its labels renamed by `rename`.
pub fn unseen_cabinet_cloud(
    dir: &Path,
    points: usize,
    rename: impl Fn(u32) -> u32,
) -> artigraph::PartCloud {
    let object = generate(Category::StorageFurniture, 0, 99);
    object.write(dir).unwrap();
    let model = SurfaceModel::load(&dir.join(&object.id)).unwrap();
    let mut rng = artigraph::graph::pose_rng(0, model.object.id(), 0);
    let q = artigraph::cloud::sample_state(&model.object, &mut rng);
    let capture = artigraph::cloud::CaptureConfig::new()
        .with_num_points(points)
        .with_oversample(2);
    let cloud = model.capture(&q, &capture, &mut rng).unwrap();
    let mut out = artigraph::PartCloud::default();
    for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
        let s = cloud.scale as f32;
        out.push(
            [
                p[0] * s + cloud.centre[0] as f32,
                p[1] * s + cloud.centre[1] as f32,
                p[2] * s + cloud.centre[2] as f32,
            ],
            rename(l),
        );
    }
    out
}

/// `config`'s data, tokenizer and ψ cache, built on ndarray: what the GNN stage starts from.
pub fn part_data_of(config: &artigraph::train::run::RunConfig) -> artigraph::train::run::PartData {
    use artigraph::train::run::{
        ensure_data, ensure_part_embeddings, ensure_tokenizer, save_run_config,
    };
    let cpu = artigraph::device::DeviceChoice::Ndarray.device();
    save_run_config(config).unwrap();
    ensure_data(&config.tokenizer_data, &config.generate).unwrap();
    let (tokenizer, _) = ensure_tokenizer(config, &cpu, false).unwrap();
    ensure_part_embeddings(config, &tokenizer, &cpu).unwrap()
}

/// `config`'s GNN trained in `<run>/<name>` on `devices` (its `devices` field), initialised on ndarray, whose
/// seeded stream every backend then shares: its test metrics and its weights, read back on ndarray.
pub fn gnn_trained_on(
    config: &artigraph::train::run::RunConfig,
    parts: &artigraph::train::run::PartData,
    devices: Option<Vec<artigraph::device::DeviceChoice>>,
    name: &str,
) -> (artigraph::eval::metrics::DecompositionMetrics, Vec<f32>) {
    use artigraph::train::gnn::{GNN_FILE, load_gnn};
    let cpu = artigraph::device::DeviceChoice::Ndarray.device();
    let mut gnn = config.gnn.clone();
    gnn.devices = devices;
    let dir = config.run_dir().join(name);
    let metrics =
        artigraph::train::run::ensure_gnn_in(config, &gnn, &dir, parts, &cpu, false).unwrap();
    let model = load_gnn(&dir.join(GNN_FILE), &gnn, &cpu).unwrap();
    let weights = weight_bits(&model)
        .into_iter()
        .map(f32::from_bits)
        .collect();
    (metrics, weights)
}
