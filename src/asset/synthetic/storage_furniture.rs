//! Cabinets: a body with 1 to 6 drawers (prismatic) and doors (revolute, hinged left, right, top or bottom).
//!
//! The count weights give about 2.1 movable parts, split evenly between drawers and doors, and separate handle
//! links are rare, so the mean is near the paper's test set: 3.1 parts, 1.1 prismatic and 1.0 revolute joints.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, cuboid, drawer_mesh, handle_bar, open_front_shell};
use crate::asset::TriMesh;

const T: f64 = 0.018;
const GAP: f64 = 0.004;
const COUNT_WEIGHTS: [f64; 6] = [0.40, 0.34, 0.13, 0.07, 0.04, 0.02];
/// Chance that a handle is its own link, fixed to its drawer or door.
const SEPARATE_HANDLE: f64 = 0.03;

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.4..1.4);
    let h = rng.random_range(0.4..1.9);
    let d = rng.random_range(0.35..0.65);
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let body = open_front_shell([x0, x1], [y0, y1], h, T);
    let mut object = SyntheticObject::new(id, Category::StorageFurniture, "furniture_body", body);

    let n = pick(rng, &COUNT_WEIGHTS) + 1;
    let drawers = (0..n).filter(|_| rng.random_bool(0.52)).count();
    let doors = n - drawers;
    // The front opening (inside the panels), split into a drawer band on top and a door band below.
    let (fy0, fy1, fz0, fz1) = (y0 + T, y1 - T, T, h - T);
    let split = match (drawers, doors) {
        (_, 0) => fz0,
        (0, _) => fz1,
        _ => fz1 - (fz1 - fz0) * rng.random_range(0.25..0.55),
    };
    let columns = if drawers >= 4 && w > 0.8 { 2 } else { 1 };
    let rows = drawers.div_ceil(columns);
    for k in 0..drawers {
        let (row, col) = (k / columns, k % columns);
        let cw = (fy1 - fy0) / columns as f64;
        let rh = (fz1 - split) / rows.max(1) as f64;
        let slot = [
            fy0 + col as f64 * cw,
            fy0 + (col + 1) as f64 * cw,
            fz1 - (row + 1) as f64 * rh,
            fz1 - row as f64 * rh,
        ];
        add_drawer(&mut object, rng, slot, x1, d);
    }
    let door_rows = doors.div_ceil(2);
    for k in 0..doors {
        let row = k / 2;
        let in_row = if row == door_rows - 1 && doors % 2 == 1 {
            1
        } else {
            2
        };
        let col = k % 2;
        let rh = (split - fz0) / door_rows as f64;
        let cw = (fy1 - fy0) / in_row as f64;
        let slot = [
            fy0 + col as f64 * cw,
            fy0 + (col + 1) as f64 * cw,
            split - (row + 1) as f64 * rh,
            split - row as f64 * rh,
        ];
        let hinge = if in_row == 2 {
            if col == 0 { Hinge::Left } else { Hinge::Right }
        } else {
            [
                Hinge::Left,
                Hinge::Right,
                Hinge::Left,
                Hinge::Right,
                Hinge::Bottom,
                Hinge::Top,
            ][rng.random_range(0..6)]
        };
        add_door(&mut object, rng, slot, x1, hinge);
    }
    object
}

/// Index drawn with the given weights.
fn pick(rng: &mut impl Rng, weights: &[f64]) -> usize {
    let total: f64 = weights.iter().sum();
    let mut r = rng.random_range(0.0..total);
    for (i, &w) in weights.iter().enumerate() {
        if r < w {
            return i;
        }
        r -= w;
    }
    weights.len() - 1
}

/// A drawer filling `slot` = [y0, y1, z0, z1] of the front at x = `front`, sliding out along +x.
pub(super) fn add_drawer(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    slot: [f64; 4],
    front: f64,
    depth: f64,
) {
    let [y0, y1, z0, z1] = [slot[0] + GAP, slot[1] - GAP, slot[2] + GAP, slot[3] - GAP];
    let back = front - depth * 0.9;
    let wall_top = z1 - (z1 - z0) * 0.2;
    let mesh = drawer_mesh(front, back, [y0, y1, z0, z1], wall_top, T);
    let centre = [(y0 + y1) / 2.0, z1 - (z1 - z0) * 0.35];
    let length = ((y1 - y0) * 0.4).min(0.2);
    let handle = handle_bar(front, centre, length, false, 0.03);
    let travel = depth * 0.9 * rng.random_range(0.55..0.9);
    let anchor = [front, (y0 + y1) / 2.0, (z0 + z1) / 2.0];
    attach(
        object,
        rng,
        "drawer",
        Mount::prismatic(anchor, [1.0, 0.0, 0.0], travel),
        mesh,
        handle,
    );
}

#[derive(Clone, Copy)]
enum Hinge {
    Left,
    Right,
    Top,
    Bottom,
}

/// A door covering `slot`, hinged on one edge at the front face, opening outwards for positive angles.
fn add_door(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    slot: [f64; 4],
    front: f64,
    hinge: Hinge,
) {
    let [y0, y1, z0, z1] = [slot[0] + GAP, slot[1] - GAP, slot[2] + GAP, slot[3] - GAP];
    let mesh = cuboid([front - T, y0, z0], [front, y1, z1]);
    let (ym, zm) = ((y0 + y1) / 2.0, (z0 + z1) / 2.0);
    // Seen from the front (+x, looking back), +y is to the right. The far end of a door leaving its hinge
    // along +y turns towards +x about -z, and so on.
    let (anchor, axis, handle_at, vertical, upper) = match hinge {
        Hinge::Left => (
            [front, y0, zm],
            [0.0, 0.0, -1.0],
            [y1 - 0.05, zm],
            true,
            rng.random_range(1.5..2.6),
        ),
        Hinge::Right => (
            [front, y1, zm],
            [0.0, 0.0, 1.0],
            [y0 + 0.05, zm],
            true,
            rng.random_range(1.5..2.6),
        ),
        Hinge::Bottom => (
            [front, ym, z0],
            [0.0, 1.0, 0.0],
            [ym, z1 - 0.05],
            false,
            rng.random_range(1.2..1.7),
        ),
        Hinge::Top => (
            [front, ym, z1],
            [0.0, -1.0, 0.0],
            [ym, z0 + 0.05],
            false,
            rng.random_range(1.2..1.7),
        ),
    };
    let span = if vertical { z1 - z0 } else { y1 - y0 };
    let handle = handle_bar(front, handle_at, (span * 0.3).min(0.25), vertical, 0.03);
    attach(
        object,
        rng,
        "rotation_door",
        Mount::revolute(anchor, axis, upper),
        mesh,
        handle,
    );
}

/// Adds the moving part, with its handle either merged into it or as its own link on a fixed joint.
fn attach(
    object: &mut SyntheticObject,
    rng: &mut impl Rng,
    name: &str,
    mount: Mount,
    mut mesh: TriMesh,
    handle: TriMesh,
) {
    let separate = rng.random_bool(SEPARATE_HANDLE);
    if !separate {
        mesh.merge(&handle);
    }
    let part = object.add(0, name, mount, mesh);
    if separate {
        object.add(part, "handle", Mount::fixed(mount.anchor), handle);
    }
}
