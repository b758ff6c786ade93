//! The paper's metrics, defined once: lang acc, conf acc, type acc, rev err (degrees), pris err (cm), plus
//! edge_f1 and tree_acc on the joints decoded as a maximum spanning arborescence.

use std::collections::BTreeMap;

use super::arborescence::decode_parents;
use crate::cloud::{
    hinge_pivot, joint_axis_candidates, nearest_direction, part_directions, points_by_part,
};
use crate::graph::{GraphSample, JointType, NameTable, pair_index};
use crate::model::edge_update::{CONF, JOINT_VECTOR_DIM, STATE, TYPE};
use crate::model::joint_axis::JOINT_AXIS_DIM;

/// The model's answer for one object, on the host, in the sample's node and pair order.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPrediction {
    /// [num_nodes, name_dim]: predicted name embeddings.
    pub lang: Vec<f32>,
    /// [num_edges]: confidence logits.
    pub conf_logit: Vec<f32>,
    /// [num_edges]: (prismatic, revolute) logits.
    pub type_logits: Vec<[f32; 2]>,
    /// [num_edges]: (prismatic, revolute) states in [0, 1].
    pub states: Vec<[f32; 2]>,
    /// [num_edges]: the joint axis head's answer, or empty for a model without it.
    pub joint_axis: Vec<JointAxis>,
}

impl ObjectPrediction {
    /// From the network's rows for one object: its nodes' name embeddings, its pairs' joint vectors χ
    /// ([`JOINT_VECTOR_DIM`] each) and the joint axis head's rows (none without the head).
    pub fn from_rows(lang: Vec<f32>, chi: &[f32], axis: &[f32]) -> Self {
        let rows = || chi.chunks(JOINT_VECTOR_DIM);
        Self {
            lang,
            conf_logit: rows().map(|r| r[CONF]).collect(),
            type_logits: rows().map(|r| [r[TYPE.start], r[TYPE.start + 1]]).collect(),
            states: rows()
                .map(|r| [r[STATE.start], r[STATE.start + 1]])
                .collect(),
            joint_axis: axis
                .chunks(JOINT_AXIS_DIM)
                .map(JointAxis::from_row)
                .collect(),
        }
    }
}

/// One pair's joint axis, pivot and range span, in the cloud's frame and units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointAxis {
    /// Unit length.
    pub axis: [f32; 3],
    pub pivot: [f32; 3],
    /// Radians (revolute) or cloud units (prismatic).
    pub span: f32,
}

impl JointAxis {
    /// From a row of the head's output ([`crate::model::joint_axis::AXIS`], `PIVOT`, `SPAN`); the axis is
    /// normalised, and a zero axis reads as z.
    pub fn from_row(row: &[f32]) -> Self {
        let a = [row[0], row[1], row[2]];
        let norm = a.iter().map(|v| v * v).sum::<f32>().sqrt();
        let axis = if norm > 1e-12 && norm.is_finite() {
            a.map(|v| v / norm)
        } else {
            [0.0, 0.0, 1.0]
        };
        Self {
            axis,
            pivot: [row[3], row[4], row[5]],
            span: row[6],
        }
    }

    /// The sign-agnostic angle to `truth` (a unit vector), in degrees.
    pub fn axis_error_deg(&self, truth: [f32; 3]) -> f64 {
        let cos: f64 = (0..3).map(|a| self.axis[a] as f64 * truth[a] as f64).sum();
        cos.abs().min(1.0).acos().to_degrees()
    }

