//! The trained pipeline as one value for other Rust code: a labeled cloud in, part names and a kinematic tree out.
//!
//! ```no_run
//! use artigraph::{Decomposer, PartCloud};
//! use artigraph::device::DeviceChoice;
//!
//! # fn main() -> artigraph::Result<()> {
//! let device = DeviceChoice::Ndarray.device();
//! let decomposer = Decomposer::load("checkpoints/default", &device)?;
//! // Two boxes side by side, labelled 7 and 9 (labels are any integers, one per part).
//! let mut cloud = PartCloud::default();
//! for i in 0..512 {
//!     let t = i as f32 / 512.0;
//!     cloud.push([t, (t * 37.0).sin() * 0.2, (t * 91.0).cos() * 0.2], 7);
//!     cloud.push([t + 1.2, (t * 53.0).sin() * 0.2, (t * 17.0).cos() * 0.2], 9);
//! }
//! cloud.set_range(7, 9, [0.0, 0.4]);
//! let result = decomposer.decompose(&cloud)?;
//! for joint in &result.joints {
//!     println!("{} -> {}: {:?} at {:.2}", joint.parent, joint.child, joint.joint_type, joint.state);
//! }
//! # Ok(())
//! # }
//! ```

use std::path::Path;

use burn::prelude::*;

use crate::cloud::{
    PAIR_GEOMETRY_DIM, hinge_pivot, normalize_cloud, part_seeded_fps, points_by_part,
    principal_heading, turn_about_z, turn_vector,
};
use crate::error::{Error, Result};
use crate::eval::arborescence::decode_parents;
use crate::eval::metrics::{JointAxis, ObjectPrediction, sigmoid, snap_joint_axes};
use crate::eval::turns::{average_turned, turn_angles};
use crate::graph::{JointType, NameTable, candidate_pairs};
use crate::model::dvae::{DiscreteVae, OutputRows};
use crate::model::mpnn::Mpnn;
use crate::model::pooling::ChamferPooling;
use crate::train::gnn::{Features, GnnTrainingConfig, cloud_features};
use crate::train::run::{RunConfig, TrainedRun};
use crate::train::tokens::{GroupedCloud, grouped_tensors};

/// Points with one part label each, in object units (metres for synthetic objects). Labels are arbitrary
/// integers; the output names parts by them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PartCloud {
    pub points: Vec<[f32; 3]>,
    pub labels: Vec<u32>,
    /// Known joint ranges: (parent label, child label, [lower, upper]) in radians or object units.
    pub ranges: Vec<(u32, u32, [f32; 2])>,
}

impl PartCloud {
    pub fn push(&mut self, point: [f32; 3], label: u32) {
        self.points.push(point);
        self.labels.push(label);
    }

    /// Declares the range of the joint from `parent` to `child`, so that its state is also given in radians
    /// or object units.
    pub fn set_range(&mut self, parent: u32, child: u32, range: [f32; 2]) {
        self.ranges.push((parent, child, range));
    }
}

/// One part of the answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub label: u32,
    /// The predicted language embedding X.
    pub embedding: Vec<f32>,
    /// The name-table entry nearest to `embedding` by cosine, and that cosine.
    pub name: String,
    pub name_similarity: f32,
}

/// One decoded joint: an edge of the maximum spanning arborescence of the confidences.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub parent: u32,
    pub child: u32,
    /// σ(connectivity logit).
    pub confidence: f32,
    pub joint_type: JointType,
    /// Softmax probability of `joint_type`.
    pub type_probability: f32,
    /// State within the range of motion, in [0, 1].
    pub state: f32,
    /// The range in radians (revolute) or object units (prismatic): the declared one, or else [0, the predicted
    /// span] from the closed configuration, when the model has the joint axis head.
    pub range: Option<[f32; 2]>,
    /// The state in radians or object units within `range`.
    pub value: Option<f32>,
    /// The joint's unit axis in the input cloud's frame, from the joint axis head.
    pub axis: Option<[f32; 3]>,
    /// A point on a revolute joint's axis, in the input cloud's frame and units.
    pub pivot: Option<[f32; 3]>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// In increasing label order.
    pub parts: Vec<Part>,
    pub joints: Vec<Joint>,
    /// The part with no parent, the tree's root.
    pub root: Option<u32>,
}

/// A trained run, loaded: tokenizer, pooling, message passing and the name table.
#[derive(Debug)]
pub struct Decomposer {
    config: RunConfig,
    tokenizer: DiscreteVae,
    /// The tokenizer's logits weight laid out for one cloud at a time.
    logits_rows: OutputRows,
    pooling: ChamferPooling,
    mpnn: Mpnn,
    names: NameTable,
    device: Device,
}

