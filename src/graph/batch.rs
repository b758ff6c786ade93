//! Batching variable-size graphs the way PyG's `Batch.from_data_list` does: nodes, edges and points of all
//! graphs are concatenated, `edge_index` and point labels are offset by each graph's first node, and `batch`
//! maps every node to its graph.

use std::sync::Arc;

use burn::data::dataloader::batcher::Batcher;
use burn::prelude::*;

use super::names::NameTable;
use super::sample::{GraphSample, JointType};

/// A batch of graph samples on one device.
#[derive(Debug, Clone)]
pub struct GraphBatch {
    pub num_graphs: usize,
    /// [total_points, 3]: every graph's cloud, concatenated.
    pub points: Tensor<2>,
    /// [total_points]: the graph of each point.
    pub point_batch: Tensor<1, Int>,
    /// [total_points]: the node (global index) each point's part label names.
    pub point_node: Tensor<1, Int>,
    /// [num_nodes]: the graph of each node.
    pub batch: Tensor<1, Int>,
    /// [2, num_edges]: rows of source (candidate parent) and target (candidate child) nodes.
    pub edge_index: Tensor<2, Int>,
    /// [num_nodes, name_dim]: X^{p_i}.
    pub lang_target: Tensor<2>,
    /// [num_nodes]: each node's row in the name table, for nearest-name accuracy.
    pub name_index: Tensor<1, Int>,
    /// [num_edges]: c'.
    pub conf_target: Tensor<1>,
    /// [num_edges]: 0 prismatic, 1 revolute; 0 where `type_mask` is 0.
    pub type_target: Tensor<1, Int>,
    /// [num_edges]: 1 where the pair has a joint type.
    pub type_mask: Tensor<1>,
    /// [num_edges]: θ' in [0, 1]; 0 where `state_mask` is 0.
    pub state_target: Tensor<1>,
    /// [num_edges]: 1 where the pair has a type and a finite range.
    pub state_mask: Tensor<1>,
    /// [num_edges, 2]: joint range (lower, upper); zeros where `state_mask` is 0.
    pub range: Tensor<2>,
    /// [num_edges, 3]: the joint's unit axis in the cloud's frame; zeros where `type_mask` is 0.
    pub axis_target: Tensor<2>,
    /// [num_edges, 3]: a point on a revolute joint's axis, in cloud units; zeros where `pivot_mask` is 0.
    pub pivot_target: Tensor<2>,
    /// [num_edges]: 1 on revolute joints, whose axis line the pivot must lie on.
    pub pivot_mask: Tensor<1>,
    /// [num_edges]: the range's span in radians (revolute) or cloud units (prismatic); 0 where `state_mask`
    /// is 0.
    pub span_target: Tensor<1>,
    /// [num_graphs]: object units per cloud unit.
    pub scale: Tensor<1>,
    /// [num_graphs + 1]: the first node of each graph, then the total (PyG's `ptr`).
    pub node_ptr: Vec<usize>,
    /// What each metric of the batch averages over, known on the host.
    pub counts: BatchCounts,
}

/// How many nodes, pairs, typed joints and joints with a revolute or prismatic state a batch holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BatchCounts {
    pub nodes: usize,
    pub edges: usize,
    pub typed: usize,
    pub revolute: usize,
    pub prismatic: usize,
}

/// Builds [`GraphBatch`]es; holds the name table that turns name indices into target embeddings.
#[derive(Debug, Clone)]
pub struct GraphBatcher {
    table: Arc<NameTable>,
}

impl GraphBatcher {
    pub fn new(table: Arc<NameTable>) -> Self {
        Self { table }
    }
}

