//! Containers: boxes with lids and flaps (some folding in two leaves), buckets with a swinging handle, bottles
//! with a cap that screws or pulls off, kitchen pots with a lifting lid, and suitcases with a folding handle.
//! Round bodies are prisms.

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, prism};

/// An open-topped box: a floor and four walls of thickness `t`.
fn open_box(x: [f64; 2], y: [f64; 2], h: f64, t: f64) -> crate::asset::TriMesh {
    let ([x0, x1], [y0, y1]) = (x, y);
    boxes(&[
        ([x0, y0, 0.0], [x1, y1, t]),
        ([x0, y0, t], [x0 + t, y1, h]),
        ([x1 - t, y0, t], [x1, y1, h]),
        ([x0 + t, y0, t], [x1 - t, y0 + t, h]),
        ([x0 + t, y1 - t, t], [x1 - t, y1, h]),
    ])
}

/// Adds a flap over `span` × `across` (its hinge on `span`'s first end, at height `z`, turning about `axis`) under
/// `parent`. A flap `folded` in two leaves hangs its outer leaf from the inner one on a parallel fold, as some
/// of PartNet-Mobility's boxes do (100194 hangs two of its six flaps so): lids that hang from lids.
#[allow(clippy::too_many_arguments)]
fn flap(
    object: &mut SyntheticObject,
    parent: usize,
    along_y: bool,
    span: [f64; 2],
    across: [f64; 2],
    z: [f64; 2],
    axis: [f64; 3],
    upper: f64,
    folded: Option<f64>,
) {
    let leaf = |from: f64, to: f64| {
        let (a, b) = (from.min(to), from.max(to));
        if along_y {
            cuboid([across[0], a, z[0]], [across[1], b, z[1]])
        } else {
            cuboid([a, across[0], z[0]], [b, across[1], z[1]])
        }
    };
    let anchor = |at: f64| {
        if along_y {
            [0.0, at, z[0]]
        } else {
            [at, 0.0, z[0]]
        }
    };
    let [edge, to] = span;
    let fold = folded.map(|f| edge + f * (to - edge));
    let inner = object.add(
        parent,
        "rotation_lid",
        Mount::revolute(anchor(edge), axis, upper),
        leaf(edge, fold.unwrap_or(to)),
    );
    if let Some(fold) = fold {
        object.add(
            inner,
            "rotation_lid",
            Mount::revolute(anchor(fold), axis, upper),
            leaf(fold, to),
        );
    }
}

pub fn cardboard_box(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.15..0.6);
    let d = rng.random_range(0.15..0.5);
    let h = rng.random_range(0.08..0.4);
    let t = 0.006;
    let (x0, x1, y0, y1) = (-d / 2.0, d / 2.0, -w / 2.0, w / 2.0);
    let mut object = SyntheticObject::new(
        id,
        Category::Box,
        "box_body",
        open_box([x0, x1], [y0, y1], h, t),
    );
    let upper = rng.random_range(1.6..2.6);
    let layout = rng.random_range(0..3);
    // Drawn after the shape, so that a box whose flaps are whole is the one earlier versions made.
    let folded = rng.random_bool(0.3).then(|| rng.random_range(0.45..0.75));
    match layout {
        // One lid hinged at the back edge; about −y its front edge lifts.
        0 => flap(
            &mut object,
            0,
            false,
            [x0, x1],
            [y0, y1],
            [h, h + t],
            [0.0, -1.0, 0.0],
            upper,
            folded,
        ),
        // Two flaps meeting in the middle, hinged at the side edges; four adds the front and back ones over them.
        _ => {
            for (edge, axis) in [(y0, [1.0, 0.0, 0.0]), (y1, [-1.0, 0.0, 0.0])] {
                let span = [edge, 0.0];
                flap(
                    &mut object,
                    0,
                    true,
                    span,
                    [x0, x1],
                    [h, h + t],
                    axis,
                    upper,
                    folded,
                );
            }
            if layout == 2 {
                for (edge, axis) in [(x0, [0.0, -1.0, 0.0]), (x1, [0.0, 1.0, 0.0])] {
                    let (span, z) = ([edge, 0.0], [h + t, h + 2.0 * t]);
                    flap(&mut object, 0, false, span, [y0, y1], z, axis, upper, None);
                }
            }
        }
    }
    object
}

