//! Trash cans: a bin body with either a lid hinged at the back (revolute) or a pull-out bin (prismatic).

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, drawer_mesh, open_front_shell};

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.22..0.45);
    let d = rng.random_range(0.22..0.45);
    let h = rng.random_range(0.3..0.75);
    let t = 0.01;
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    if rng.random_bool(0.5) {
        let body = boxes(&[
            ([x0, y0, 0.0], [x1, y1, t]),
            ([x0, y0, t], [x0 + t, y1, h]),
            ([x1 - t, y0, t], [x1, y1, h]),
            ([x0 + t, y0, t], [x1 - t, y0 + t, h]),
            ([x0 + t, y1 - t, t], [x1 - t, y1, h]),
        ]);
        let mut object = SyntheticObject::new(id, Category::TrashCan, "trashcan_body", body);
        // Closed, the lid lies on the rim; about -y its front edge lifts as the angle grows.
        let lid = cuboid([x0, y0, h], [x1 + 0.01, y1, h + 0.015]);
        let upper = rng.random_range(1.2..1.9);
        object.add(
            0,
            "lid",
            Mount::revolute([x0, 0.0, h], [0.0, -1.0, 0.0], upper),
            lid,
        );
        object
    } else {
        // A cabinet-like housing open at the front, with a bin that slides out along +x.
        let body = open_front_shell([x0, x1], [y0, y1], h, t);
        let mut object = SyntheticObject::new(id, Category::TrashCan, "trashcan_body", body);
        let g = 0.004;
        let (by0, by1, bz0, bz1) = (y0 + t + g, y1 - t - g, t + g, h - t - g);
        let back = x0 + t + g;
        let wall = bz0 + (bz1 - bz0) * 0.8;
        let bin = drawer_mesh(x1, back, [by0, by1, bz0, bz1], wall, t);
        let travel = (x1 - back) * rng.random_range(0.55..0.85);
        let anchor = [x1, 0.0, (bz0 + bz1) / 2.0];
        object.add(
            0,
            "drawer",
            Mount::prismatic(anchor, [1.0, 0.0, 0.0], travel),
            bin,
        );
        object
    }
}
