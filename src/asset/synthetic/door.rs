//! Doors: a fixed frame, a door leaf on a vertical hinge, and a handle: half of them a lever on its own revolute
//! joint, half a fixed pull handle (the single-revolute doors of the paper's Table 3).

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid};

/// Chance that the handle is fixed to the leaf rather than a lever on its own hinge.
const PULL_HANDLE_CHANCE: f64 = 0.5;

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.75..1.1);
    let h = rng.random_range(1.9..2.3);
    let jamb = rng.random_range(0.04..0.08);
    let depth = rng.random_range(0.08..0.15);
    let leaf = rng.random_range(0.03..0.05);
    let (y0, y1) = (-w / 2.0 - jamb, w / 2.0 + jamb);
    let frame = boxes(&[
        ([-depth / 2.0, y0, 0.0], [depth / 2.0, -w / 2.0, h + jamb]),
        ([-depth / 2.0, w / 2.0, 0.0], [depth / 2.0, y1, h + jamb]),
        (
            [-depth / 2.0, -w / 2.0, h],
            [depth / 2.0, w / 2.0, h + jamb],
        ),
    ]);
    let mut object = SyntheticObject::new(id, Category::Door, "door_frame", frame);
    let gap = 0.005;
    let (ly0, ly1, lz0, lz1) = (-w / 2.0 + gap, w / 2.0 - gap, gap, h - gap);
    let (lx0, lx1) = (depth / 2.0 - leaf, depth / 2.0);
    let leaf_mesh = cuboid([lx0, ly0, lz0], [lx1, ly1, lz1]);
    // Hinged on the left (-y edge) or right (+y edge); positive angles swing the leaf out towards +x.
    let left = rng.random_bool(0.5);
    let (hinge_y, axis, handle_y, lever_dir) = if left {
        (ly0, [0.0, 0.0, -1.0], ly1 - 0.07, -1.0)
    } else {
        (ly1, [0.0, 0.0, 1.0], ly0 + 0.07, 1.0)
    };
    let upper = rng.random_range(1.3..2.0);
    let door = object.add(
        0,
        "rotation_door",
        Mount::revolute([lx1, hinge_y, h / 2.0], axis, upper),
        leaf_mesh,
    );
    // The lever: a rose through the leaf and a grip pointing back towards the hinge on both faces.
    let hz = rng.random_range(0.9..1.1);
    let grip = rng.random_range(0.1..0.14);
    let (gy0, gy1) = if lever_dir < 0.0 {
        (handle_y - grip, handle_y + 0.01)
    } else {
        (handle_y - 0.01, handle_y + grip)
    };
    let handle = boxes(&[
        (
            [lx0 - 0.05, handle_y - 0.012, hz - 0.012],
            [lx1 + 0.05, handle_y + 0.012, hz + 0.012],
        ),
        ([lx1 + 0.035, gy0, hz - 0.01], [lx1 + 0.055, gy1, hz + 0.01]),
        ([lx0 - 0.055, gy0, hz - 0.01], [lx0 - 0.035, gy1, hz + 0.01]),
    ]);
    // Pressing the grip down turns it about the door normal (x); the sign follows the grip's side.
    let latch = rng.random_range(0.6..1.0);
    let mount = if rng.random_bool(PULL_HANDLE_CHANCE) {
        Mount::fixed([lx1, handle_y, hz])
    } else {
        Mount::revolute([lx1, handle_y, hz], [-lever_dir, 0.0, 0.0], latch)
    };
    object.add(door, "handle", mount, handle);
    object
}
