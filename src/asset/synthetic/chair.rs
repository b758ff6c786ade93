//! Office chairs, as PartNet-Mobility has them: a five-star base and column (`chair_leg`) with a caster on each
//! arm, swivelling about the vertical and carrying one or two wheels, and a seat with its back on the gas lift,
//! which rises along the column (the real chairs' screw joint, read as its travel).

use rand::{Rng, RngExt};

use super::{Category, Mount, SyntheticObject, boxes, cuboid, prism};

pub fn generate(id: String, rng: &mut impl Rng) -> SyntheticObject {
    let reach = rng.random_range(0.25..0.35);
    let column = rng.random_range(0.35..0.5);
    let (hub_z, wheel_r) = (0.1, rng.random_range(0.025..0.04));
    let mut leg = prism(
        2,
        [0.0; 3],
        [hub_z, column],
        [0.03, 0.025],
        10,
        [true, true],
    );
    let arms = 5;
    let angle = |k: usize| std::f64::consts::TAU * k as f64 / arms as f64;
    for k in 0..arms {
        // Each arm a row of short bars out to its tip, sloping down a little.
        let (c, s) = (angle(k).cos(), angle(k).sin());
        for step in 1..=6 {
            let r = reach * step as f64 / 6.0;
            let z = hub_z - 0.02 * r / reach;
            leg.merge(&cuboid(
                [r * c - 0.025, r * s - 0.025, z - 0.015],
                [r * c + 0.025, r * s + 0.025, z + 0.015],
            ));
        }
    }
    let mut object = SyntheticObject::new(id, Category::Chair, "chair_leg", leg);
    let double = rng.random_bool(0.5);
    for k in 0..arms {
        let (c, s) = (angle(k).cos(), angle(k).sin());
        let tip = [reach * c, reach * s];
        let top = hub_z - 0.03;
        let fork = cuboid(
            [tip[0] - 0.012, tip[1] - 0.012, 2.0 * wheel_r],
            [tip[0] + 0.012, tip[1] + 0.012, top],
        );
        let caster = object.add(
            0,
            "caster",
            Mount::continuous([tip[0], tip[1], top], [0.0, 0.0, 1.0]),
            fork,
        );
        // The wheels turn about the horizontal across the arm, beside the fork.
        let axle = [-s, c, 0.0];
        let sides: &[f64] = if double { &[-1.0, 1.0] } else { &[1.0] };
        for &side in sides {
            let centre = [
                tip[0] + side * 0.02 * axle[0],
                tip[1] + side * 0.02 * axle[1],
                wheel_r,
            ];
            // A wheel built along x, then turned to the axle's heading.
            let mut wheel = crate::asset::TriMesh::default();
            wheel.append(
                &prism(0, [0.0; 3], [-0.008, 0.008], [wheel_r; 2], 12, [true, true]),
                &nalgebra::Isometry3::new(
                    nalgebra::Vector3::from(centre),
                    nalgebra::Vector3::z() * (angle(k) + std::f64::consts::FRAC_PI_2),
                ),
                &nalgebra::Vector3::repeat(1.0),
            );
            object.add(caster, "wheel", Mount::continuous(centre, axle), wheel);
        }
    }
    let w = rng.random_range(0.4..0.55);
    let seat_z = column;
    let back_h = rng.random_range(0.3..0.6);
    let seat = boxes(&[
        (
            [-w / 2.0, -w / 2.0, seat_z],
            [w / 2.0, w / 2.0, seat_z + 0.07],
        ),
        (
            [w / 2.0 - 0.05, -w / 2.0, seat_z + 0.07],
            [w / 2.0, w / 2.0, seat_z + 0.07 + back_h],
        ),
    ]);
    let travel = rng.random_range(0.05..0.12);
    object.add(
        0,
        "seat",
        Mount::prismatic([0.0, 0.0, seat_z], [0.0, 0.0, 1.0], travel),
        seat,
    );
    object
}
