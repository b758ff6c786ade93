//! SDF samples for the A-SDF baseline: winding-number signs, distances against a box's analytic SDF, meshes with
//! holes, the on-disk cache.

mod common;

use artigraph::asset::TriMesh;
use artigraph::asset::synthetic::Category;
use artigraph::cloud::sample_state;
use artigraph::graph::pose_rng;
use artigraph::sdf::{PosedMesh, SdfSamples, SdfSamplesConfig, winding_number};
use nalgebra::{Point3, Vector3};
use rand::{RngExt, SeedableRng};

/// The box [-h, h] as 12 outward-facing triangles; `skip` drops the two triangles of one face (0..6).
fn box_mesh(h: [f64; 3], skip: Option<usize>) -> TriMesh {
    let vertices: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -h[0] } else { h[0] },
                if i & 2 == 0 { -h[1] } else { h[1] },
                if i & 4 == 0 { -h[2] } else { h[2] },
            )
        })
        .collect();
    let faces: [[u32; 4]; 6] = [
        [0, 2, 6, 4], // -x
        [1, 5, 7, 3], // +x
        [0, 4, 5, 1], // -y
        [2, 3, 7, 6], // +y
        [0, 1, 3, 2], // -z
        [4, 6, 7, 5], // +z
    ];
    let mut triangles = Vec::new();
    for (f, q) in faces.iter().enumerate() {
        if skip == Some(f) {
            continue;
        }
        for mut t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            // Outward: the normal points away from the centre.
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            if (b - a)
                .cross(&(c - a))
                .dot(&(a.coords + b.coords + c.coords))
                < 0.0
            {
                t.swap(1, 2);
            }
            triangles.push(t);
        }
    }
    TriMesh {
        vertices,
        triangles,
    }
}

fn soup(mesh: &TriMesh) -> Vec<[Point3<f64>; 3]> {
    (0..mesh.triangles.len())
        .map(|t| mesh.triangle(t))
        .collect()
}

#[test]
fn the_winding_number_of_a_cube_is_one_inside_and_zero_outside() {
    let cube = soup(&box_mesh([1.0; 3], None));
    for p in [[0.0, 0.0, 0.0], [0.9, -0.9, 0.5], [-0.2, 0.99, -0.99]] {
        let w = winding_number(&Point3::from(p), &cube);
        assert!((w - 1.0).abs() < 1e-9, "inside {p:?}: {w}");
    }
    for p in [[1.5, 0.0, 0.0], [3.0, 3.0, -3.0], [0.0, -1.01, 0.0]] {
        let w = winding_number(&Point3::from(p), &cube);
        assert!(w.abs() < 1e-9, "outside {p:?}: {w}");
    }
    let mesh = PosedMesh::from_mesh(box_mesh([1.0; 3], None));
    assert!(mesh.signed_distance(&Point3::origin()) < 0.0);
    assert!(mesh.signed_distance(&Point3::new(2.0, 0.0, 0.0)) > 0.0);
}

#[test]
fn signed_distances_match_the_analytic_sdf_of_a_box() {
    let h = Vector3::new(0.5, 0.3, 0.2);
    let mesh = PosedMesh::from_mesh(box_mesh([h.x, h.y, h.z], None));
    let analytic = |p: &Point3<f64>| {
        let q = p.coords.abs() - h;
        q.sup(&Vector3::zeros()).norm() + q.max().min(0.0)
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    for _ in 0..500 {
        let p = Point3::from(Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)));
        let (got, want) = (mesh.signed_distance(&p), analytic(&p));
        assert!((got - want).abs() < 1e-9, "{p:?}: {got} vs {want}");
    }
}

#[test]
fn a_mesh_with_a_hole_keeps_its_inside_where_most_of_it_surrounds_the_point() {
    // The top face removed: the centre sees five of six faces, w = 5/6.
    let open = soup(&box_mesh([1.0; 3], Some(5)));
    let w = winding_number(&Point3::origin(), &open);
    assert!((w - 5.0 / 6.0).abs() < 1e-9, "{w}");
    let mesh = PosedMesh::from_mesh(box_mesh([1.0; 3], Some(5)));
    assert!(mesh.signed_distance(&Point3::origin()) < 0.0);
    // Just above the hole, most of the box lies below: the sign is a guess there, and w says less than a half.
    assert!(winding_number(&Point3::new(0.0, 0.0, 1.2), &open) < 0.5);
}

#[test]
fn samples_of_a_posed_cabinet_hug_its_surface_and_survive_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let model = common::synthetic_model(dir.path(), Category::StorageFurniture, 0, 5);
    let mut rng = pose_rng(0, model.object.id(), 0);
    let q = sample_state(&model.object, &mut rng);
    let config = SdfSamplesConfig::new()
        .with_near_surface(400)
        .with_uniform(100);
    let posed = PosedMesh::new(&model, &q);
    let samples = posed.samples(&config, &mut rng).unwrap();
    assert_eq!(samples.points.len(), 500);
    assert_eq!(samples.sdf.len(), 500);
    let (lo, hi) = posed.bounds().unwrap();
    let radius = ((hi - lo).norm() / 2.0) as f32;
    // Near-surface points are displaced by at most a few standard deviations (0.05 of the radius).
    assert!(samples.sdf[..400].iter().all(|d| d.abs() < 0.25 * radius));
    // A closed cabinet: some near-surface samples fall inside, and the padded box's corners are outside.
    assert!(samples.sdf[..400].iter().any(|&d| d < 0.0));
    assert!(samples.sdf[400..].iter().any(|&d| d > 0.0));

    let path = dir.path().join("pose0.sdf");
    let cached = SdfSamples::cached(&path, || Ok(samples.clone())).unwrap();
    assert_eq!(cached, samples);
    let again = SdfSamples::cached(&path, || panic!("the cache should have been read")).unwrap();
    assert_eq!(again, samples);

    std::fs::write(&path, b"ARTISDF1 truncated").unwrap();
    let err = SdfSamples::load(&path).unwrap_err().to_string();
    assert!(err.contains("pose0.sdf"), "{err}");
}