/// A half-ring of `segments` bars of half-thickness `half`, radius `radius` about `centre`, standing in the y–z
/// plane (`along_y`) or the x–z plane: a bucket's bail.
fn arch(
    centre: [f64; 3],
    radius: f64,
    half: f64,
    segments: usize,
    along_y: bool,
) -> crate::asset::TriMesh {
    let mut parts = Vec::new();
    for k in 0..segments {
        let a = std::f64::consts::PI * (k as f64 + 0.5) / segments as f64;
        let (c, s) = (a.cos() * radius, a.sin() * radius);
        let step = std::f64::consts::PI * radius / segments as f64 / 2.0 + half;
        let p = if along_y {
            [centre[0], centre[1] + c, centre[2] + s]
        } else {
            [centre[0] + c, centre[1], centre[2] + s]
        };
        let (hx, hy) = if along_y { (half, step) } else { (step, half) };
        parts.push((
            [p[0] - hx, p[1] - hy, p[2] - half],
            [p[0] + hx, p[1] + hy, p[2] + half],
        ));
    }
    boxes(&parts)
}

pub fn bucket(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let r1 = rng.random_range(0.1..0.18);
    let r0 = r1 * rng.random_range(0.7..1.0);
    let h = rng.random_range(0.15..0.35);
    let body = prism(2, [0.0, 0.0, 0.0], [0.0, h], [r0, r1], 16, [true, false]);
    let mut object = SyntheticObject::new(id, Category::Bucket, "bucket_body", body);
    // The bail stands up over the rim, pivoting on the rim's two sides about y; it folds down to either side.
    let handle = arch([0.0, 0.0, h], r1, 0.005, 9, true);
    let upper = rng.random_range(1.2..1.6);
    object.add(
        0,
        "handle",
        Mount::revolute([0.0, 0.0, h], [0.0, 1.0, 0.0], upper),
        handle,
    );
    object
}

pub fn bottle(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let r = rng.random_range(0.025..0.05);
    let h = rng.random_range(0.12..0.28);
    let neck_r = r * rng.random_range(0.3..0.6);
    let shoulder = h * rng.random_range(0.65..0.85);
    let mut body = prism(2, [0.0; 3], [0.0, shoulder], [r, r], 14, [true, false]);
    body.merge(&prism(
        2,
        [0.0; 3],
        [shoulder, h],
        [r, neck_r],
        14,
        [false, false],
    ));
    let mut object = SyntheticObject::new(id, Category::Bottle, "bottle_body", body);
    let cap_h = rng.random_range(0.015..0.035);
    let cap = prism(
        2,
        [0.0; 3],
        [h - cap_h * 0.4, h + cap_h * 0.6],
        [neck_r * 1.15; 2],
        12,
        [true, true],
    );
    // PartNet-Mobility's screw caps are a prismatic helper carrying a continuous joint, and their part edge
    // keeps the screw's travel (`asset::parts`): a prismatic lift along the neck, as a pulled cap's is.
    let name = if rng.random_bool(0.8) {
        "rotation_lid"
    } else {
        "translation_lid"
    };
    let travel = rng.random_range(0.01..0.05);
    object.add(
        0,
        name,
        Mount::prismatic([0.0, 0.0, h], [0.0, 0.0, 1.0], travel),
        cap,
    );
    object
}

pub fn kitchen_pot(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let r = rng.random_range(0.08..0.16);
    let h = rng.random_range(0.06..0.16);
    let mut body = prism(2, [0.0; 3], [0.0, h], [r, r], 18, [true, false]);
    let g = r * 0.25;
    body.merge(&boxes(&[
        ([-0.015, -r - g, h * 0.7], [0.015, -r, h * 0.8]),
        ([-0.015, r, h * 0.7], [0.015, r + g, h * 0.8]),
    ]));
    let mut object = SyntheticObject::new(id, Category::KitchenPot, "pot_body", body);
    let mut lid = prism(2, [0.0; 3], [h, h + 0.008], [r * 1.03; 2], 18, [true, true]);
    lid.merge(&prism(
        2,
        [0.0; 3],
        [h + 0.008, h + 0.03],
        [0.012, 0.018],
        8,
        [false, true],
    ));
    let travel = rng.random_range(0.05..0.15);
    object.add(
        0,
        "lid",
        Mount::prismatic([0.0, 0.0, h], [0.0, 0.0, 1.0], travel),
        lid,
    );
    object
}

pub fn suitcase(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let w = rng.random_range(0.35..0.55);
    let d = rng.random_range(0.15..0.28);
    let h = rng.random_range(0.45..0.75);
    let body = cuboid([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, w / 2.0, h]);
    let mut object = SyntheticObject::new(id, Category::Suitcase, "suitcase_body", body);
    // A carry handle on top, folding flat about y from upright.
    let span = w * 0.18;
    let grip = rng.random_range(0.03..0.05);
    let handle = boxes(&[
        ([-0.008, -span, h], [0.008, -span + 0.015, h + grip]),
        ([-0.008, span - 0.015, h], [0.008, span, h + grip]),
        ([-0.01, -span, h + grip], [0.01, span, h + grip + 0.015]),
    ]);
    let upper = rng.random_range(1.2..1.6);
    object.add(
        0,
        "rotation_handle",
        Mount::revolute([0.0, 0.0, h], [0.0, 1.0, 0.0], upper),
        handle,
    );
    object
}
