//! `generate`: synthetic articulated objects in the PartNet-Mobility folder format.

use std::path::PathBuf;

use anyhow::{Result, bail};
use artigraph::asset::synthetic::{Category, write_dataset};
use clap::Parser;

#[derive(Parser)]
#[command(
    about = "Write synthetic articulated objects as <out>/<id>/{mobility.urdf, semantics.txt, meta.json, textured_objs/}"
)]
struct Args {
    /// Output folder.
    #[arg(long, default_value = "datasets/synthetic")]
    out: PathBuf,
    /// Comma-separated categories: storage_furniture, table, door, laptop, eyeglasses, trash_can, or `all`.
    #[arg(long, default_value = "all", value_delimiter = ',')]
    categories: Vec<String>,
    /// Instances per category.
    #[arg(long, default_value_t = 100)]
    instances: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut categories = Vec::new();
    for name in &args.categories {
        if name == "all" {
            categories.extend(Category::ALL);
        } else if let Some(c) = Category::parse(name) {
            categories.push(c);
        } else {
            let known: Vec<&str> = Category::ALL.iter().map(|c| c.name()).collect();
            bail!("unknown category `{name}`; known: {}", known.join(", "));
        }
    }
    categories.dedup();
    let start = std::time::Instant::now();
    let n = write_dataset(&args.out, &categories, args.instances, args.seed)?;
    println!(
        "{n} objects in {} ({:.1} s)",
        args.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
