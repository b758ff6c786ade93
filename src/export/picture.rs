//! A decomposition as a picture: the points coloured by part, each joint's axis drawn through its pivot, and
//! the part names, seen from two sides.

use std::path::Path;

use plotters::prelude::*;

use crate::decomposer::{Decomposition, PartCloud};
use crate::error::Error;
use crate::fonts::{font_registered, temp_png};
use crate::graph::JointType;

const PANEL: u32 = 600;
/// Points drawn at most; a larger cloud is thinned evenly.
const MAX_POINTS: usize = 20_000;
/// The two viewpoints: azimuth and elevation in degrees.
const VIEWS: [(f64, f64); 2] = [(-60.0, 25.0), (120.0, 25.0)];

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// An orthographic view: screen right, screen up, and the direction toward the viewer.
struct View {
    right: [f64; 3],
    up: [f64; 3],
    toward: [f64; 3],
}

impl View {
    fn new(azimuth: f64, elevation: f64) -> Self {
        let (a, e) = (azimuth.to_radians(), elevation.to_radians());
        Self {
            right: [-a.sin(), a.cos(), 0.0],
            up: [-e.sin() * a.cos(), -e.sin() * a.sin(), e.cos()],
            toward: [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()],
        }
    }

    fn project(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let dot = |v: &[f64; 3]| v[0] * p[0] + v[1] * p[1] + v[2] * p[2];
        (dot(&self.right), dot(&self.up), dot(&self.toward))
    }
}

