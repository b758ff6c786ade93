//! Kitchen appliances: microwaves, ovens, refrigerators, dishwashers and toasters. A box body open at the front
//! (+x) behind hinged doors, with the small parts real appliances carry on a control panel: knobs on continuous
//! joints and buttons that press in by a few millimetres.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, open_front_shell, prism};

const T: f64 = 0.015;
const GAP: f64 = 0.004;

/// `count` knobs in a row on the front face at x = `front`, spread over `y` at height `z`.
fn knobs(object: &mut SyntheticObject, front: f64, y: [f64; 2], z: f64, count: usize, radius: f64) {
    for k in 0..count {
        let yc = y[0] + (y[1] - y[0]) * (k as f64 + 0.5) / count as f64;
        let mesh = prism(
            0,
            [0.0, yc, z],
            [front, front + 1.2 * radius],
            [radius, radius * 0.8],
            10,
            [true, true],
        );
        object.add(
            0,
            "knob",
            Mount::continuous([front, yc, z], [1.0, 0.0, 0.0]),
            mesh,
        );
    }
}

/// `count` buttons in a column (or row) on the front face, each pressing in along −x.
fn buttons(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    front: f64,
    cell: [f64; 4],
    count: usize,
    column: bool,
) {
    let [y0, y1, z0, z1] = cell;
    let travel = rng.random_range(0.003..0.006);
    for k in 0..count {
        let f = |a: f64, b: f64, i: usize| a + (b - a) * (i as f64 + 0.5) / count as f64;
        let (yc, zc) = if column {
            ((y0 + y1) / 2.0, f(z1, z0, k))
        } else {
            (f(y0, y1, k), (z0 + z1) / 2.0)
        };
        let (hy, hz) = if column {
            ((y1 - y0) * 0.3, (z1 - z0) * 0.3 / count as f64)
        } else {
            ((y1 - y0) * 0.3 / count as f64, (z1 - z0) * 0.3)
        };
        let mesh = cuboid([front, yc - hy, zc - hz], [front + 0.008, yc + hy, zc + hz]);
        object.add(
            0,
            "button",
            Mount::prismatic([front, yc, zc], [-1.0, 0.0, 0.0], travel),
            mesh,
        );
    }
}

/// A door over `slot` = [y0, y1, z0, z1] of the front face, hinged on its left or right edge (vertical axis)
/// or its bottom edge, opening outwards.
fn door(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    name: &str,
    front: f64,
    slot: [f64; 4],
    hinge: char,
) {
    let [y0, y1, z0, z1] = [slot[0] + GAP, slot[1] - GAP, slot[2] + GAP, slot[3] - GAP];
    let mut mesh = cuboid([front, y0, z0], [front + T, y1, z1]);
    let (anchor, axis, upper, bar) = match hinge {
        'l' => (
            [front, y0, (z0 + z1) / 2.0],
            [0.0, 0.0, -1.0],
            rng.random_range(1.4..2.2),
            (
                [front + T, y1 - 0.04, z0 + (z1 - z0) * 0.3],
                [front + T + 0.025, y1 - 0.025, z1 - (z1 - z0) * 0.3],
            ),
        ),
        'r' => (
            [front, y1, (z0 + z1) / 2.0],
            [0.0, 0.0, 1.0],
            rng.random_range(1.4..2.2),
            (
                [front + T, y0 + 0.025, z0 + (z1 - z0) * 0.3],
                [front + T + 0.025, y0 + 0.04, z1 - (z1 - z0) * 0.3],
            ),
        ),
        _ => (
            [front, (y0 + y1) / 2.0, z0],
            [0.0, 1.0, 0.0],
            rng.random_range(1.2..1.6),
            (
                [front + T, y0 + (y1 - y0) * 0.2, z1 - 0.04],
                [front + T + 0.025, y1 - (y1 - y0) * 0.2, z1 - 0.025],
            ),
        ),
    };
    if rng.random_bool(0.7) {
        mesh.merge(&cuboid(bar.0, bar.1));
    }
    object.add(0, name, Mount::revolute(anchor, axis, upper), mesh);
}

pub fn microwave(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.45..0.65);
    let d = rng.random_range(0.3..0.45);
    let h = rng.random_range(0.25..0.4);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let split = y1 - w * rng.random_range(0.2..0.3);
    let mut body = open_front_shell([x0, x1 - T], [y0, y1], h, T);
    body.merge(&cuboid([x1 - T, split, 0.0], [x1, y1, h]));
    let mut object = SyntheticObject::new(id, Category::Microwave, "microwave_body", body);
    let hinge = if rng.random_bool(0.8) { 'l' } else { 'r' };
    door(&mut object, rng, "door", x1, [y0, split, 0.0, h], hinge);
    let panel = [split + 0.01, y1 - 0.01, 0.03, h - 0.03];
    match rng.random_range(0..3) {
        0 => {
            let n = rng.random_range(1..=2);
            for k in 0..n {
                let z = h * (0.7 - 0.4 * k as f64);
                knobs(
                    &mut object,
                    x1,
                    [panel[0], panel[1]],
                    z,
                    1,
                    (panel[1] - panel[0]) * 0.25,
                );
            }
        }
        1 => {
            let n = rng.random_range(2..=6);
            buttons(&mut object, rng, x1, panel, n, true);
        }
        _ => {}
    }
    if rng.random_bool(0.3) {
        let r = (split - y0).min(d) * 0.35;
        let tray = prism(
            2,
            [0.0, (y0 + split) / 2.0, 0.0],
            [T, T + 0.008],
            [r, r],
            16,
            [true, true],
        );
        object.add(
            0,
            "rotation_tray",
            Mount::continuous([0.0, (y0 + split) / 2.0, T], [0.0, 0.0, 1.0]),
            tray,
        );
    }
    object
}

