//! Eyeglasses: a front frame and two temples, each on a vertical hinge; open at zero, folding inwards.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid};

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.12..0.15);
    let lens_h = rng.random_range(0.03..0.05);
    let bridge = rng.random_range(0.015..0.025);
    let t = rng.random_range(0.003..0.006);
    let frame = boxes(&[
        (
            [0.0, -w / 2.0, -lens_h / 2.0],
            [t, -bridge / 2.0, lens_h / 2.0],
        ),
        (
            [0.0, bridge / 2.0, -lens_h / 2.0],
            [t, w / 2.0, lens_h / 2.0],
        ),
        (
            [0.0, -bridge / 2.0, lens_h / 4.0],
            [t, bridge / 2.0, lens_h / 2.0],
        ),
    ]);
    let mut object = SyntheticObject::new(id, Category::Eyeglasses, "glasses_body", frame);
    let length = rng.random_range(0.12..0.15);
    let upper = rng.random_range(1.4..1.65);
    // Temples run back (-x) from the frame's ends; folding turns their tips towards the middle.
    for (y, axis, inner) in [
        (w / 2.0, [0.0, 0.0, 1.0], -1.0),
        (-w / 2.0, [0.0, 0.0, -1.0], 1.0),
    ] {
        let (ya, yb) = if inner < 0.0 { (y - t, y) } else { (y, y + t) };
        let temple = cuboid(
            [-length, ya, lens_h / 4.0 - 0.004],
            [0.0, yb, lens_h / 4.0 + 0.004],
        );
        object.add(
            0,
            "leg",
            Mount::revolute([0.0, y, 0.0], axis, upper),
            temple,
        );
    }
    object
}
