//! Tables: a top on four legs with an apron, and 1 or 2 drawers (prismatic) under the top.

use rand::{Rng, RngExt};

use super::storage_furniture::add_drawer;
use super::{Category, SyntheticObject, boxes};

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.8..1.8);
    let d = rng.random_range(0.5..1.0);
    let h = rng.random_range(0.65..0.8);
    let top = rng.random_range(0.02..0.04);
    let leg = rng.random_range(0.04..0.07);
    let apron = rng.random_range(0.12..0.18);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let under = h - top;
    let mut parts = vec![([x0, y0, under], [x1, y1, h])];
    for (lx, ly) in [
        (x0, y0),
        (x0, y1 - leg),
        (x1 - leg, y0),
        (x1 - leg, y1 - leg),
    ] {
        parts.push(([lx, ly, 0.0], [lx + leg, ly + leg, under]));
    }
    // Side and back aprons; the front apron is where the drawers sit.
    parts.push(([x0, y0, under - apron], [x1, y0 + 0.018, under]));
    parts.push(([x0, y1 - 0.018, under - apron], [x1, y1, under]));
    parts.push(([x0, y0, under - apron], [x0 + 0.018, y1, under]));
    let mut object = SyntheticObject::new(id, Category::Table, "furniture_body", boxes(&parts));
    let drawers = rng.random_range(1..=2);
    let dw = w * rng.random_range(0.25..0.4);
    for k in 0..drawers {
        let yc = if drawers == 1 {
            rng.random_range(-0.2..0.2) * w
        } else if k == 0 {
            -w / 4.0
        } else {
            w / 4.0
        };
        let slot = [yc - dw / 2.0, yc + dw / 2.0, under - apron, under];
        add_drawer(&mut object, rng, slot, x1, d * 0.8);
    }
    object
}