pub fn oven(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.5..0.9);
    let d = rng.random_range(0.5..0.7);
    let h = rng.random_range(0.55..0.95);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let band = h * rng.random_range(0.12..0.2);
    let mut body = open_front_shell([x0, x1 - T], [y0, y1], h, T);
    body.merge(&cuboid([x1 - T, y0, h - band], [x1, y1, h]));
    let mut object = SyntheticObject::new(id, Category::Oven, "oven_body", body);
    door(&mut object, rng, "door", x1, [y0, y1, 0.0, h - band], 'b');
    let n = rng.random_range(0..=6);
    if n > 0 {
        let r = (band * 0.3).min(w / (3.0 * n as f64));
        knobs(
            &mut object,
            x1,
            [y0 + 0.03, y1 - 0.03],
            h - band / 2.0,
            n,
            r,
        );
    }
    if rng.random_bool(0.4) {
        let m = rng.random_range(1..=5);
        let cell = [y1 - w * 0.3, y1 - 0.02, h - band * 0.8, h - band * 0.2];
        buttons(&mut object, rng, x1, cell, m, false);
    }
    if rng.random_bool(0.4) {
        let z = h * rng.random_range(0.25..0.45);
        let tray = boxes(&[
            (
                [x0 + 0.05, y0 + T + 0.01, z],
                [x1 - T - 0.01, y1 - T - 0.01, z + 0.008],
            ),
            (
                [x1 - T - 0.03, y0 + T + 0.01, z],
                [x1 - T - 0.01, y1 - T - 0.01, z + 0.04],
            ),
        ]);
        let travel = d * rng.random_range(0.3..0.6);
        object.add(
            0,
            "translation_tray",
            Mount::prismatic([x1 - T, 0.0, z], [1.0, 0.0, 0.0], travel),
            tray,
        );
    }
    object
}

pub fn refrigerator(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.55..0.95);
    let d = rng.random_range(0.55..0.75);
    let h = rng.random_range(1.3..1.9);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let body = open_front_shell([x0, x1], [y0, y1], h, T);
    let mut object = SyntheticObject::new(id, Category::Refrigerator, "refrigerator_body", body);
    let side = if rng.random_bool(0.5) { 'l' } else { 'r' };
    match rng.random_range(0..3) {
        0 => door(&mut object, rng, "door", x1, [y0, y1, 0.0, h], side),
        1 => {
            let split = h * rng.random_range(0.55..0.72);
            let (lower, upper) = if rng.random_bool(0.5) {
                ([0.0, split], [split, h])
            } else {
                ([0.0, h - split], [h - split, h])
            };
            door(
                &mut object,
                rng,
                "door",
                x1,
                [y0, y1, lower[0], lower[1]],
                side,
            );
            door(
                &mut object,
                rng,
                "door",
                x1,
                [y0, y1, upper[0], upper[1]],
                side,
            );
        }
        _ => {
            let ym = y0 + w * rng.random_range(0.4..0.6);
            door(&mut object, rng, "door", x1, [y0, ym, 0.0, h], 'l');
            door(&mut object, rng, "door", x1, [ym, y1, 0.0, h], 'r');
        }
    }
    object
}

pub fn dishwasher(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.45..0.65);
    let d = rng.random_range(0.55..0.65);
    let h = rng.random_range(0.75..0.9);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let band = if rng.random_bool(0.5) { h * 0.12 } else { 0.0 };
    let mut body = open_front_shell([x0, x1 - T], [y0, y1], h, T);
    if band > 0.0 {
        body.merge(&cuboid([x1 - T, y0, h - band], [x1, y1, h]));
    }
    let mut object = SyntheticObject::new(id, Category::Dishwasher, "dishwasher_body", body);
    door(
        &mut object,
        rng,
        "rotation_door",
        x1,
        [y0, y1, 0.0, h - band],
        'b',
    );
    object
}

pub fn toaster(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.22..0.38);
    let d = rng.random_range(0.14..0.22);
    let h = rng.random_range(0.17..0.25);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    // Two slots in the top: the body is the walls around them.
    let s = d * 0.15;
    let body = boxes(&[
        ([x0, y0, 0.0], [x1, y1, h * 0.9]),
        ([x0, y0, h * 0.9], [x1, y0 + 0.03, h]),
        ([x0, y1 - 0.03, h * 0.9], [x1, y1, h]),
        ([x0, y0, h * 0.9], [-s * 1.5, y1, h]),
        ([-s * 0.5, y0, h * 0.9], [s * 0.5, y1, h]),
        ([s * 1.5, y0, h * 0.9], [x1, y1, h]),
    ]);
    let mut object = SyntheticObject::new(id, Category::Toaster, "toaster_body", body);
    let ys = y1 - w * 0.15;
    let lever = cuboid([x1, ys - 0.015, h * 0.7], [x1 + 0.03, ys + 0.015, h * 0.78]);
    let travel = h * rng.random_range(0.35..0.5);
    object.add(
        0,
        "slider",
        Mount::prismatic([x1, ys, h * 0.74], [0.0, 0.0, -1.0], travel),
        lever,
    );
    if rng.random_bool(0.4) {
        knobs(
            &mut object,
            x1,
            [y0 + w * 0.1, y0 + w * 0.3],
            h * 0.4,
            1,
            0.015,
        );
    }
    object
}
