//! The decomposition as `decompose --json` writes it and as its stdout table shows it, under the scan's own
//! labels and in the scan's own frame.

use nalgebra::{Matrix3, Vector3};

use crate::decomposer::Decomposition;
use crate::graph::JointType;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartJson {
    pub label: i64,
    pub name: String,
    pub name_similarity: f32,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointJson {
    pub parent: i64,
    pub child: i64,
    /// `revolute` or `prismatic`.
    #[serde(rename = "type")]
    pub joint_type: String,
    pub confidence: f32,
    /// In [0, 1] within the range.
    pub state: f32,
    /// Radians or scan units from the closed configuration (or within the declared range).
    pub value: Option<f32>,
    pub axis: Option<[f32; 3]>,
    /// A point on a revolute joint's axis; `null` for a prismatic one.
    pub pivot: Option<[f32; 3]>,
}

/// The `--json` document.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecompositionJson {
    pub root: Option<i64>,
    pub parts: Vec<PartJson>,
    pub joints: Vec<JointJson>,
}

impl DecompositionJson {
    /// `label_of` maps the decomposer's labels to the scan's; `to_scan` turns the decomposer's frame into the
    /// scan's (the inverse of the `--up` turn).
    pub fn new(
        decomposition: &Decomposition,
        label_of: impl Fn(u32) -> i64,
        to_scan: &Matrix3<f64>,
    ) -> Self {
        let turn = |v: [f32; 3]| {
            let w = to_scan * Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            [w.x as f32, w.y as f32, w.z as f32]
        };
        Self {
            root: decomposition.root.map(&label_of),
            parts: decomposition
                .parts
                .iter()
                .map(|p| PartJson {
                    label: label_of(p.label),
                    name: p.name.clone(),
                    name_similarity: p.name_similarity,
                })
                .collect(),
            joints: decomposition
                .joints
                .iter()
                .map(|j| JointJson {
                    parent: label_of(j.parent),
                    child: label_of(j.child),
                    joint_type: match j.joint_type {
                        JointType::Revolute => "revolute",
                        JointType::Prismatic => "prismatic",
                    }
                    .into(),
                    confidence: j.confidence,
                    state: j.state,
                    value: j.value,
                    axis: j.axis.map(turn),
                    pivot: j.pivot.map(turn),
                })
                .collect(),
        }
    }
}

/// The parts and joints as two plain-text tables.
pub fn joints_table(json: &DecompositionJson) -> String {
    let mut out = String::from("part     name                     similarity\n");
    for p in &json.parts {
        let root = if Some(p.label) == json.root {
            "  (root)"
        } else {
            ""
        };
        out.push_str(&format!(
            "{:<8} {:<24} {:>10.3}{root}\n",
            p.label, p.name, p.name_similarity
        ));
    }
    out.push_str(
        "\nparent   child    type        conf   state  value      axis                      pivot\n",
    );
    let vector = |v: Option<[f32; 3]>| {
        v.map_or_else(
            || "–".to_string(),
            |v| format!("({:+.3}, {:+.3}, {:+.3})", v[0], v[1], v[2]),
        )
    };
    for j in &json.joints {
        let value = j.value.map_or_else(
            || "–".to_string(),
            |v| match j.joint_type.as_str() {
                "revolute" => format!("{:.1}°", v.to_degrees()),
                _ => format!("{v:.3}"),
            },
        );
        out.push_str(&format!(
            "{:<8} {:<8} {:<10} {:>6.3} {:>6.3}  {:<10} {:<25} {}\n",
            j.parent,
            j.child,
            j.joint_type,
            j.confidence,
            j.state,
            value,
            vector(j.axis),
            vector(j.pivot)
        ));
    }
    out
}
