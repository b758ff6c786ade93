//! Fixtures: faucets with their levers, windows with a hinged or sliding sash, wall switches and fans.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, prism};

pub fn faucet(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let h = rng.random_range(0.12..0.3);
    let r = rng.random_range(0.015..0.03);
    let reach = rng.random_range(0.08..0.2);
    let mut base = prism(2, [0.0; 3], [0.0, h], [r, r], 12, [true, true]);
    base.merge(&cuboid([-0.04, -0.05, 0.0], [0.04, 0.05, 0.01]));
    let spout = boxes(&[
        ([0.0, -r * 0.6, h - r * 1.2], [reach, r * 0.6, h]),
        (
            [reach - r, -r * 0.6, h - r * 2.5],
            [reach, r * 0.6, h - r * 1.2],
        ),
    ]);
    let swivel = rng.random_bool(0.3);
    if !swivel {
        base.merge(&spout);
    }
    let mut object = SyntheticObject::new(id, Category::Faucet, "faucet_base", base);
    if swivel {
        let upper = rng.random_range(1.0..2.5);
        object.add(
            0,
            "spout",
            Mount::revolute([0.0, 0.0, h], [0.0, 0.0, 1.0], upper),
            spout,
        );
    }
    let lever_l = rng.random_range(0.05..0.1);
    if rng.random_bool(0.6) {
        // One lever on top. PartNet-Mobility's levers mostly swing about the vertical column (hot to cold);
        // some lift about a horizontal axis.
        let lever = cuboid([-lever_l, -0.008, h], [0.0, 0.008, h + 0.015]);
        let axis = if rng.random_bool(0.7) {
            [0.0, 0.0, 1.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        object.add(
            0,
            "switch",
            Mount::revolute([0.0, 0.0, h], axis, rng.random_range(0.6..1.6)),
            lever,
        );
    } else {
        // Two handles on the sides, each turning about its own vertical stem, as PartNet-Mobility's do.
        for side in [-1.0, 1.0] {
            let y = side * (r + 0.04);
            let handle = boxes(&[
                ([-0.006, y - 0.006, 0.01], [0.006, y + 0.006, 0.05]),
                (
                    [-lever_l * 0.5, y - 0.006, 0.05],
                    [lever_l * 0.5, y + 0.006, 0.062],
                ),
            ]);
            object.add(
                0,
                "switch",
                Mount::revolute(
                    [0.0, y, 0.05],
                    [0.0, 0.0, side],
                    std::f64::consts::FRAC_PI_2,
                ),
                handle,
            );
        }
    }
    object
}

pub fn window(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.5..1.4);
    let h = rng.random_range(0.6..1.6);
    let f = rng.random_range(0.03..0.07);
    let d = rng.random_range(0.05..0.12);
    let frame = boxes(&[
        ([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, w / 2.0, f]),
        ([-d / 2.0, -w / 2.0, h - f], [d / 2.0, w / 2.0, h]),
        ([-d / 2.0, -w / 2.0, f], [d / 2.0, -w / 2.0 + f, h - f]),
        ([-d / 2.0, w / 2.0 - f, f], [d / 2.0, w / 2.0, h - f]),
    ]);
    let mut object = SyntheticObject::new(id, Category::Window, "window_frame", frame);
    let g = 0.004;
    let (y0, y1, z0, z1) = (-w / 2.0 + f + g, w / 2.0 - f - g, f + g, h - f - g);
    let st = 0.025;
    if rng.random_bool(0.6) {
        let sash = cuboid([0.0, y0, z0], [st, y1, z1]);
        let (anchor, axis) = if rng.random_bool(0.5) {
            ([st, y0, (z0 + z1) / 2.0], [0.0, 0.0, -1.0])
        } else {
            ([st, (y0 + y1) / 2.0, z1], [0.0, -1.0, 0.0])
        };
        object.add(
            0,
            "rotation_window",
            Mount::revolute(anchor, axis, rng.random_range(0.5..1.5)),
            sash,
        );
    } else {
        // Two sashes side by side in two tracks; one or both slide along y.
        let ym = (y0 + y1) / 2.0;
        let left = cuboid([-st, y0, z0], [0.0, ym + 0.02, z1]);
        let right = cuboid([0.0, ym - 0.02, z0], [st, y1, z1]);
        let travel = (ym - y0) * rng.random_range(0.5..0.9);
        object.add(
            0,
            "translation_window",
            Mount::prismatic([0.0, ym, (z0 + z1) / 2.0], [0.0, -1.0, 0.0], travel),
            right,
        );
        if rng.random_bool(0.5) {
            object.add(
                0,
                "translation_window",
                Mount::prismatic([0.0, ym, (z0 + z1) / 2.0], [0.0, 1.0, 0.0], travel),
                left,
            );
        } else {
            object.links[0].mesh.merge(&left);
        }
    }
    object
}

pub fn switch(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.06..0.12);
    let h = rng.random_range(0.08..0.13);
    let plate = cuboid([-0.008, -w / 2.0, 0.0], [0.0, w / 2.0, h]);
    let mut object = SyntheticObject::new(id, Category::Switch, "switch_frame", plate);
    let n = if rng.random_bool(0.7) { 1 } else { 2 };
    for k in 0..n {
        let yc = -w / 2.0 + w * (k as f64 + 0.5) / n as f64;
        let (hy, hz) = (w * 0.3 / n as f64, h * 0.2);
        let toggle = cuboid([0.0, yc - hy, h / 2.0 - hz], [0.012, yc + hy, h / 2.0 + hz]);
        object.add(
            0,
            "toggle_button",
            Mount::revolute(
                [0.0, yc, h / 2.0],
                [0.0, 1.0, 0.0],
                rng.random_range(0.2..0.5),
            ),
            toggle,
        );
    }
    object
}

pub fn fan(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let r = rng.random_range(0.1..0.25);
    let stand = rng.random_range(0.2..0.9);
    let frame = boxes(&[
        ([-0.1, -0.12, 0.0], [0.1, 0.12, 0.02]),
        ([-0.015, -0.015, 0.02], [0.015, 0.015, stand]),
        ([-0.12, -0.04, stand - 0.04], [-0.02, 0.04, stand + 0.04]),
    ]);
    let mut object = SyntheticObject::new(id, Category::Fan, "fan_frame", frame);
    let blades = rng.random_range(3..=5);
    let mut rotor = prism(
        0,
        [0.0, 0.0, stand],
        [-0.02, 0.02],
        [0.025; 2],
        10,
        [true, true],
    );
    for k in 0..blades {
        let a = std::f64::consts::TAU * k as f64 / blades as f64;
        for s in 1..=4 {
            let rr = r * s as f64 / 4.5;
            let (y, z) = (rr * a.cos(), stand + rr * a.sin());
            rotor.merge(&cuboid(
                [-0.003, y - 0.02, z - 0.02],
                [0.003, y + 0.02, z + 0.02],
            ));
        }
    }
    object.add(
        0,
        "rotor",
        Mount::continuous([0.0, 0.0, stand], [1.0, 0.0, 0.0]),
        rotor,
    );
    object
}
