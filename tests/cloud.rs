//! Labeled clouds: every part keeps its floor of points, labels are a fresh permutation, points sit in the unit sphere.

mod common;

use std::collections::BTreeSet;

use artigraph::asset::synthetic::Category;
use artigraph::cloud::{CaptureConfig, farthest_point_sampling, part_seeded_fps, sample_state};
use artigraph::graph::pose_rng;

#[test]
fn every_part_gets_a_point_even_in_a_tiny_cloud() {
    let dir = tempfile::tempdir().unwrap();
    // 16 points against up to 13 parts with handles of a few cm², and a keyboard's 33 parts in as many points:
    // area weighting alone would starve them.
    for category in Category::ALL {
        for index in 0..6 {
            let model = common::synthetic_model(dir.path(), category, index, 11);
            let capture = CaptureConfig::new().with_num_points(16.max(model.parts.parts.len()));
            let mut rng = pose_rng(1, model.object.id(), 0);
            let q = sample_state(&model.object, &mut rng);
            let cloud = model.capture(&q, &capture, &mut rng).unwrap();
            let seen: BTreeSet<u32> = cloud.labels.iter().copied().collect();
            assert_eq!(seen.len(), model.parts.parts.len(), "{}", model.object.id());
        }
    }
}

#[test]
fn every_part_keeps_its_floor_of_points() {
    let dir = tempfile::tempdir().unwrap();
    let capture = CaptureConfig::new().with_num_points(96);
    for index in 0..6 {
        let model = common::synthetic_model(dir.path(), Category::StorageFurniture, index, 5);
        let mut rng = pose_rng(3, model.object.id(), 0);
        let q = sample_state(&model.object, &mut rng);
        let cloud = model.capture(&q, &capture, &mut rng).unwrap();
        for part in 0..model.parts.parts.len() as u32 {
            let count = cloud.labels.iter().filter(|&&l| l == part).count();
            assert!(
                count >= capture.min_part_points,
                "{}: part {part} has {count} points",
                model.object.id()
            );
        }
    }
}

#[test]
fn part_seeded_fps_keeps_every_part_and_distinct_points() {
    // 200 points of part 0 on a line, 3 of part 1 far away, 20 of part 2 near the start of the line.
    let mut points: Vec<[f32; 3]> = (0..200).map(|i| [i as f32 * 0.01, 0.0, 0.0]).collect();
    let mut labels = vec![0u32; 200];
    points.extend((0..3).map(|i| [5.0, i as f32 * 0.01, 0.0]));
    labels.extend([1; 3]);
    points.extend((0..20).map(|i| [0.0, 0.001 * i as f32, 0.1]));
    labels.extend([2; 20]);
    let keep = part_seeded_fps(&points, &labels, 3, 30, 8);
    assert_eq!(keep.len(), 30);
    let distinct: BTreeSet<usize> = keep.iter().copied().collect();
    assert_eq!(distinct.len(), 30, "indices are distinct");
    let count = |part: u32| keep.iter().filter(|&&i| labels[i] == part).count();
    assert_eq!(
        count(1),
        3,
        "a part with fewer points than the floor keeps them all"
    );
    // The floors take at most half of the cloud: 30 / (2 · 3) = 5 points a part here.
    assert!(count(2) >= 5, "part 2 kept {}", count(2));
    assert!(count(0) >= 5, "part 0 kept {}", count(0));
    // A cloud with room for them keeps the whole floor of 8.
    let roomy = part_seeded_fps(&points, &labels, 3, 60, 8);
    let roomy_count = |part: u32| roomy.iter().filter(|&&i| labels[i] == part).count();
    assert!(roomy_count(2) >= 8 && roomy_count(0) >= 8);
    // A cloud too small for the floor still keeps a point of every part.
    let tiny = part_seeded_fps(&points, &labels, 3, 4, 8);
    assert_eq!(tiny.len(), 4);
    assert!((0..3).all(|p| tiny.iter().any(|&i| labels[i] == p)));
}