impl Decomposer {
    /// Loads `<run_dir>/config.json`, the tokenizer and the GNN checkpoints and the run's name table. A checkpoint
    /// that does not fit the config is an error naming the file.
    pub fn load(run_dir: impl AsRef<Path>, device: &Device) -> Result<Self> {
        let run = TrainedRun::load(run_dir.as_ref(), device)?;
        Ok(Self {
            pooling: run.config.pooling.init(),
            logits_rows: run.tokenizer.logits_rows(),
            tokenizer: run.tokenizer,
            mpnn: run.gnn.mpnn,
            names: run.names,
            device: device.clone(),
            config: run.config,
        })
    }

    /// A decomposer of `config`'s shapes with freshly initialised weights: its answers mean nothing, its timings
    /// are those of a trained one (the benchmarks use it).
    pub fn with_initial_weights(config: RunConfig, names: NameTable, device: &Device) -> Self {
        let tokenizer = config.tokenizer.model.init(device);
        Self {
            pooling: config.pooling.init(),
            logits_rows: tokenizer.logits_rows(),
            tokenizer,
            mpnn: config.gnn.model.init(device),
            names,
            device: device.clone(),
            config,
        }
    }

    /// The same run with another of its trained GNNs (an ablation's T), to compare them end to end.
    pub fn with_gnn(mut self, gnn: &GnnTrainingConfig, mpnn: Mpnn) -> Self {
        self.config.gnn = gnn.clone();
        self.mpnn = mpnn;
        self
    }

    /// The same run naming parts from another table (a user's own vocabulary, embedded with the same sentence
    /// encoder). A table of another dimension than the model's language head is an error naming it.
    pub fn with_names(mut self, names: NameTable) -> Result<Self> {
        let wanted = self.config.gnn.model.lang_dim;
        if names.dim() != wanted {
            return Err(Error::Invalid {
                path: names.path().to_path_buf(),
                problem: format!(
                    "its embeddings have {} dimensions; the model predicts {wanted} (all-MiniLM-L6-v2)",
                    names.dim()
                ),
            });
        }
        self.names = names;
        Ok(self)
    }

    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// Names the parts of `cloud` and decodes its kinematic tree. Clouds larger than the model's point count are
    /// thinned by farthest-point sampling, keeping the capture's floor of points on every part; every point must be finite.
    pub fn decompose(&self, cloud: &PartCloud) -> Result<Decomposition> {
        self.decompose_timed(cloud).map(|(d, _)| d)
    }

    /// [`decompose`](Self::decompose), with the seconds each stage took. The stages are the method's, in the
    /// paper's order: the cloud checked, thinned and normalised; grouped; encoded by the tokenizer into φ; pooled
    /// into ψ per part; read by message passing; decoded into names and a tree.
    pub fn decompose_timed(&self, cloud: &PartCloud) -> Result<(Decomposition, StageTimes)> {
        let mut times = StageTimes::default();
        let mut clock = std::time::Instant::now();
        let input = self.prepare(cloud)?;
        times.prepare = lap(&mut clock);
        // One reading per turn ([`MpnnConfig::turns`](crate::model::mpnn::MpnnConfig::turns)), each stage's
        // time summed over them.
        let mut readings = Vec::new();
        for angle in turn_angles(self.mpnn.turns()) {
            let view = input.turned(angle);
            let grouped = self.group(&view);
            times.grouping += lap(&mut clock);
            let phi = self.encode(&grouped);
            times.encode += lap(&mut clock);
            let psi = self.pool(&view, &grouped, phi);
            times.pooling += lap(&mut clock);
            readings.push((angle, self.read(&view, &psi)?));
            times.message_passing += lap(&mut clock);
        }
        let prediction = self.prediction(&input, average_turned(&readings));
        times.message_passing += lap(&mut clock);
        let decomposition = self.decode(cloud, &input, &prediction);
        times.decode = lap(&mut clock);
        Ok((decomposition, times))
    }

