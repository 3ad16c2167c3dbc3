//! Adam (Kingma and Ba) on rows of plain numbers: the planner's waypoints and the level-set
//! optimiser's poses. The network's Adams (over candle tensors, and the fused f32 pass) are in
//! `model::train`; this is the one scalar form.

/// Adam's moments over `n` rows of `N` numbers, and its settings.
#[derive(Debug, Clone)]
pub struct Adam<const N: usize> {
    m: Vec<[f64; N]>,
    v: Vec<[f64; N]>,
    /// The moment decays `(beta1, beta2)`.
    pub betas: (f64, f64),
    /// The denominator guard.
    pub eps: f64,
}

impl<const N: usize> Adam<N> {
    /// Zero moments over `rows` rows.
    pub fn new(rows: usize, betas: (f64, f64), eps: f64) -> Self {
        Adam { m: vec![[0.0; N]; rows], v: vec![[0.0; N]; rows], betas, eps }
    }

    /// One step down the gradient `g` at iteration `t` (1-based) with step size `lr`: for each
    /// number, `m = b1 m + (1 - b1) g`, `v = b2 v + (1 - b2) g^2`, and
    /// `x -= lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)`. Rows past the shorter of `g`
    /// and `x` are left alone.
    pub fn step(&mut self, g: &[[f64; N]], t: usize, lr: f64, x: &mut [[f64; N]]) {
        let (b1, b2) = self.betas;
        let (c1, c2) = (1.0 - b1.powi(t as i32), 1.0 - b2.powi(t as i32));
        for ((g, x), (m, v)) in g.iter().zip(x.iter_mut()).zip(self.m.iter_mut().zip(self.v.iter_mut())) {
            for k in 0..N {
                m[k] = b1 * m[k] + (1.0 - b1) * g[k];
                v[k] = b2 * v[k] + (1.0 - b2) * g[k] * g[k];
                x[k] -= lr * (m[k] / c1) / ((v[k] / c2).sqrt() + self.eps);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_number_by_the_learning_rate_against_its_gradient_sign() {
        // At t = 1 the bias-corrected moments are g and g^2: the step is lr g / (|g| + eps).
        let mut adam = Adam::<2>::new(1, (0.9, 0.999), 0.0);
        let mut x = [[1.0, -2.0]];
        adam.step(&[[3.0, -0.5]], 1, 0.1, &mut x);
        assert!((x[0][0] - 0.9).abs() < 1e-12 && (x[0][1] + 1.9).abs() < 1e-12, "{x:?}");
    }

    #[test]
    fn descends_a_quadratic_to_its_minimum() {
        let mut adam = Adam::<1>::new(1, (0.9, 0.999), 1e-8);
        let mut x = [[5.0]];
        for t in 1..=3000 {
            let g = [[2.0 * (x[0][0] - 1.5)]];
            adam.step(&g, t, 0.05, &mut x);
        }
        assert!((x[0][0] - 1.5).abs() < 1e-3, "{x:?}");
    }
}
