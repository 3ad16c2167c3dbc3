//! Seeded initialisation of a model's variables. candle's CPU generator cannot be seeded, so
//! every variable is written from the toolkit's own generator instead, in name order: weights
//! (`weight`, `weight_v`) and biases uniform in +-1/sqrt(fan in) (PyTorch's default for linear
//! layers), weight-norm gains `weight_g` set to the row norms of their `weight_v` (so the
//! initial weight is `v`, as PyTorch's `weight_norm` starts).

use candle_core::Tensor;
use candle_nn::VarMap;
use rand::Rng;

use crate::Result;
use crate::model::candle_err;

/// Overwrites every variable of `varmap` whose name starts with `prefix` from `seed`.
pub fn seeded_init(varmap: &VarMap, prefix: &str, seed: u64) -> Result<()> {
    seeded_init_with(varmap, prefix, seed, 1.0)
}

/// [`seeded_init`] with weight bounds of `sqrt(6 / fan in)` (Kaiming's for ReLU), which keep
/// the activations' scale through deep stacks without normalisation layers (the VN encoder:
/// with PyTorch's default bounds its latent came out 1e-4 of its input).
pub fn seeded_init_kaiming(varmap: &VarMap, prefix: &str, seed: u64) -> Result<()> {
    seeded_init_with(varmap, prefix, seed, 6f64.sqrt())
}

/// Weights and biases uniform in +-`gain`/sqrt(fan in).
fn seeded_init_with(varmap: &VarMap, prefix: &str, seed: u64, gain: f64) -> Result<()> {
    let vars = varmap.data().lock().expect("varmap lock");
    let mut names: Vec<&String> = vars.keys().filter(|k| k.starts_with(prefix)).collect();
    names.sort();
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    let fan_in = |name: &str| -> Option<usize> {
        let stem = name.rsplit_once('.').map_or("", |(s, _)| s);
        ["weight", "weight_v"].iter().find_map(|w| vars.get(&format!("{stem}.{w}")).map(|v| v.dims()[1]))
    };
    for name in &names {
        let var = &vars[*name];
        let leaf = name.rsplit('.').next().unwrap_or("");
        if leaf == "weight_g" {
            continue;
        }
        let fan =
            if leaf == "bias" { fan_in(name).unwrap_or(1) } else { var.dims().get(1).copied().unwrap_or(1) };
        let bound = if leaf == "bias" { 1.0 } else { gain } / (fan.max(1) as f64).sqrt();
        let n = var.elem_count();
        let values: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..bound) as f32).collect();
        let t = Tensor::from_vec(values, var.shape(), var.device()).map_err(candle_err("initial values"))?;
        var.set(&t).map_err(candle_err(name))?;
    }
    for name in names.iter().filter(|n| n.ends_with(".weight_g")) {
        let stem = name.trim_end_matches(".weight_g");
        let v = vars[&format!("{stem}.weight_v")].as_tensor().clone();
        let norm = v.sqr().and_then(|s| s.sum_keepdim(1)).and_then(|s| s.sqrt()).map_err(candle_err(name))?;
        vars[*name].set(&norm).map_err(candle_err(name))?;
    }
    Ok(())
}
