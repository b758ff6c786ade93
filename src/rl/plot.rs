//! Reward curves as a PNG, like the paper's Figure E.2: one line per run, coloured by setting.

use std::path::Path;

use plotters::prelude::*;

use crate::error::Error;
use crate::fonts::{font_registered, temp_png};

/// One line: its label, its colour group (0, 1 or 2: a hue per setting), and (episode, mean reward) points.
pub struct Curve {
    pub label: String,
    pub group: usize,
    pub points: Vec<(f64, f64)>,
}

/// Draws `curves` into a 900 × 500 PNG at `path`.
pub fn plot_curves(path: &Path, title: &str, curves: &[Curve]) -> crate::Result<()> {
    let err = |e: &dyn std::fmt::Display| Error::Invalid {
        path: path.to_path_buf(),
        problem: format!("cannot draw the plot: {e}"),
    };
    let x_max = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .fold(1.0f64, f64::max);
    let ys = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1));
    let (y_min, y_max) = ys.fold((0.0f64, 1.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
    let text = font_registered();
    let tmp = temp_png(path);
    {
        let root = BitMapBackend::new(&tmp, (900, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut builder = ChartBuilder::on(&root);
        builder.margin(15);
        if text {
            builder
                .caption(title, ("sans-serif", 22))
                .x_label_area_size(40)
                .y_label_area_size(60);
        }
        let mut chart = builder
            .build_cartesian_2d(0.0..x_max, y_min..y_max * 1.05)
            .map_err(|e| err(&e))?;
        if text {
            chart
                .configure_mesh()
                .x_desc("episode")
                .y_desc("episode reward (mean of 10)")
                .draw()
                .map_err(|e| err(&e))?;
        }
        let palette = [
            [RED, MAGENTA, RGBColor(160, 40, 0)],
            [BLUE, CYAN, RGBColor(0, 110, 60)],
            [
                RGBColor(200, 130, 0),
                RGBColor(120, 80, 0),
                RGBColor(230, 190, 40),
            ],
        ];
        for (k, curve) in curves.iter().enumerate() {
            let colour = palette[curve.group.min(2)][k % 3];
            let series = chart
                .draw_series(LineSeries::new(
                    curve.points.iter().copied(),
                    colour.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
            if text {
                series.label(curve.label.clone()).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
        }
        if text && !curves.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