#[test]
fn labels_are_a_fresh_permutation_and_points_fill_the_unit_sphere() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 2, 4);
    let n_parts = model.parts.parts.len();
    let capture = CaptureConfig::new().with_num_points(512);
    let mut orders = BTreeSet::new();
    for pose in 0..12 {
        let mut rng = pose_rng(7, model.object.id(), pose);
        let q = sample_state(&model.object, &mut rng);
        let cloud = model.capture(&q, &capture, &mut rng).unwrap();
        assert_eq!(cloud.points.len(), 512);
        let mut parts = cloud.label_part.clone();
        parts.sort();
        assert_eq!(
            parts,
            (0..n_parts).collect::<Vec<_>>(),
            "label_part is a permutation"
        );
        assert!(cloud.labels.iter().all(|&l| (l as usize) < n_parts));
        let radius = cloud
            .points
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0f32, f32::max);
        assert!((radius - 1.0).abs() < 1e-4, "radius {radius}");
        assert!(
            cloud.scale > 0.1 && cloud.scale < 2.0,
            "scale {} m",
            cloud.scale
        );
        orders.insert(cloud.label_part.clone());
    }
    assert!(
        n_parts < 2 || orders.len() > 1,
        "the label order must change between samples"
    );
}

#[test]
fn captures_are_deterministic_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::Table, 0, 2);
    let capture = CaptureConfig::new().with_num_points(128);
    let run = |seed| {
        let mut rng = pose_rng(seed, model.object.id(), 3);
        let q = sample_state(&model.object, &mut rng);
        model.capture(&q, &capture, &mut rng).unwrap()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1).points, run(2).points);
}

#[test]
fn farthest_point_sampling_takes_seeds_first_and_spreads_out() {
    // A dense cluster near the origin plus four far corners: FPS must find the corners right after the seed.
    let mut points: Vec<[f32; 3]> = (0..100).map(|i| [i as f32 * 1e-3, 0.0, 0.0]).collect();
    points.extend([
        [5.0, 5.0, 0.0],
        [-5.0, 5.0, 0.0],
        [5.0, -5.0, 0.0],
        [-5.0, -5.0, 0.0],
    ]);
    let picked = farthest_point_sampling(&points, 5, &[50]);
    assert_eq!(picked[0], 50);
    let corners: BTreeSet<usize> = picked[1..].iter().copied().collect();
    assert_eq!(corners, (100..104).collect());
    let all = farthest_point_sampling(&points, 1000, &[]);
    assert_eq!(all.len(), points.len());
    assert_eq!(
        all.iter().copied().collect::<BTreeSet<_>>().len(),
        points.len(),
        "no index twice"
    );
}

#[test]
fn part_geometry_describes_each_part_and_follows_its_label() {
    use artigraph::cloud::{PART_GEOMETRY_DIM, part_geometry};
    // Part 0: the corners of the box [0, 1] × [0, 2] × [0, 0]; part 1: one point at (-1, -1, -1). Part 0's
    // x and y are uncorrelated, z is constant: all correlations 0.
    let points = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 2.0, 0.0],
        [1.0, 2.0, 0.0],
        [-1.0, -1.0, -1.0],
    ];
    let g = part_geometry(&points, &[0, 0, 0, 0, 1], 2);
    assert_eq!(g.len(), 2 * PART_GEOMETRY_DIM);
    let expected0 = [
        0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.5, 1.0, 0.0, 0.8, 0.0, 0.0, 0.0,
    ];
    for (got, want) in g[..PART_GEOMETRY_DIM].iter().zip(expected0) {
        assert!((got - want).abs() < 1e-6, "{g:?}");
    }
    assert_eq!(
        g[PART_GEOMETRY_DIM..PART_GEOMETRY_DIM + 3],
        [-1.0, -1.0, -1.0]
    );
    // A diagonal segment in the xy-plane: x and y fully correlated, or anti-correlated when mirrored.
    let line = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]];
    assert!((part_geometry(&line, &[0, 0, 0], 1)[13] - 1.0).abs() < 1e-6);
    let mirrored = line.map(|p| [p[0], -p[1], p[2]]);
    assert!((part_geometry(&mirrored, &[0, 0, 0], 1)[13] + 1.0).abs() < 1e-6);
    // Swapping the labels swaps the rows.
    let swapped = part_geometry(&points, &[1, 1, 1, 1, 0], 2);
    assert_eq!(swapped[..PART_GEOMETRY_DIM], g[PART_GEOMETRY_DIM..]);
    assert_eq!(swapped[PART_GEOMETRY_DIM..], g[..PART_GEOMETRY_DIM]);
}

