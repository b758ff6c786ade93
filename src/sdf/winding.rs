//! The generalised winding number of a triangle soup at a point.

use nalgebra::Point3;

/// The signed solid angle that triangle (a, b, c) subtends at `p` (Van Oosterom and Strackee, 1983): positive when
/// `p` sees the triangle's back, the inside of a mesh with outward, counter-clockwise faces.
pub fn triangle_solid_angle(p: &Point3<f64>, [a, b, c]: &[Point3<f64>; 3]) -> f64 {
    let (a, b, c) = (a - p, b - p, c - p);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(&c));
    let denominator = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
    2.0 * numerator.atan2(denominator)
}

/// Σ solid angles / 4π: 1 inside a closed, outward-oriented mesh, 0 outside, fractional near holes.
pub fn winding_number(p: &Point3<f64>, triangles: &[[Point3<f64>; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| triangle_solid_angle(p, t))
        .sum::<f64>()
        / (4.0 * std::f64::consts::PI)
}
