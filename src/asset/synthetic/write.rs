//! Writing many synthetic objects with a progress bar.

use std::path::Path;

use super::{Category, generate};
use crate::error::Result;
use crate::progress::bar;

/// Writes `instances` objects of each category under `out`, skipping those already whole (a rerun resumes).
/// Returns the number of objects now present for these arguments.
pub fn write_dataset(
    out: &Path,
    categories: &[Category],
    instances: usize,
    seed: u64,
) -> Result<usize> {
    let total = categories.len() * instances;
    let progress = bar(total as u64, "objects");
    for &category in categories {
        for index in 0..instances {
            generate(category, index, seed).write(out)?;
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    Ok(total)
}