#[test]
fn pair_geometry_measures_offsets_and_gaps_in_pair_order() {
    use artigraph::cloud::{PAIR_GEOMETRY_DIM, pair_geometry};
    use artigraph::graph::pair_index;
    // Part 0 at x = 0 and x = 1, part 1 at x = 3, part 2 at x = 10.
    let points = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [10.0, 0.0, 0.0],
    ];
    let g = pair_geometry(&points, &[0, 0, 1, 2], 3);
    assert_eq!(g.len(), 6 * PAIR_GEOMETRY_DIM);
    let row = |i: usize, j: usize| {
        let e = pair_index(3, i, j);
        g[e * PAIR_GEOMETRY_DIM..(e + 1) * PAIR_GEOMETRY_DIM].to_vec()
    };
    // 0 → 1: offset 3 − 0.5, gap 2 (from x = 1), mean distance of 1's points to part 0: 2; part 0 is 1's
    // closest candidate parent, so both relative distances are 0.
    assert_eq!(row(0, 1), vec![2.5, 0.0, 0.0, 2.0, 2.0, 0.0, 0.0]);
    // 1 → 0: the gap is symmetric; the mean distance of 0's points to part 1 is (3 + 2) / 2.
    assert_eq!(row(1, 0), vec![-2.5, 0.0, 0.0, 2.0, 2.5, 0.0, 0.0]);
    assert_eq!(row(1, 2), vec![7.0, 0.0, 0.0, 7.0, 7.0, 0.0, 0.0]);
    // 0 → 2: gap 9 and mean 9, each 2 more than from part 1, 2's closest candidate.
    assert_eq!(row(0, 2), vec![9.5, 0.0, 0.0, 9.0, 9.0, 2.0, 2.0]);
}

/// Enough points for several of the nearest-distance tasks and a partial last one: the gaps and mean distances
/// are brute force's.
#[test]
fn pair_geometry_gaps_and_means_are_brute_forces_on_a_larger_cloud() {
    use artigraph::cloud::{PAIR_GEOMETRY_DIM, pair_geometry};
    use artigraph::graph::pair_index;
    let n = 203;
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let t = i as f32 * 0.61;
            [t.sin() + (i % 3) as f32, (1.7 * t).cos(), (0.3 * t).sin()]
        })
        .collect();
    let labels: Vec<u32> = (0..n).map(|i| (i % 3) as u32).collect();
    let g = pair_geometry(&points, &labels, 3);
    let distance = |a: [f32; 3], b: [f32; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let part = |k: u32| -> Vec<[f32; 3]> {
        (0..n)
            .filter(|&p| labels[p] == k)
            .map(|p| points[p])
            .collect()
    };
    let to_part = |p: [f32; 3], k: u32| {
        part(k)
            .iter()
            .map(|&q| distance(p, q))
            .fold(f32::INFINITY, f32::min)
    };
    for i in 0..3u32 {
        for j in (0..3u32).filter(|&j| j != i) {
            let e = pair_index(3, i as usize, j as usize);
            let row = &g[e * PAIR_GEOMETRY_DIM..(e + 1) * PAIR_GEOMETRY_DIM];
            let gap = part(j)
                .iter()
                .map(|&p| to_part(p, i))
                .fold(f32::INFINITY, f32::min);
            let mean = part(j).iter().map(|&p| to_part(p, i)).sum::<f32>() / part(j).len() as f32;
            assert!(
                (row[3] - gap).abs() < 1e-5,
                "gap {i}→{j}: {} vs {gap}",
                row[3]
            );
            assert!(
                (row[4] - mean).abs() < 1e-4,
                "mean {i}→{j}: {} vs {mean}",
                row[4]
            );
        }
    }
}

#[test]
fn a_second_capture_of_the_same_surface_beats_the_centroid_but_does_not_match_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 0, 3);
    let grouping = artigraph::cloud::GroupingConfig::new()
        .with_num_groups(16)
        .with_group_size(16);
    let capture = CaptureConfig::new().with_num_points(256);
    let mut rng = pose_rng(2, model.object.id(), 0);
    let floor = artigraph::cloud::chamfer_floor(&model, &capture, &grouping, &mut rng).unwrap();
    assert_eq!(floor.groups, 16);
    // Independent samples of one surface lie closer than the centre does, yet not on the same points.
    assert!(floor.resample > 0.0, "{floor:?}");
    assert!(floor.ratio() < 0.8, "{floor:?}");
    // A config that turns its clouds gets the same floor: two captures at different headings would measure the
    // turn, not the resampling.
    let turned = capture.clone().with_random_yaw(Some(true));
    let mut rng = pose_rng(2, model.object.id(), 0);
    let again = artigraph::cloud::chamfer_floor(&model, &turned, &grouping, &mut rng).unwrap();
    assert_eq!(again, floor);
}

