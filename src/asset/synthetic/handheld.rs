//! Small things held in the hand: knives, staplers, scissors, and the many-part objects of buttons and keys
//! (remotes, cameras, keyboards), whose small parts each press in along the face they stand on.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, prism};

pub fn knife(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let l = rng.random_range(0.08..0.13);
    let w = rng.random_range(0.015..0.03);
    let t = rng.random_range(0.01..0.02);
    let body = cuboid([-l, -w / 2.0, 0.0], [0.0, w / 2.0, t]);
    let mut object = SyntheticObject::new(id, Category::Knife, "knife_body", body);
    let blade_l = l * rng.random_range(0.6..0.9);
    if rng.random_bool(0.7) {
        // A utility knife: the blade slides out of the front end along +x.
        let blade = cuboid(
            [-blade_l * 0.8, -w * 0.3, t * 0.4],
            [blade_l * 0.2, w * 0.3, t * 0.6],
        );
        let travel = blade_l * rng.random_range(0.4..0.7);
        object.add(
            0,
            "translation_blade",
            Mount::prismatic([0.0, 0.0, t / 2.0], [1.0, 0.0, 0.0], travel),
            blade,
        );
    } else {
        // A folding knife: closed, the blade lies along the handle's top; about −y it swings out over the front.
        let blade = cuboid([-blade_l, -w * 0.15, t], [0.0, w * 0.15, t + w * 0.5]);
        let upper = rng.random_range(2.6..3.1);
        object.add(
            0,
            "rotation_blade",
            Mount::revolute([0.0, 0.0, t], [0.0, -1.0, 0.0], upper),
            blade,
        );
    }
    object
}

pub fn stapler(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let l = rng.random_range(0.12..0.2);
    let w = rng.random_range(0.03..0.05);
    let t = rng.random_range(0.008..0.015);
    let base = cuboid([0.0, -w / 2.0, 0.0], [l, w / 2.0, t]);
    let mut object = SyntheticObject::new(id, Category::Stapler, "stapler_base", base);
    // PartNet-Mobility's staplers mostly hang the magazine (`stapler_body`) from the top arm (`lid`), both on the
    // same back pin: a chain base → lid → body.
    let pin = [0.0, 0.0, t + 0.01];
    let arm = cuboid([0.0, -w * 0.45, t + 0.018], [l * 0.95, w * 0.45, t + 0.032]);
    let lid = object.add(
        0,
        "lid",
        Mount::revolute(pin, [0.0, -1.0, 0.0], rng.random_range(0.5..1.5)),
        arm,
    );
    let magazine = boxes(&[
        ([0.0, -w * 0.3, t + 0.002], [l * 0.9, w * 0.3, t + 0.016]),
        ([0.0, -w * 0.35, t], [0.015, w * 0.35, t + 0.02]),
    ]);
    object.add(
        lid,
        "stapler_body",
        Mount::revolute(pin, [0.0, 1.0, 0.0], rng.random_range(0.3..1.0)),
        magazine,
    );
    object
}

/// One scissor leg: a blade running +x from the pivot and a ring handle behind it, at height `z`.
fn scissor_leg(l: f64, side: f64, z: f64) -> crate::asset::TriMesh {
    let ring = l * 0.3;
    boxes(&[
        ([0.0, -0.006, z], [l, 0.006, z + 0.003]),
        ([-l * 0.5, -0.004, z], [0.0, 0.004, z + 0.004]),
        (
            [-l * 0.5 - ring, side * 0.005 - 0.015, z],
            [-l * 0.5, side * 0.005 + 0.015, z + 0.005],
        ),
    ])
}

pub fn scissors(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let l = rng.random_range(0.06..0.12);
    let mut object = SyntheticObject::new(id, Category::Scissors, "leg", scissor_leg(l, -1.0, 0.0));
    object.add(
        0,
        "leg",
        Mount::revolute(
            [0.0, 0.0, 0.004],
            [0.0, 0.0, 1.0],
            rng.random_range(0.5..1.0),
        ),
        scissor_leg(l, 1.0, 0.004),
    );
    object
}

