//! Analytic signed distances (m; negative inside) for the procedural families: solids of
//! revolution from a meridian polygon, and the torus of a mug handle.

/// Signed distance from `p` to a simple polygon (vertices in order, either winding); exact.
pub fn polygon_2d(p: [f64; 2], v: &[[f64; 2]]) -> f64 {
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let mut d = dot(sub(p, v[0]), sub(p, v[0]));
    let mut s = 1.0;
    let mut j = v.len() - 1;
    for i in 0..v.len() {
        let e = sub(v[j], v[i]);
        let w = sub(p, v[i]);
        let t = (dot(w, e) / dot(e, e)).clamp(0.0, 1.0);
        let b = [w[0] - e[0] * t, w[1] - e[1] * t];
        d = d.min(dot(b, b));
        let c = [p[1] >= v[i][1], p[1] < v[j][1], e[0] * w[1] > e[1] * w[0]];
        if c.iter().all(|&x| x) || c.iter().all(|&x| !x) {
            s = -s;
        }
        j = i;
    }
    s * d.sqrt()
}

/// A solid of revolution about z: `half_profile` lists (r, z) points with r >= 0 from the
/// bottom of the axis around to its top (the axis itself is not a surface). It is mirrored to
/// the full meridian section, so the distance is exact near the axis too.
#[derive(Debug, Clone)]
pub struct Revolved {
    section: Vec<[f64; 2]>,
}

impl Revolved {
    /// From the right half of the meridian section, (r, z) in order, r >= 0, starting and
    /// ending on the axis side (the first and last points are joined through their mirrors).
    pub fn new(half_profile: &[[f64; 2]]) -> Self {
        let mut section: Vec<[f64; 2]> = half_profile.to_vec();
        section.extend(half_profile.iter().rev().map(|&[r, z]| [-r, z]));
        Revolved { section }
    }

    /// Signed distance at `p` (m).
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        polygon_2d([(p[0] * p[0] + p[1] * p[1]).sqrt(), p[2]], &self.section)
    }
}

/// A torus in the x-z plane (its axis along y) centred at `centre`: major radius `a`, tube
/// radius `b`.
pub fn torus_xz(p: [f64; 3], centre: [f64; 3], a: f64, b: f64) -> f64 {
    let (dx, dy, dz) = (p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]);
    let ring = (dx * dx + dz * dz).sqrt() - a;
    (ring * ring + dy * dy).sqrt() - b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_distances_are_exact() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!((polygon_2d([0.5, 0.5], &sq) + 0.5).abs() < 1e-12);
        assert!((polygon_2d([2.0, 0.5], &sq) - 1.0).abs() < 1e-12);
        assert!((polygon_2d([2.0, 2.0], &sq) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn revolved_cylinder_is_exact_near_the_axis() {
        let cyl = Revolved::new(&[[0.05, 0.0], [0.05, 0.1]]);
        assert!((cyl.distance([0.0, 0.0, 0.05]) + 0.05).abs() < 1e-12, "centre is 5 cm deep");
        assert!((cyl.distance([0.01, 0.0, 0.05]) + 0.04).abs() < 1e-12);
        assert!((cyl.distance([0.0, 0.08, 0.05]) - 0.03).abs() < 1e-12);
        assert!((cyl.distance([0.0, 0.0, 0.13]) - 0.03).abs() < 1e-12);
    }

    #[test]
    fn torus_distance() {
        let c = [0.0; 3];
        assert!((torus_xz([0.03, 0.0, 0.0], c, 0.03, 0.01) + 0.01).abs() < 1e-12);
        assert!((torus_xz([0.0, 0.0, 0.0], c, 0.03, 0.01) - 0.02).abs() < 1e-12);
        assert!((torus_xz([0.03, 0.02, 0.0], c, 0.03, 0.01) - 0.01).abs() < 1e-12);
    }
}