    /// Checks `cloud`, renumbers its labels 0..n in increasing order, thins it to the model's point count as its
    /// training clouds were (every part keeps its floor of points), and normalises it.
    pub fn prepare(&self, cloud: &PartCloud) -> Result<PreparedCloud> {
        let grouping = &self.config.tokenizer.model.grouping;
        let part_labels = validate(cloud, grouping.num_groups.max(grouping.group_size))?;
        let num_parts = part_labels.len();
        let dense: Vec<u32> = cloud
            .labels
            .iter()
            .map(|l| part_labels.partition_point(|p| p < l) as u32)
            .collect();
        let capture = &self.config.parts_data.capture;
        let num_points = capture.num_points;
        let (points, labels) = if cloud.points.len() > num_points && num_points >= num_parts {
            let mut keep = part_seeded_fps(
                &cloud.points,
                &dense,
                num_parts,
                num_points,
                capture.min_part_points,
            );
            // Input order: FPS takes the parts' seeds in label order, and renaming the labels must not change
            // which point the grouping starts from.
            keep.sort_unstable();
            (
                keep.iter().map(|&i| cloud.points[i]).collect::<Vec<_>>(),
                keep.iter().map(|&i| dense[i]).collect::<Vec<_>>(),
            )
        } else {
            (cloud.points.clone(), dense)
        };
        let wide: Vec<[f64; 3]> = points.iter().map(|p| p.map(f64::from)).collect();
        let (points, centre, scale) = normalize_cloud(&wide)
            .ok_or_else(|| invalid("the cloud has no extent: all points coincide".into()))?;
        // A run trained at random or principal headings has no heading of its own to read a scan at: it reads
        // every scan at its principal one, so that one scan at any heading gets the same answer, turned with it.
        let (points, heading) = if capture.reads_at_principal_heading() {
            let heading = principal_heading(&points);
            (turn_about_z(&points, -heading), heading)
        } else {
            (points, 0.0)
        };
        Ok(PreparedCloud {
            points,
            labels,
            part_labels,
            centre,
            scale,
            heading,
        })
    }

    /// Point-BERT's grouping: FPS centres, their kNN groups and the centres' neighbour graph.
    pub fn group(&self, input: &PreparedCloud) -> GroupedCloud {
        let model = &self.config.tokenizer.model;
        GroupedCloud::new(
            input.points.clone(),
            input.labels.clone(),
            &model.grouping,
            model.neighbours(),
            self.config.tokenizer.seed,
        )
    }

    /// The frozen tokenizer's encoder: φ, [G, token_dim].
    pub fn encode(&self, grouped: &GroupedCloud) -> Tensor<2> {
        let (phi, _) = self.tokenizer.encode_with(
            &grouped_tensors(std::slice::from_ref(grouped), &self.device),
            Some(&self.logits_rows),
        );
        let _ = self.device.flush();
        let [_, g, token_dim] = phi.dims();
        phi.reshape([g, token_dim])
    }

    /// Chamfer-softmax pooling of φ into ψ, one row of `token_dim` per part, flat.
    pub fn pool(&self, input: &PreparedCloud, grouped: &GroupedCloud, phi: Tensor<2>) -> Vec<f32> {
        let (_, psi) = self.pooling.forward_host(
            &input.points,
            &input.labels,
            &grouped.grouping,
            input.num_parts(),
            phi,
        );
        host(psi)
    }

    /// The message-passing network on the complete candidate graph of the parts, fed ψ and the cloud's
    /// features: each part's language embedding and each ordered pair's joint vector.
    pub fn message_passing(&self, input: &PreparedCloud, psi: &[f32]) -> Result<Prediction> {
        Ok(self.prediction(input, self.read(input, psi)?))
    }

    /// [`message_passing`](Self::message_passing)'s network output as it stands: logits, states and the axis
    /// head's rows, in the candidate pairs' order, nothing yet read off the parts.
    pub fn read(&self, input: &PreparedCloud, psi: &[f32]) -> Result<ObjectPrediction> {
        let (points, labels, num_parts) = (&input.points, &input.labels, input.num_parts());
        let wanted = Features::of(&self.config.gnn.model).map_err(invalid)?;
        let (features, pair_features) = cloud_features(points, labels, num_parts, psi, wanted);
        let dim = features.len() / num_parts;
        let pairs = candidate_pairs(num_parts);
        let edges = pairs.len();
        let edge_index: Vec<i64> = pairs
            .iter()
            .map(|p| p[0] as i64)
            .chain(pairs.iter().map(|p| p[1] as i64))
            .collect();
        let pair_tensor = (!pair_features.is_empty()).then(|| {
            Tensor::from_data(
                TensorData::new(pair_features, [edges, PAIR_GEOMETRY_DIM]),
                &self.device,
            )
        });
        let out = self.mpnn.forward_with_pairs(
            Tensor::from_data(TensorData::new(features, [num_parts, dim]), &self.device),
            Tensor::from_data(TensorData::new(edge_index, [2, edges]), &self.device),
            pair_tensor,
        );
        let axis = out.joint_axis.map(host).unwrap_or_default();
        Ok(ObjectPrediction::from_rows(
            host(out.lang),
            &host(out.chi),
            &axis,
        ))
    }