#[test]
fn a_turned_capture_is_the_same_cloud_turned_about_z_with_its_joint_axes() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 0, 3);
    let q = vec![0.2; model.object.joints().len()];
    let capture = CaptureConfig::new().with_num_points(256);
    let table = common::name_table();
    let sample = |capture: &CaptureConfig| {
        let mut rng = pose_rng(5, model.object.id(), 0);
        let cloud = model.capture(&q, capture, &mut rng).unwrap();
        let yaw = cloud.yaw;
        (
            artigraph::graph::GraphSample::new(&model, cloud, &q, &table).unwrap(),
            yaw,
        )
    };
    let (plain, identity) = sample(&capture);
    let (turned, yaw) = sample(&capture.clone().with_random_yaw(Some(true)));
    assert_eq!(identity, nalgebra::UnitQuaternion::identity());
    assert!(yaw.angle() > 1e-3 && (yaw.axis().unwrap().z.abs() - 1.0).abs() < 1e-9);
    // Same labels, points turned (about the cloud's own centre, which the turn carries along).
    assert_eq!(plain.labels, turned.labels);
    let turn = |v: [f32; 3]| {
        let w = yaw * nalgebra::Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        [w.x as f32, w.y as f32, w.z as f32]
    };
    for (a, b) in plain.points.iter().zip(&turned.points) {
        let t = turn(*a);
        assert!((0..3).all(|k| (t[k] - b[k]).abs() < 1e-4), "{t:?} vs {b:?}");
    }
    for (a, b) in plain.edges.iter().zip(&turned.edges) {
        assert_eq!(a.axis.is_some(), b.axis.is_some());
        if let (Some(x), Some(y)) = (a.axis, b.axis) {
            let t = turn(x);
            assert!((0..3).all(|k| (t[k] - y[k]).abs() < 1e-5), "{t:?} vs {y:?}");
        }
        if let (Some(x), Some(y)) = (a.pivot, b.pivot) {
            let t = turn(x);
            assert!((0..3).all(|k| (t[k] - y[k]).abs() < 1e-4), "{t:?} vs {y:?}");
        }
    }
}

#[test]
fn a_capture_at_its_principal_heading_is_the_same_at_any_heading() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 0, 3);
    let q = vec![0.2; model.object.joints().len()];
    let capture = CaptureConfig::new()
        .with_num_points(256)
        .with_principal_heading(Some(true));
    let table = common::name_table();
    let sample = |capture: &CaptureConfig| {
        let mut rng = pose_rng(5, model.object.id(), 0);
        let cloud = model.capture(&q, capture, &mut rng).unwrap();
        artigraph::graph::GraphSample::new(&model, cloud, &q, &table).unwrap()
    };
    let own = sample(&capture);
    let turned = sample(&capture.clone().with_random_yaw(Some(true)));
    // Both clouds sit at their principal heading, so the random turn is undone, joint axes and pivots with it.
    let heading = artigraph::cloud::principal_heading(&own.points);
    assert!(
        heading.sin().abs() < 1e-4 && heading.cos() > 0.0,
        "{heading}"
    );
    assert_eq!(own.labels, turned.labels);
    for (a, b) in own.points.iter().zip(&turned.points) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-4), "{a:?} vs {b:?}");
    }
    let mut axes = 0;
    for (a, b) in own.edges.iter().zip(&turned.edges) {
        if let (Some(x), Some(y)) = (a.axis, b.axis) {
            assert!((0..3).all(|k| (x[k] - y[k]).abs() < 1e-4), "{x:?} vs {y:?}");
            axes += 1;
        }
        if let (Some(x), Some(y)) = (a.pivot, b.pivot) {
            assert!((0..3).all(|k| (x[k] - y[k]).abs() < 1e-4), "{x:?} vs {y:?}");
        }
    }
    assert!(axes > 0);
    // The object's own heading is not its principal one, so the turn did something.
    let plain = sample(&CaptureConfig::new().with_num_points(256));
    let moved = plain
        .points
        .iter()
        .zip(&own.points)
        .any(|(a, b)| (0..2).any(|k| (a[k] - b[k]).abs() > 1e-2));
    assert!(moved);
}