/// A `rows` × `cols` grid of small parts named `name` on the top face (z = `top`) of [x0, x1] × [y0, y1],
/// each pressing in along −z.
#[allow(clippy::too_many_arguments)]
fn keys(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    name: &str,
    area: [f64; 4],
    top: f64,
    rows: usize,
    cols: usize,
    height: f64,
) {
    let [x0, x1, y0, y1] = area;
    let (cx, cy) = ((x1 - x0) / rows as f64, (y1 - y0) / cols as f64);
    let travel = rng.random_range(0.002..0.005);
    for r in 0..rows {
        for c in 0..cols {
            let (xc, yc) = (x0 + cx * (r as f64 + 0.5), y0 + cy * (c as f64 + 0.5));
            let key = cuboid(
                [xc - cx * 0.38, yc - cy * 0.38, top],
                [xc + cx * 0.38, yc + cy * 0.38, top + height],
            );
            object.add(
                0,
                name,
                Mount::prismatic([xc, yc, top], [0.0, 0.0, -1.0], travel),
                key,
            );
        }
    }
}

pub fn remote(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let l = rng.random_range(0.12..0.22);
    let w = rng.random_range(0.035..0.06);
    let t = rng.random_range(0.012..0.025);
    let base = cuboid([-l / 2.0, -w / 2.0, 0.0], [l / 2.0, w / 2.0, t]);
    let mut object = SyntheticObject::new(id, Category::Remote, "remote_base", base);
    let rows = rng.random_range(2..=6);
    let cols = rng.random_range(1..=3);
    let area = [-l * 0.4, l * 0.4, -w * 0.4, w * 0.4];
    keys(&mut object, rng, "button", area, t, rows, cols, 0.004);
    object
}

pub fn keyboard(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.28..0.45);
    let d = rng.random_range(0.1..0.16);
    let t = rng.random_range(0.012..0.025);
    let base = cuboid([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, w / 2.0, t]);
    let mut object = SyntheticObject::new(id, Category::Keyboard, "keyboard_base", base);
    let rows = rng.random_range(2..=4);
    let cols = rng.random_range(4..=8);
    let area = [-d * 0.42, d * 0.42, -w * 0.45, w * 0.45];
    keys(&mut object, rng, "key", area, t, rows, cols, 0.006);
    object
}

pub fn camera(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let d = rng.random_range(0.04..0.08);
    let w = rng.random_range(0.09..0.14);
    let h = rng.random_range(0.06..0.09);
    let body = cuboid([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, w / 2.0, h]);
    let mut object = SyntheticObject::new(id, Category::Camera, "camera_body", body);
    let r = h * rng.random_range(0.25..0.4);
    let lens_l = rng.random_range(0.02..0.06);
    let lens = prism(
        0,
        [0.0, 0.0, h / 2.0],
        [d / 2.0, d / 2.0 + lens_l],
        [r, r * 0.9],
        14,
        [false, true],
    );
    if rng.random_bool(0.6) {
        let lens = object.add(
            0,
            "lens",
            Mount::continuous([d / 2.0, 0.0, h / 2.0], [1.0, 0.0, 0.0]),
            lens,
        );
        if rng.random_bool(0.4) {
            // A cap on the lens's front, sliding off along its axis: PartNet-Mobility's camera `lid`.
            let front = d / 2.0 + lens_l;
            let cap = prism(
                0,
                [0.0, 0.0, h / 2.0],
                [front, front + 0.004],
                [r * 0.92, r * 0.92],
                14,
                [true, true],
            );
            object.add(
                lens,
                "lid",
                Mount::prismatic([front, 0.0, h / 2.0], [1.0, 0.0, 0.0], 0.01),
                cap,
            );
        }
    } else {
        // The lens is part of the body.
        object.links[0].mesh.merge(&lens);
    }
    let n = rng.random_range(1..=6);
    let area = [-d * 0.3, d * 0.3, w * 0.05, w * 0.45];
    keys(&mut object, rng, "button", area, h, 1, n, 0.005);
    if rng.random_bool(0.5) {
        let knob = prism(
            2,
            [0.0, -w * 0.3, 0.0],
            [h, h + 0.008],
            [0.01, 0.01],
            10,
            [false, true],
        );
        object.add(
            0,
            "knob",
            Mount::continuous([0.0, -w * 0.3, h], [0.0, 0.0, 1.0]),
            knob,
        );
    }
    object
}