    /// A reading of `input` as probabilities, with the axes read off the parts where the model snaps them.
    pub fn prediction(&self, input: &PreparedCloud, reading: ObjectPrediction) -> Prediction {
        let num_parts = input.num_parts();
        let pairs = candidate_pairs(num_parts);
        let mut joint_axis = reading.joint_axis;
        if self.mpnn.snaps_axes() {
            snap_joint_axes(
                &mut joint_axis,
                &pairs,
                &input.points,
                &input.labels,
                num_parts,
            );
        }
        Prediction {
            lang: reading.lang,
            confidence: reading.conf_logit.iter().map(|&x| sigmoid(x)).collect(),
            type_probs: reading
                .type_logits
                .iter()
                .flat_map(|&[p, r]| {
                    let top = p.max(r);
                    let (ep, er) = ((p - top).exp(), (r - top).exp());
                    [ep / (ep + er), er / (ep + er)]
                })
                .collect(),
            states: reading.states.into_iter().flatten().collect(),
            joint_axis,
            pairs,
        }
    }

    /// Names each part by the name table's entry nearest its embedding, and decodes the joints as the maximum
    /// spanning arborescence of the confidences, each with its most probable type and that type's state.
    pub fn decode(
        &self,
        cloud: &PartCloud,
        input: &PreparedCloud,
        prediction: &Prediction,
    ) -> Decomposition {
        let (part_labels, num_parts) = (&input.part_labels, input.num_parts());
        let lang_dim = self.names.dim();
        let parts = (0..num_parts)
            .map(|k| {
                let embedding = prediction.lang[k * lang_dim..(k + 1) * lang_dim].to_vec();
                let (name, name_similarity) = self.names.nearest(&embedding);
                Part {
                    label: part_labels[k],
                    embedding,
                    name: name.to_string(),
                    name_similarity,
                }
            })
            .collect();
        let parents = decode_parents(num_parts, &prediction.pairs, &prediction.confidence);
        // Only the decoded hinges are read off their parts: every pair's would cost N² cross-sections.
        let hinges = self
            .mpnn
            .snaps_pivots()
            .then(|| points_by_part(&input.points, &input.labels, num_parts));
        let mut joints = Vec::new();
        let mut root = None;
        for (child, parent) in parents.iter().enumerate() {
            let Some(parent) = *parent else {
                root = Some(part_labels[child]);
                continue;
            };
            let e = crate::graph::pair_index(num_parts, parent, child);
            let hinge = hinges
                .as_ref()
                .map(|parts| [&parts[parent][..], &parts[child][..]]);
            joints.push(prediction.joint(
                e,
                [part_labels[parent], part_labels[child]],
                hinge,
                cloud,
                input,
            ));
        }
        Decomposition {
            parts,
            joints,
            root,
        }
    }
}

/// A cloud ready for the tokenizer: thinned, normalised, labels renumbered 0..n.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedCloud {
    pub points: Vec<[f32; 3]>,
    /// Dense labels: index into `part_labels`.
    pub labels: Vec<u32>,
    /// The input's labels, in increasing order.
    pub part_labels: Vec<u32>,
    /// The input-frame centre and the input units per cloud unit: an input point is `centre + scale · Rz(heading)
    /// · p`.
    pub centre: [f64; 3],
    pub scale: f64,
    /// Radians about z the input was turned back by (0 unless the run was trained at random headings).
    pub heading: f64,
}

impl PreparedCloud {
    /// A direction of the prepared cloud's frame in the input's.
    pub fn to_input_direction(&self, v: [f32; 3]) -> [f32; 3] {
        turn_vector(v, self.heading)
    }

    /// A point of the prepared cloud's frame in the input's.
    pub fn to_input_point(&self, p: [f32; 3]) -> [f32; 3] {
        let q = turn_vector(p, self.heading);
        std::array::from_fn(|a| (self.centre[a] + self.scale * f64::from(q[a])) as f32)
    }
}

impl PreparedCloud {
    pub fn num_parts(&self) -> usize {
        self.part_labels.len()
    }

    /// The same cloud turned by `angle` about z, for another reading of it ([`crate::eval::turns`]).
    pub fn turned(&self, angle: f64) -> Self {
        let mut turned = self.clone();
        if angle != 0.0 {
            turned.points = turn_about_z(&self.points, angle);
        }
        turned
    }
}

