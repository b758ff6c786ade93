//! Laptops: a base and a screen hinged at the base's back edge, closed at zero.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, cuboid};

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.28..0.40);
    let d = rng.random_range(0.19..0.28);
    let base_t = rng.random_range(0.012..0.025);
    let screen_t = rng.random_range(0.005..0.01);
    let screen_d = d * rng.random_range(0.9..1.0);
    let base = cuboid([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, w / 2.0, base_t]);
    let mut object = SyntheticObject::new(id, Category::Laptop, "laptop_base", base);
    // Closed, the screen lies on the base; about -y its front edge lifts (+z) as the angle grows.
    let screen = cuboid(
        [-d / 2.0, -w / 2.0, base_t],
        [-d / 2.0 + screen_d, w / 2.0, base_t + screen_t],
    );
    let upper = rng.random_range(1.8..2.6);
    object.add(
        0,
        "screen",
        Mount::revolute([-d / 2.0, 0.0, base_t], [0.0, -1.0, 0.0], upper),
        screen,
    );
    object
}