#[test]
fn a_slabs_directions_are_its_edges_and_its_normal() {
    // A door-like slab, 0.8 wide, 2 high, 0.04 thick, turned 30° about z, beside a part of one point.
    let (c, s) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
    let mut points = Vec::new();
    for a in 0..=20 {
        for b in 0..=40 {
            for t in [-0.02f32, 0.02] {
                let (x, y, z) = (a as f32 * 0.04 - 0.4, t, b as f32 * 0.05 - 1.0);
                points.push([c * x - s * y, s * x + c * y, z]);
            }
        }
    }
    let mut labels = vec![0u32; points.len()];
    points.push([3.0, 3.0, 3.0]);
    labels.push(1);
    let directions = artigraph::cloud::part_directions(&points, &labels, 2);
    let near = |v: [f32; 3], list: &[[f32; 3]]| {
        list.iter()
            .any(|d| (0..3).map(|k| v[k] * d[k]).sum::<f32>().abs() > 1.0 - 1e-5)
    };
    let (width, normal, up) = ([c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]);
    for v in [width, normal, up] {
        assert!(
            near(v, &directions[0][..3]),
            "{v:?} not in {:?}",
            directions[0]
        );
    }
    for v in [width, normal] {
        assert!(
            near(v, &directions[0][3..]),
            "{v:?} not in {:?}",
            directions[0]
        );
    }
    // As features: the height first, then the width, each with its largest component positive, then the
    // horizontal major axis at 30° as (cos 60°, sin 60°).
    let features = artigraph::cloud::part_direction_features(&points, &labels, 2);
    assert_eq!(features.len(), 2 * artigraph::cloud::PART_DIRECTION_DIM);
    let expected = [0.0, 0.0, 1.0, c, s, 0.0];
    assert!(
        (0..6).all(|k| (features[k] - expected[k]).abs() < 1e-4),
        "{features:?}"
    );
    assert!((features[9] - 0.5).abs() < 1e-4 && (features[10] - 0.75f32.sqrt()).abs() < 1e-4);
    // Too few points for a direction of its own: the frame's axes.
    assert_eq!(
        directions[1][..3],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    );
    // The nearest candidate to an axis read 20° off the hinge, turned to the reading's side.
    let read = [0.0, -20f32.to_radians().sin(), -20f32.to_radians().cos()];
    let snapped = artigraph::cloud::nearest_direction(
        read,
        artigraph::cloud::joint_axis_candidates(&directions, 1, 0),
    );
    assert!((snapped[2] + 1.0).abs() < 1e-5, "{snapped:?}");
}

#[test]
fn a_hinge_pivot_is_read_at_the_edge_beside_the_parent() {
    // A door slab at x in [-1, 0], y in [-0.04, 0], hinged about z at its edge x = 0 to a panel beside it at
    // x in [0, 1], y = -0.02: both sampled on grids, all heights z in [0, 1].
    let mut panel = Vec::new();
    let mut door = Vec::new();
    for a in 0..=10 {
        for b in 0..=10 {
            let (s, t) = (a as f32 / 10.0, b as f32 / 10.0);
            panel.push([s, -0.02, t]);
            door.extend([[-s, -0.04, t], [-s, 0.0, t]]);
        }
    }
    let axis = [0.0, 0.0, 1.0];
    let on_hinge = |p: [f32; 3]| p[0].abs() < 1e-4 && (-0.04 - 1e-4..=1e-4).contains(&p[1]);
    // The head's pivot 0.14 off the hinge, half-way up: the slab's edge at x = 0, at the predicted height.
    let pivot = artigraph::cloud::hinge_pivot(axis, [0.1, 0.1, 0.5], &panel, &door);
    assert!(
        on_hinge(pivot) && (pivot[2] - 0.5).abs() < 1e-5,
        "{pivot:?}"
    );
    // Predicted at the free edge, the parent pulls it to the hinge: the free edge is 1 from the panel.
    let far = artigraph::cloud::hinge_pivot(axis, [-1.0, -0.02, 0.5], &panel, &door);
    assert!(on_hinge(far), "{far:?}");
    // A child of one point has no cross-section: the prediction is kept.
    let kept = artigraph::cloud::hinge_pivot(axis, [0.1, 0.1, 0.5], &panel, &door[..1]);
    assert_eq!(kept, [0.1, 0.1, 0.5]);
    // A knob, as deep as it is wide across the axis, turns about its middle, not an edge: the prediction is kept.
    let knob: Vec<[f32; 3]> = (0..=10)
        .flat_map(|a| (0..=10).map(move |b| [-(a as f32) / 20.0, -(b as f32) / 25.0, 0.5]))
        .collect();
    let kept = artigraph::cloud::hinge_pivot(axis, [-0.5, 0.4, 0.5], &panel, &knob);
    assert_eq!(kept, [-0.5, 0.4, 0.5]);
}