/// What message passing predicts, on the host: per part a language embedding, per ordered pair of
/// `pairs` a confidence, two type probabilities (prismatic, revolute) and two states.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// [num_parts · lang_dim].
    pub lang: Vec<f32>,
    pub confidence: Vec<f32>,
    pub type_probs: Vec<f32>,
    pub states: Vec<f32>,
    /// Per pair, the joint axis head's answer in the normalised cloud's frame; empty without the head.
    pub joint_axis: Vec<JointAxis>,
    pub pairs: Vec<[u32; 2]>,
}

impl Prediction {
    /// Pair `e`, from `parent` to `child` (input labels), as a joint: its more probable type, that type's state,
    /// its axis and pivot carried back to the input's frame, and the state as a value within the range `cloud`
    /// declares or else the predicted one. With `hinge`, the parent's and the child's points, a revolute
    /// joint's pivot is read off the child's cross-section ([`hinge_pivot`]).
    fn joint(
        &self,
        e: usize,
        [parent, child]: [u32; 2],
        hinge: Option<[&[[f32; 3]]; 2]>,
        cloud: &PartCloud,
        input: &PreparedCloud,
    ) -> Joint {
        let [p, r] = [self.type_probs[2 * e], self.type_probs[2 * e + 1]];
        let (joint_type, type_probability) = if r > p {
            (JointType::Revolute, r)
        } else {
            (JointType::Prismatic, p)
        };
        let state = self.states[2 * e + joint_type as usize];
        let head = self.joint_axis.get(e);
        let scale = input.scale as f32;
        let declared = cloud
            .ranges
            .iter()
            .find(|(a, b, _)| *a == parent && *b == child)
            .map(|(_, _, range)| *range);
        let predicted = head.map(|h| {
            let span = h.span.max(0.0);
            match joint_type {
                JointType::Revolute => [0.0, span],
                JointType::Prismatic => [0.0, span * scale],
            }
        });
        let range = declared.or(predicted);
        let pivot = head
            .filter(|_| joint_type == JointType::Revolute)
            .map(|h| match hinge {
                Some([parent, child]) => hinge_pivot(h.axis, h.pivot, parent, child),
                None => h.pivot,
            })
            .map(|p| input.to_input_point(p));
        Joint {
            parent,
            child,
            confidence: self.confidence[e],
            joint_type,
            type_probability,
            state,
            range,
            value: range.map(|[lower, upper]| lower + state * (upper - lower)),
            axis: head.map(|h| input.to_input_direction(h.axis)),
            pivot,
        }
    }
}

/// Seconds since `clock`, which restarts.
fn lap(clock: &mut std::time::Instant) -> f64 {
    let seconds = clock.elapsed().as_secs_f64();
    *clock = std::time::Instant::now();
    seconds
}

fn invalid(problem: String) -> Error {
    Error::Invalid {
        path: Path::new("<PartCloud>").to_path_buf(),
        problem,
    }
}

/// The distinct labels of `cloud` in increasing order, once its points and labels are checked: as many of each,
/// every point finite, at least `needed` points and at least two parts.
fn validate(cloud: &PartCloud, needed: usize) -> Result<Vec<u32>> {
    if cloud.points.len() != cloud.labels.len() {
        return Err(invalid(format!(
            "{} points but {} labels",
            cloud.points.len(),
            cloud.labels.len()
        )));
    }
    if let Some(i) = cloud
        .points
        .iter()
        .position(|p| p.iter().any(|v| !v.is_finite()))
    {
        return Err(invalid(format!(
            "point {i} is not finite: {:?}",
            cloud.points[i]
        )));
    }
    if cloud.points.len() < needed {
        return Err(invalid(format!(
            "{} points; the tokenizer needs at least {needed}",
            cloud.points.len()
        )));
    }
    let mut part_labels = cloud.labels.clone();
    part_labels.sort_unstable();
    part_labels.dedup();
    let num_parts = part_labels.len();
    if num_parts < 2 {
        return Err(invalid(format!(
            "{num_parts} part label(s); the part graph needs at least 2 parts"
        )));
    }
    Ok(part_labels)
}

/// Seconds per stage of one [`Decomposer::decompose_timed`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Checks, farthest-point thinning and normalisation.
    pub prepare: f64,
    /// FPS centres, kNN groups and the centres' neighbour graph.
    pub grouping: f64,
    /// The frozen tokenizer: φ per group.
    pub encode: f64,
    /// Chamfer pooling to ψ per part.
    pub pooling: f64,
    /// Node and pair features and the message-passing network.
    pub message_passing: f64,
    /// Names, the arborescence and the joints.
    pub decode: f64,
}

impl StageTimes {
    pub fn total(&self) -> f64 {
        self.prepare
            + self.grouping
            + self.encode
            + self.pooling
            + self.message_passing
            + self.decode
    }
}

fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec_as().unwrap_or_default()
}