impl Batcher<GraphSample, GraphBatch> for GraphBatcher {
    fn batch(&self, items: Vec<GraphSample>, device: &Device) -> GraphBatch {
        let num_nodes: usize = items.iter().map(|s| s.num_nodes).sum();
        let num_edges: usize = items.iter().map(|s| s.num_edges()).sum();
        let num_points: usize = items.iter().map(|s| s.points.len()).sum();
        let dim = self.table.dim();

        let mut points: Vec<f32> = Vec::with_capacity(num_points * 3);
        let mut point_batch = Vec::with_capacity(num_points);
        let mut point_node = Vec::with_capacity(num_points);
        let mut batch = Vec::with_capacity(num_nodes);
        let mut name_index = Vec::with_capacity(num_nodes);
        let mut lang = Vec::with_capacity(num_nodes * dim);
        let mut sources = Vec::with_capacity(num_edges);
        let mut targets = Vec::with_capacity(num_edges);
        let mut conf = Vec::with_capacity(num_edges);
        let mut type_target = Vec::with_capacity(num_edges);
        let mut type_mask = Vec::with_capacity(num_edges);
        let mut state = Vec::with_capacity(num_edges);
        let mut state_mask = Vec::with_capacity(num_edges);
        let mut range = Vec::with_capacity(num_edges * 2);
        let mut axis = Vec::with_capacity(num_edges * 3);
        let mut pivot = Vec::with_capacity(num_edges * 3);
        let mut pivot_mask = Vec::with_capacity(num_edges);
        let mut span = Vec::with_capacity(num_edges);
        let mut scale = Vec::with_capacity(items.len());
        let mut node_ptr = Vec::with_capacity(items.len() + 1);

        let mut counts = BatchCounts {
            nodes: num_nodes,
            edges: num_edges,
            ..BatchCounts::default()
        };
        let mut offset = 0usize;
        for (g, sample) in items.iter().enumerate() {
            node_ptr.push(offset);
            points.extend(sample.points.iter().flatten());
            point_batch.extend(std::iter::repeat_n(g as i64, sample.points.len()));
            point_node.extend(sample.labels.iter().map(|&l| (offset + l as usize) as i64));
            batch.extend(std::iter::repeat_n(g as i64, sample.num_nodes));
            for &i in &sample.node_name_index {
                name_index.push(i as i64);
                lang.extend_from_slice(self.table.embedding(i));
            }
            for (&[s, t], e) in sample.edge_index.iter().zip(&sample.edges) {
                sources.push((offset + s as usize) as i64);
                targets.push((offset + t as usize) as i64);
                conf.push(if e.connected { 1.0f32 } else { 0.0 });
                type_target.push(e.joint_type.map_or(0, |t| t as i64));
                type_mask.push(if e.joint_type.is_some() { 1.0f32 } else { 0.0 });
                let has_state = e.joint_type.is_some() && e.state.is_some();
                state.push(if has_state {
                    e.state.unwrap_or(0.0)
                } else {
                    0.0
                });
                state_mask.push(if has_state { 1.0f32 } else { 0.0 });
                counts.typed += usize::from(e.joint_type.is_some());
                match e.joint_type.filter(|_| has_state) {
                    Some(JointType::Revolute) => counts.revolute += 1,
                    Some(JointType::Prismatic) => counts.prismatic += 1,
                    None => {}
                }
                range.extend(e.range.filter(|_| has_state).unwrap_or([0.0, 0.0]));
                axis.extend(
                    e.axis
                        .filter(|_| e.joint_type.is_some())
                        .unwrap_or([0.0; 3]),
                );
                let revolute = e.joint_type == Some(JointType::Revolute) && e.pivot.is_some();
                pivot.extend(e.pivot.filter(|_| revolute).unwrap_or([0.0; 3]));
                pivot_mask.push(if revolute { 1.0f32 } else { 0.0 });
                span.push(match (e.joint_type, e.range.filter(|_| has_state)) {
                    (Some(JointType::Revolute), Some([lower, upper])) => upper - lower,
                    (Some(JointType::Prismatic), Some([lower, upper])) => {
                        (upper - lower) / sample.scale
                    }
                    _ => 0.0,
                });
            }
            scale.push(sample.scale);
            offset += sample.num_nodes;
        }
        node_ptr.push(offset);
        sources.extend(targets);

        let float1 = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [num_edges]), device);
        GraphBatch {
            num_graphs: items.len(),
            points: Tensor::from_data(TensorData::new(points, [num_points, 3]), device),
            point_batch: Tensor::from_data(TensorData::new(point_batch, [num_points]), device),
            point_node: Tensor::from_data(TensorData::new(point_node, [num_points]), device),
            batch: Tensor::from_data(TensorData::new(batch, [num_nodes]), device),
            edge_index: Tensor::from_data(TensorData::new(sources, [2, num_edges]), device),
            lang_target: Tensor::from_data(TensorData::new(lang, [num_nodes, dim]), device),
            name_index: Tensor::from_data(TensorData::new(name_index, [num_nodes]), device),
            conf_target: float1(conf),
            type_target: Tensor::from_data(TensorData::new(type_target, [num_edges]), device),
            type_mask: float1(type_mask),
            state_target: float1(state),
            state_mask: float1(state_mask),
            range: Tensor::from_data(TensorData::new(range, [num_edges, 2]), device),
            axis_target: Tensor::from_data(TensorData::new(axis, [num_edges, 3]), device),
            pivot_target: Tensor::from_data(TensorData::new(pivot, [num_edges, 3]), device),
            pivot_mask: float1(pivot_mask),
            span_target: float1(span),
            scale: Tensor::from_data(TensorData::new(scale, [items.len()]), device),
            node_ptr,
            counts,
        }
    }
}