/// Writes a 1200 × 600 PNG of `decomposition` over `cloud` (z up) to `path`, naming parts by `label_of` (the
/// scan's own labels) and their names.
pub fn draw_decomposition(
    decomposition: &Decomposition,
    cloud: &PartCloud,
    path: &Path,
    label_of: impl Fn(u32) -> i64,
) -> crate::Result<()> {
    let err = |e: &dyn std::fmt::Display| Error::Invalid {
        path: path.to_path_buf(),
        problem: format!("cannot draw the picture: {e}"),
    };
    let points: Vec<[f64; 3]> = cloud.points.iter().map(|p| p.map(f64::from)).collect();
    let n = points.len().max(1);
    let centre: [f64; 3] =
        std::array::from_fn(|a| points.iter().map(|p| p[a]).sum::<f64>() / n as f64);
    let radius = points
        .iter()
        .map(|p| {
            (0..3)
                .map(|a| (p[a] - centre[a]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(1e-9, f64::max);
    let labels: Vec<u32> = decomposition.parts.iter().map(|p| p.label).collect();
    let colour = |label: u32| PALETTE[labels.iter().position(|&l| l == label).unwrap_or(0) % 10];
    let text = font_registered();
    let tmp = temp_png(path);
    {
        let root = BitMapBackend::new(&tmp, (2 * PANEL, PANEL)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (left, right) = root.split_horizontally(PANEL);
        for (area, &(azimuth, elevation)) in [left, right].iter().zip(&VIEWS) {
            let view = View::new(azimuth, elevation);
            let pixel = |p: [f64; 3]| {
                let q = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
                let (u, v, depth) = view.project(q);
                let s = 0.42 * PANEL as f64 / radius;
                let half = PANEL as f64 / 2.0;
                ((half + s * u) as i32, (half - s * v) as i32, depth)
            };
            // Far points first, so that near ones cover them.
            let step = points.len().div_ceil(MAX_POINTS).max(1);
            let mut drawn: Vec<(i32, i32, f64, u32)> = points
                .iter()
                .zip(&cloud.labels)
                .step_by(step)
                .map(|(&p, &l)| {
                    let (x, y, d) = pixel(p);
                    (x, y, d, l)
                })
                .collect();
            drawn.sort_by(|a, b| a.2.total_cmp(&b.2));
            for (x, y, _, l) in drawn {
                area.draw(&Circle::new((x, y), 2, colour(l).filled()))
                    .map_err(|e| err(&e))?;
            }
            for joint in &decomposition.joints {
                let Some(axis) = joint.axis else { continue };
                let through = joint
                    .pivot
                    .map(|p| p.map(f64::from))
                    .unwrap_or_else(|| part_centroid(cloud, joint.child));
                let length = 0.6 * radius;
                let end =
                    |s: f64| std::array::from_fn(|a| through[a] + s * length * axis[a] as f64);
                let (a, b) = (pixel(end(-1.0)), pixel(end(1.0)));
                let style = match joint.joint_type {
                    JointType::Revolute => BLACK.stroke_width(3),
                    JointType::Prismatic => RGBColor(200, 0, 0).stroke_width(3),
                };
                area.draw(&PathElement::new([(a.0, a.1), (b.0, b.1)], style))
                    .map_err(|e| err(&e))?;
                let (px, py, _) = pixel(through);
                area.draw(&Circle::new((px, py), 5, style.color.filled()))
                    .map_err(|e| err(&e))?;
            }
            if text {
                for part in &decomposition.parts {
                    let (x, y, _) = pixel(part_centroid(cloud, part.label));
                    let label = format!("{} {}", label_of(part.label), part.name);
                    area.draw(&Text::new(label, (x, y), ("sans-serif", 16).into_font()))
                        .map_err(|e| err(&e))?;
                }
                let caption = format!(
                    "azimuth {azimuth:.0}°, elevation {elevation:.0}°; black: revolute axes, red: prismatic"
                );
                area.draw(&Text::new(
                    caption,
                    (10, 10),
                    ("sans-serif", 14).into_font(),
                ))
                .map_err(|e| err(&e))?;
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

fn part_centroid(cloud: &PartCloud, label: u32) -> [f64; 3] {
    let mut sum = [0f64; 3];
    let mut n = 0usize;
    for (p, &l) in cloud.points.iter().zip(&cloud.labels) {
        if l == label {
            for a in 0..3 {
                sum[a] += p[a] as f64;
            }
            n += 1;
        }
    }
    sum.map(|s| s / n.max(1) as f64)
}

/// One panel of [`draw_gallery`]: a title over a labeled cloud.
pub struct GalleryPanel {
    pub title: String,
    pub points: Vec<[f32; 3]>,
    pub labels: Vec<u32>,
}

/// Writes a PNG of `panels` in rows of `columns`, each cloud seen from the front-left and coloured by part
/// label: a look at what the model is trained on.
pub fn draw_gallery(panels: &[GalleryPanel], columns: usize, path: &Path) -> crate::Result<()> {
    const SIDE: u32 = 240;
    let err = |e: &dyn std::fmt::Display| Error::Invalid {
        path: path.to_path_buf(),
        problem: format!("cannot draw the picture: {e}"),
    };
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let text = font_registered();
    let tmp = temp_png(path);
    {
        let size = (columns as u32 * SIDE, rows as u32 * SIDE);
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        // Fronts face −x, so the front-left view looks from −x, −y.
        let view = View::new(-135.0, 25.0);
        for (area, panel) in root.split_evenly((rows, columns)).iter().zip(panels) {
            let n = panel.points.len().max(1) as f64;
            let centre: [f64; 3] =
                std::array::from_fn(|a| panel.points.iter().map(|p| p[a] as f64).sum::<f64>() / n);
            let radius = panel
                .points
                .iter()
                .map(|p| {
                    (0..3)
                        .map(|a| (p[a] as f64 - centre[a]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .fold(1e-9, f64::max);
            let s = 0.4 * SIDE as f64 / radius;
            let mut drawn: Vec<(i32, i32, f64, u32)> = panel
                .points
                .iter()
                .zip(&panel.labels)
                .map(|(p, &l)| {
                    let (u, v, depth) =
                        view.project(std::array::from_fn(|a| p[a] as f64 - centre[a]));
                    let half = SIDE as f64 / 2.0;
                    ((half + s * u) as i32, (half + 8.0 - s * v) as i32, depth, l)
                })
                .collect();
            drawn.sort_by(|a, b| a.2.total_cmp(&b.2));
            for (x, y, _, l) in drawn {
                let colour = PALETTE[l as usize % PALETTE.len()];
                area.draw(&Circle::new((x, y), 1, colour.filled()))
                    .map_err(|e| err(&e))?;
            }
            if text {
                area.draw(&Text::new(
                    panel.title.clone(),
                    (6, 6),
                    ("sans-serif", 14).into_font(),
                ))
                .map_err(|e| err(&e))?;
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
