//! Result tables: Markdown for people, JSON (one object per row) for scripts.

use super::metrics::DecompositionMetrics;

/// One row of a results table.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReportRow {
    /// What the row measured: `T = 3`, `storage_furniture`, a data folder.
    pub label: String,
    /// The Table 3 group, where there is one.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub group: Option<String>,
    /// Objects and graph samples evaluated.
    pub objects: usize,
    pub samples: usize,
    #[serde(flatten)]
    pub metrics: DecompositionMetrics,
}

fn figure(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".to_string()
    }
}

impl From<crate::train::run::CategoryMetrics> for ReportRow {
    fn from(c: crate::train::run::CategoryMetrics) -> Self {
        Self {
            label: c.category,
            group: None,
            objects: c.objects,
            samples: c.samples,
            metrics: c.metrics,
        }
    }
}

/// The paper's Table 1 columns, then edge F1 and tree accuracy, then the axis and pivot errors when a row has
/// them (a model with the joint axis head).
pub fn table1_markdown(first_column: &str, rows: &[ReportRow]) -> String {
    let axes = rows.iter().any(|r| r.metrics.axis_err_deg.is_some());
    let mut out = format!(
        "| {first_column} | lang acc | conf acc | type acc | rev err (°) | pris err (cm) | edge F1 | tree acc |{}\n",
        if axes {
            " axis err (°) | pivot err (cm) |"
        } else {
            ""
        }
    );
    out.push_str("|---|---|---|---|---|---|---|---|");
    out.push_str(if axes { "---|---|\n" } else { "\n" });
    for r in rows {
        let m = &r.metrics;
        let extra = if axes {
            let optional = |v: Option<f64>| figure(v.unwrap_or(f64::NAN), 1);
            format!(
                " {} | {} |",
                optional(m.axis_err_deg),
                optional(m.pivot_err_cm)
            )
        } else {
            String::new()
        };
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |{extra}\n",
            r.label,
            figure(m.lang_acc, 3),
            figure(m.conf_acc, 3),
            figure(m.type_acc, 3),
            figure(m.rev_err_deg, 1),
            figure(m.pris_err_cm, 1),
            figure(m.edge_f1, 3),
            figure(m.tree_acc, 3),
        ));
    }
    out
}

/// The rows as a JSON array.
pub fn rows_json(rows: &[ReportRow]) -> String {
    serde_json::to_string_pretty(rows).unwrap_or_default()
}

/// The `limit` most frequent misread part names as a Markdown table, or nothing when every name was read right.
pub fn confusions_markdown(confusions: &[super::metrics::NameConfusion], limit: usize) -> String {
    if confusions.is_empty() {
        return String::new();
    }
    let mut out = format!(
        "\nmost misread part names ({} of {} ways shown):\n\n| category | part | read as | parts |\n|---|---|---|---|\n",
        confusions.len().min(limit),
        confusions.len()
    );
    for c in confusions.iter().take(limit) {
        out.push_str(&format!(
            "| {} | {} | {} | {} of {} |\n",
            c.category, c.truth, c.read_as, c.parts, c.of
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_print_a_dash_for_figures_with_nothing_to_count() {
        let row = ReportRow {
            label: "T = 1".into(),
            group: Some("single revolute".into()),
            objects: 2,
            samples: 20,
            metrics: DecompositionMetrics {
                lang_acc: 1.0,
                conf_acc: 0.5,
                type_acc: 0.25,
                rev_err_deg: 3.04,
                pris_err_cm: f64::NAN,
                edge_f1: 1.0,
                tree_acc: 1.0,
                axis_err_deg: None,
                pivot_err_cm: None,
            },
        };
        let t1 = table1_markdown("T", std::slice::from_ref(&row));
        assert!(
            t1.ends_with("| T = 1 | 1.000 | 0.500 | 0.250 | 3.0 | – | 1.000 | 1.000 |\n"),
            "{t1}"
        );
        let json: serde_json::Value = serde_json::from_str(&rows_json(&[row])).unwrap();
        assert_eq!(json[0]["label"], "T = 1");
        assert!(json[0]["pris_err_cm"].is_null());
    }
}
