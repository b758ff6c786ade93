//! `generate`: synthetic articulated objects in the PartNet-Mobility folder format.

use std::path::PathBuf;

use anyhow::{Result, bail};
use artigraph::asset::synthetic::{Category, instance_id, write_dataset};
use artigraph::cloud::{CaptureConfig, SurfaceModel, rest_state};
use artigraph::export::{GalleryPanel, draw_gallery};
use clap::Parser;
use rand::SeedableRng;
use rand::rngs::StdRng;

#[derive(Parser)]
#[command(
    about = "Write synthetic articulated objects as <out>/<id>/{mobility.urdf, semantics.txt, meta.json, textured_objs/}"
)]
struct Args {
    /// Output folder.
    #[arg(long, default_value = "datasets/synthetic")]
    out: PathBuf,
    /// Comma-separated categories (storage_furniture, table, door, laptop, eyeglasses, trash_can, microwave, oven,
    /// box, bucket, … : `generate --categories list` names them all), or `all`.
    #[arg(long, default_value = "all", value_delimiter = ',')]
    categories: Vec<String>,
    /// Instances per category.
    #[arg(long, default_value_t = 100)]
    instances: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also draw the first instance of each category, as the model sees it (1024 points at rest, coloured by
    /// part), into this PNG.
    #[arg(long)]
    gallery: Option<PathBuf>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut categories = Vec::new();
    if args.categories.iter().any(|c| c == "list") {
        for c in Category::ALL {
            println!("{}", c.name());
        }
        return Ok(());
    }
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
    if let Some(path) = &args.gallery {
        if args.instances == 0 {
            bail!("--gallery draws instance 0 of each category: --instances must be at least 1");
        }
        let mut panels = Vec::new();
        for &category in &categories {
            let dir = args.out.join(instance_id(category, 0, args.seed));
            let model = SurfaceModel::load(&dir)?;
            let mut rng = StdRng::seed_from_u64(args.seed);
            let q = rest_state(&model.object);
            let cloud = model.capture(&q, &CaptureConfig::new(), &mut rng)?;
            panels.push(GalleryPanel {
                title: format!("{category} ({} parts)", model.parts.parts.len()),
                points: cloud.points,
                labels: cloud.labels,
            });
        }
        draw_gallery(&panels, 6, path)?;
        println!("{}", path.display());
    }
    Ok(())
}
