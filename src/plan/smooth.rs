//! The smoothness cost of CHOMP (docs/planner.md 5.1): finite differences over `dt` with the fixed
//! start and end anchor, `F_s = 1/2 sum_{i=1}^{n+1} |(xi_i - xi_{i-1}) / dt|^2`, its gradient
//! `A xi + D^T e` with `A = tridiag(-1, 2, -1) / dt^2`, and `A^-1` in closed form (the metric
//! the planner's steps are taken in).

use super::trajectory::Trajectory;
use crate::robot::{ARM_DOF, ArmConfig};
use crate::{Error, Result};

/// The smoothness metric of `n` waypoints `dt` apart.
#[derive(Debug, Clone)]
pub struct Smoothness {
    n: usize,
    dt: f64,
    /// Row-major `A^-1` (n x n).
    a_inv: Vec<f64>,
}

impl Smoothness {
    /// The metric of `n >= 1` waypoints at time step `dt > 0` (s).
    pub fn new(n: usize, dt: f64) -> Result<Self> {
        if n == 0 {
            return Err(Error::invalid("smoothness waypoints", "0 is not at least 1"));
        }
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::invalid("waypoint time step", format!("{dt} s is not a positive time")));
        }
        let a_inv = (0..n * n).map(|k| Self::a_inv_entry_of(n, dt, k / n, k % n)).collect();
        Ok(Smoothness { n, dt, a_inv })
    }

    /// `(A^-1)_{ij}` for 0-based `i, j`: `dt^2 min(i,j) (n + 1 - max(i,j)) / (n + 1)` in the
    /// 1-based indices.
    fn a_inv_entry_of(n: usize, dt: f64, i: usize, j: usize) -> f64 {
        let (i, j) = (i + 1, j + 1);
        dt * dt * (i.min(j) * (n + 1 - i.max(j))) as f64 / (n + 1) as f64
    }

    /// Waypoints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Time between waypoints (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `(A^-1)_{ij}`, 0-based.
    pub fn a_inv_entry(&self, i: usize, j: usize) -> f64 {
        self.a_inv[i * self.n + j]
    }

    /// `(A)_{ij}`, 0-based.
    pub fn a_entry(&self, i: usize, j: usize) -> f64 {
        let s = 1.0 / (self.dt * self.dt);
        if i == j {
            2.0 * s
        } else if i.abs_diff(j) == 1 {
            -s
        } else {
            0.0
        }
    }

    /// `F_s` of a trajectory (unweighted).
    pub fn cost(&self, t: &Trajectory) -> f64 {
        let mut sum = 0.0;
        let mut prev = &t.start;
        for q in t.waypoints.iter().chain(std::iter::once(&t.anchor)) {
            sum += (0..ARM_DOF).map(|j| ((q[j] - prev[j]) / self.dt).powi(2)).sum::<f64>();
            prev = q;
        }
        0.5 * sum
    }

    /// `grad F_s = A xi + D^T e` into `out` (one row per waypoint).
    pub fn gradient_into(&self, t: &Trajectory, out: &mut [ArmConfig]) {
        debug_assert_eq!(out.len(), self.n);
        let s = 1.0 / (self.dt * self.dt);
        let w = &t.waypoints;
        for i in 0..self.n {
            let before = if i == 0 { &t.start } else { &w[i - 1] };
            let after = if i + 1 == self.n { &t.anchor } else { &w[i + 1] };
            out[i] = std::array::from_fn(|j| (2.0 * w[i][j] - before[j] - after[j]) * s);
        }
    }

    /// `out = A^-1 g`, column by column.
    pub fn apply_a_inv(&self, g: &[ArmConfig], out: &mut [ArmConfig]) {
        debug_assert!(g.len() == self.n && out.len() == self.n);
        for (i, o) in out.iter_mut().enumerate() {
            let row = &self.a_inv[i * self.n..(i + 1) * self.n];
            let mut acc = [0.0; ARM_DOF];
            for (a, gk) in row.iter().zip(g) {
                for j in 0..ARM_DOF {
                    acc[j] += a * gk[j];
                }
            }
            *o = acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_form_inverse_inverts_a() {
        let s = Smoothness::new(30, 0.1).unwrap();
        for i in 0..30 {
            for j in 0..30 {
                let p: f64 = (0..30).map(|k| s.a_entry(i, k) * s.a_inv_entry(k, j)).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p - want).abs() < 1e-12, "(A A^-1)[{i}][{j}] = {p}");
            }
        }
        // Its column 30 (1-based) is 0.01 i / 31, the path of a goal gradient (docs/planner.md 5.1).
        for i in 0..30 {
            assert!((s.a_inv_entry(i, 29) - 0.01 * (i + 1) as f64 / 31.0).abs() < 1e-15);
        }
    }

    #[test]
    fn the_preconditioned_gradient_points_from_the_straight_line() {
        // A^-1 grad F_s = xi - xi_lin, xi_lin_i = start + i/(n+1) (anchor - start).
        let start = [0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.7];
        let anchor = [0.5, 0.2, -0.3, -1.5, -0.2, 2.0, 0.1];
        let mut t = Trajectory::smoothstep(start, anchor, 30).unwrap();
        for (i, q) in t.waypoints.iter_mut().enumerate() {
            for (j, v) in q.iter_mut().enumerate() {
                *v += 0.05 * ((i * 7 + j) as f64).sin();
            }
        }
        let s = Smoothness::new(30, 0.1).unwrap();
        let mut g = vec![[0.0; 7]; 30];
        let mut u = vec![[0.0; 7]; 30];
        s.gradient_into(&t, &mut g);
        s.apply_a_inv(&g, &mut u);
        for (i, (ui, wi)) in u.iter().zip(&t.waypoints).enumerate() {
            for j in 0..7 {
                let lin = start[j] + (i + 1) as f64 / 31.0 * (anchor[j] - start[j]);
                assert!((ui[j] - (wi[j] - lin)).abs() < 1e-12, "row {i} joint {j}");
            }
        }
        // The gradient is the cost's: central differences.
        let h = 1e-6;
        for (i, j) in [(0, 0), (14, 3), (29, 6)] {
            let mut up = t.clone();
            up.waypoints[i][j] += h;
            let mut down = t.clone();
            down.waypoints[i][j] -= h;
            let fd = (s.cost(&up) - s.cost(&down)) / (2.0 * h);
            assert!((fd - g[i][j]).abs() < 1e-5 * g[i][j].abs().max(1.0), "{fd} vs {}", g[i][j]);
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(Smoothness::new(0, 0.1).is_err());
        assert!(Smoothness::new(30, 0.0).is_err());
        assert!(Smoothness::new(30, f64::NAN).is_err());
    }
}