    /// The pivot's distance to the line through `point` along `direction` (unit), in cloud units.
    pub fn pivot_distance(&self, point: [f32; 3], direction: [f32; 3]) -> f64 {
        let d: [f64; 3] = std::array::from_fn(|a| (self.pivot[a] - point[a]) as f64);
        let along: f64 = (0..3).map(|a| d[a] * direction[a] as f64).sum();
        (0..3)
            .map(|a| (d[a] - along * direction[a] as f64).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// Every pair's axis in `axes` (in `pairs`' order, (parent, child)) read as the nearest principal direction of
/// its two parts' points or the vertical ([`crate::cloud::joint_axis_candidates`]); pivots and spans unchanged.
pub fn snap_joint_axes(
    axes: &mut [JointAxis],
    pairs: &[[u32; 2]],
    points: &[[f32; 3]],
    labels: &[u32],
    num_parts: usize,
) {
    let directions = part_directions(points, labels, num_parts);
    for (head, &[i, j]) in axes.iter_mut().zip(pairs) {
        let (i, j) = (i as usize, j as usize);
        if i < num_parts && j < num_parts {
            head.axis = nearest_direction(head.axis, joint_axis_candidates(&directions, i, j));
        }
    }
}

/// Every pair's pivot in `axes` read as the corner or edge midpoint of the child's cross-section beside the
/// parent ([`crate::cloud::hinge_pivot`]), about the pair's axis as it stands; axes and spans unchanged.
pub fn snap_hinge_pivots(
    axes: &mut [JointAxis],
    pairs: &[[u32; 2]],
    points: &[[f32; 3]],
    labels: &[u32],
    num_parts: usize,
) {
    let parts = points_by_part(points, labels, num_parts);
    for (head, &[i, j]) in axes.iter_mut().zip(pairs) {
        if let (Some(parent), Some(child)) = (parts.get(i as usize), parts.get(j as usize)) {
            head.pivot = hinge_pivot(head.axis, head.pivot, parent, child);
        }
    }
}

/// Counts over many objects; [`summary`](Self::summary) turns them into the reported figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MetricsAccumulator {
    lang: (usize, usize),
    conf: (usize, usize),
    joint_type: (usize, usize),
    rev_err_deg: (f64, usize),
    pris_err_cm: (f64, usize),
    axis_err_deg: (f64, usize),
    pivot_err_cm: (f64, usize),
    /// True positives, false positives, false negatives of decoded joints.
    edges: (usize, usize, usize),
    trees: (usize, usize),
    /// Parts counted by (category, true name row, read name row), for [`name_confusions`](Self::name_confusions).
    names: BTreeMap<(String, usize, usize), usize>,
}

/// One way a part name was misread: parts of `category` named `truth` that lang acc read as `read_as`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NameConfusion {
    pub category: String,
    pub truth: String,
    pub read_as: String,
    /// Parts so misread, out of `of` parts of that category with that name.
    pub parts: usize,
    pub of: usize,
}

/// The figures of the paper's Table 1, plus edge F1 and exact-tree accuracy.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecompositionMetrics {
    pub lang_acc: f64,
    pub conf_acc: f64,
    pub type_acc: f64,
    pub rev_err_deg: f64,
    pub pris_err_cm: f64,
    pub edge_f1: f64,
    pub tree_acc: f64,
    /// The joint axis head's sign-agnostic axis angle over the true joints, in degrees; absent for a model
    /// without the head (the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis_err_deg: Option<f64>,
    /// The distance of the predicted pivot to the true axis line over the true revolute joints, in cm of
    /// object units (metres for synthetic objects).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pivot_err_cm: Option<f64>,
}

/// The logistic function, for confidence logits read on the host.
pub fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + (-z).exp())
}

fn ratio((hit, total): (usize, usize)) -> f64 {
    if total == 0 {
        f64::NAN
    } else {
        hit as f64 / total as f64
    }
}

