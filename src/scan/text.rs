//! Text scans: one point per line, `x y z label`, separated by spaces, tabs or commas; blank lines and lines
//! starting with `#` are skipped.

use std::path::Path;

use super::invalid;
use crate::error::Result;

type Points = (Vec<[f64; 3]>, Vec<i64>);

pub fn read(path: &Path, bytes: &[u8]) -> Result<Points> {
    let text = std::str::from_utf8(bytes).map_err(|_| {
        invalid(
            path,
            "neither a PLY file (no `ply` first line) nor text lines `x y z label`",
        )
    })?;
    let mut points = Vec::new();
    let mut labels = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty())
            .collect();
        let bad = |what: &str| invalid(path, &format!("line {}: {what}: `{line}`", n + 1));
        if fields.len() != 4 {
            return Err(bad(&format!("{} fields, not `x y z label`", fields.len())));
        }
        let mut p = [0f64; 3];
        for (slot, field) in p.iter_mut().zip(&fields) {
            *slot = field
                .parse()
                .map_err(|_| bad("a coordinate is not a number"))?;
        }
        let label = fields[3]
            .parse::<i64>()
            .map_err(|_| bad("the label is not an integer"))?;
        points.push(p);
        labels.push(label);
    }
    Ok((points, labels))
}