fn mean((sum, n): (f64, usize)) -> f64 {
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

impl MetricsAccumulator {
    /// Adds one object: `sample` holds the truth, `prediction` the model's answer.
    pub fn add(&mut self, sample: &GraphSample, prediction: &ObjectPrediction, table: &NameTable) {
        let n = sample.num_nodes;
        let dim = table.dim();
        // lang acc: the nearest (cosine) of the object's own part names must be the part's name.
        let mut candidates = sample.node_name_index.clone();
        candidates.sort_unstable();
        candidates.dedup();
        for (k, &truth) in sample.node_name_index.iter().enumerate() {
            let x = &prediction.lang[k * dim..(k + 1) * dim];
            let (nearest, _) = table.nearest_among(x, Some(&candidates));
            self.lang.0 += usize::from(nearest == truth);
            self.lang.1 += 1;
            *self
                .names
                .entry((sample.category.clone(), truth, nearest))
                .or_default() += 1;
        }
        // conf acc over every ordered pair of real parts, at 0.5.
        for (e, target) in sample.edges.iter().enumerate() {
            let predicted = sigmoid(prediction.conf_logit[e]) > 0.5;
            self.conf.0 += usize::from(predicted == target.connected);
            self.conf.1 += 1;
        }
        // Type and state on the true joints.
        for (e, target) in sample.edges.iter().enumerate() {
            let Some(truth) = target.joint_type else {
                continue;
            };
            let [p, r] = prediction.type_logits[e];
            let predicted = if r > p {
                JointType::Revolute
            } else {
                JointType::Prismatic
            };
            self.joint_type.0 += usize::from(predicted == truth);
            self.joint_type.1 += 1;
            if let (Some(head), Some(axis)) = (prediction.joint_axis.get(e), target.axis) {
                self.axis_err_deg.0 += head.axis_error_deg(axis);
                self.axis_err_deg.1 += 1;
                if let (JointType::Revolute, Some(pivot)) = (truth, target.pivot) {
                    let distance = head.pivot_distance(pivot, axis) * sample.scale as f64;
                    self.pivot_err_cm.0 += distance * 100.0;
                    self.pivot_err_cm.1 += 1;
                }
            }
            if let (Some(state), Some([lower, upper])) = (target.state, target.range) {
                let span = (upper - lower) as f64;
                let error = (prediction.states[e][truth as usize] - state).abs() as f64 * span;
                match truth {
                    JointType::Revolute => {
                        self.rev_err_deg.0 += error.to_degrees();
                        self.rev_err_deg.1 += 1;
                    }
                    JointType::Prismatic => {
                        self.pris_err_cm.0 += error * 100.0;
                        self.pris_err_cm.1 += 1;
                    }
                }
            }
        }
        // Joints decoded as the maximum spanning arborescence of the confidences.
        let confidence: Vec<f32> = prediction.conf_logit.iter().map(|&z| sigmoid(z)).collect();
        let parents = decode_parents(n, &sample.edge_index, &confidence);
        let (mut tp, mut fp) = (0, 0);
        for (j, parent) in parents.iter().enumerate() {
            if let Some(i) = *parent {
                if sample.edges[pair_index(n, i, j)].connected {
                    tp += 1;
                } else {
                    fp += 1;
                }
            }
        }
        let truths = sample.edges.iter().filter(|e| e.connected).count();
        let fn_ = truths - tp;
        self.edges.0 += tp;
        self.edges.1 += fp;
        self.edges.2 += fn_;
        self.trees.0 += usize::from(fp == 0 && fn_ == 0);
        self.trees.1 += 1;
    }

    /// Every misreading lang acc counted, the most frequent first (ties by category and names), so that a
    /// shortfall in names can be traced to the parts that cause it.
    pub fn name_confusions(&self, table: &NameTable) -> Vec<NameConfusion> {
        let mut totals: BTreeMap<(&str, usize), usize> = BTreeMap::new();
        for ((category, truth, _), &n) in &self.names {
            *totals.entry((category, *truth)).or_default() += n;
        }
        let name = |row: usize| table.names().get(row).cloned().unwrap_or_default();
        let mut confusions: Vec<NameConfusion> = self
            .names
            .iter()
            .filter(|((_, truth, read), _)| truth != read)
            .map(|((category, truth, read), &parts)| NameConfusion {
                category: category.clone(),
                truth: name(*truth),
                read_as: name(*read),
                parts,
                of: totals[&(category.as_str(), *truth)],
            })
            .collect();
        confusions.sort_by_key(|c| std::cmp::Reverse(c.parts));
        confusions
    }

    /// The figures; a figure with nothing to count (no revolute joint, say) is NaN.
    pub fn summary(&self) -> DecompositionMetrics {
        let (tp, fp, fn_) = self.edges;
        let f1 = if tp + fp + fn_ == 0 {
            1.0
        } else {
            2.0 * tp as f64 / (2 * tp + fp + fn_) as f64
        };
        DecompositionMetrics {
            lang_acc: ratio(self.lang),
            conf_acc: ratio(self.conf),
            type_acc: ratio(self.joint_type),
            rev_err_deg: mean(self.rev_err_deg),
            pris_err_cm: mean(self.pris_err_cm),
            edge_f1: f1,
            tree_acc: ratio(self.trees),
            axis_err_deg: (self.axis_err_deg.1 > 0).then(|| mean(self.axis_err_deg)),
            pivot_err_cm: (self.pivot_err_cm.1 > 0).then(|| mean(self.pivot_err_cm)),
        }
    }
}
