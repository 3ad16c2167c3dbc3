//! The NGDF network on this machine, all in one run so that the ratios compare like with like:
//! - train-step samples per second (forward, backward, Adam) of the 8 x 512 network (or
//!   NGDF_BENCH_NET's) at batch
//!   20, 256 and 1024: candle's autograd (the reference), the fused step (`model::fused`) and
//!   PyTorch on the same network, batch and threads (benches/pytorch_train_step.py; skipped with
//!   a message where PyTorch is missing: scripts/setup-torch.sh);
//! - the GEMM rate of one 256 x 512 x 512 product (the `gemm` crate both candle paths use) and
//!   the fused step's share of it;
//! - where a step's time goes, for both engines.
//!
//! The field's value and pose gradient (the frozen network at inference): `benches/field.rs`.
//!
//! `cargo bench --bench train_step` (RAYON_NUM_THREADS sets the threads, default 2;
//! NGDF_PYTHON the interpreter, default ~/.cache/ngdf/torch-venv/bin/python, else python3;
//! NGDF_BENCH_SECONDS the seconds per row, default 4; NGDF_BENCH_NET the network as LAYERSxWIDTH,
//! default 8x512, e.g. 4x256 for Table II's fields: PyTorch's script reads it too).

ngdf::use_mimalloc!();

use std::time::Instant;

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use ngdf::model::named_vars;
use ngdf::model::net::init::seeded_init;
use ngdf::model::net::ngdf::{NgdfConfig, NgdfNet};
use ngdf::model::optim::{Adam, AdamOptions};
use ngdf::model::train::fused::{FusedNgdf, StepProfile};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Multiply-adds of one sample's forward pass, times 2 (FLOP), times 3 (forward, weight and
/// input gradients).
fn train_flop_per_sample(c: &NgdfConfig) -> f64 {
    let macs = (7 + c.latent_dim) * c.hidden + (c.layers - 1) * c.hidden * c.hidden + c.hidden * 5;
    6.0 * macs as f64
}

/// The network benched: NGDF_BENCH_NET (LAYERSxWIDTH), else the paper's 8 x 512.
fn bench_config() -> NgdfConfig {
    let Ok(net) = std::env::var("NGDF_BENCH_NET") else { return NgdfConfig::default() };
    let parsed = net.split_once('x').and_then(|(l, h)| Some((l.parse().ok()?, h.parse().ok()?)));
    let Some((layers, hidden)) = parsed else {
        panic!("NGDF_BENCH_NET={net}: give LAYERSxWIDTH, e.g. 4x256")
    };
    NgdfConfig { layers, hidden, ..NgdfConfig::default() }
}

fn network() -> (VarMap, NgdfNet) {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &Device::Cpu);
    let net = NgdfNet::new(bench_config(), vb).expect("net");
    seeded_init(&varmap, "", 0).expect("init");
    (varmap, net)
}

fn data(batch: usize) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(batch as u64);
    (
        (0..batch * 775).map(|_| rng.random_range(-1f32..1.0)).collect(),
        (0..batch * 5).map(|_| rng.random_range(0f32..1.0)).collect(),
    )
}

/// Runs `step` for `seconds` after 5 warm-up calls; steps per second.
fn rate(seconds: f64, mut step: impl FnMut()) -> f64 {
    for _ in 0..5 {
        step();
    }
    let (start, mut steps) = (Instant::now(), 0u64);
    while start.elapsed().as_secs_f64() < seconds {
        step();
        steps += 1;
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

/// The reference's steps per second, and its mean time per step (s) in forward + loss,
/// backward and Adam.
fn reference(batch: usize, seconds: f64) -> (f64, [f64; 3]) {
    let (varmap, net) = network();
    let mut adam = Adam::new(named_vars(&varmap), AdamOptions::default()).expect("adam");
    let (x, y) = data(batch);
    let x = Tensor::from_vec(x, (batch, 775), &Device::Cpu).expect("x");
    let y = Tensor::from_vec(y, (batch, 5), &Device::Cpu).expect("y");
    let (mut split, mut calls) = ([0.0; 3], 0u64);
    let steps = rate(seconds, || {
        calls += 1;
        let t = Instant::now();
        let loss = (net.forward(&x).unwrap() - &y).unwrap().abs().unwrap().mean_all().unwrap();
        std::hint::black_box(loss.to_scalar::<f32>().unwrap());
        let t1 = Instant::now();
        let grads = loss.backward().unwrap();
        let t2 = Instant::now();
        adam.step(&grads).unwrap();
        split[0] += (t1 - t).as_secs_f64();
        split[1] += (t2 - t1).as_secs_f64();
        split[2] += t2.elapsed().as_secs_f64();
    });
    (steps, split.map(|t| t / calls as f64))
}

fn fused(batch: usize, seconds: f64) -> (f64, StepProfile) {
    let (varmap, _net) = network();
    let mut f = FusedNgdf::new(bench_config(), &varmap, AdamOptions::default()).expect("fused");
    let (x, y) = data(batch);
    f.profile = Some(StepProfile::default());
    let steps = rate(seconds, || {
        std::hint::black_box(f.forward_loss(&x, &y, batch).unwrap());
        f.backward_step().unwrap();
    });
    (steps, f.profile.expect("profile"))
}

/// GFLOP/s of `dst (m x n) = a (m x k) b (k x n)`, all row-major, on `threads`.
fn gemm_rate(m: usize, n: usize, k: usize, threads: usize, seconds: f64) -> f64 {
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0f32; m * n];
    let par = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    let calls = rate(seconds, || unsafe {
        // SAFETY: every stride stays inside the three buffers, which do not alias.
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.as_ptr(),
            1,
            k as isize,
            b.as_ptr(),
            1,
            n as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            par,
        );
    });
    std::hint::black_box(&c);
    calls * 2.0 * (m * n * k) as f64 / 1e9
}

/// GFLOP/s of the toolkit's product (`model::kernels::matmul`) with `tasks` pieces per thread.
fn matmul_rate(m: usize, n: usize, k: usize, threads: usize, tasks: usize, seconds: f64) -> f64 {
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0f32; m * n];
    let calls = rate(seconds, || {
        ngdf::model::kernels::matmul::matmul_split(
            tasks,
            threads,
            (m, n, k),
            &mut c,
            (1, n),
            &a,
            (1, k),
            &b,
            (1, n),
        )
    });
    std::hint::black_box(&c);
    calls * 2.0 * (m * n * k) as f64 / 1e9
}

fn python() -> String {
    if let Ok(p) = std::env::var("NGDF_PYTHON") {
        return p;
    }
    let venv = std::path::PathBuf::from(std::env::var("HOME").unwrap_or_default())
        .join(".cache/ngdf/torch-venv/bin/python");
    if venv.is_file() { venv.display().to_string() } else { "python3".into() }
}

fn main() {
    ngdf::model::flush_subnormals();
    let threads = candle_core::utils::get_num_threads();
    let seconds: f64 = std::env::var("NGDF_BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(4.0);
    let config = bench_config();
    let batches = [20usize, 256, 1024];
    println!(
        "NGDF network 775 -> {} x {} -> 5, L1 + Adam; {threads} threads; {seconds} s per row; {}",
        config.layers,
        config.hidden,
        ngdf::io::cpu_model()
    );
    println!(
        "AVX-512 in gemm: {}\n",
        if cfg!(target_arch = "x86_64") && std::arch::is_x86_feature_detected!("avx512f") {
            "yes"
        } else {
            "no"
        }
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/pytorch_train_step.py");
    let mut args = vec![script.to_string(), threads.to_string(), seconds.to_string()];
    args.extend(batches.iter().map(|b| b.to_string()));
    let torch = std::process::Command::new(python())
        .args(&args)
        .env("OMP_NUM_THREADS", threads.to_string())
        .env("NGDF_BENCH_NET", format!("{}x{}", config.layers, config.hidden))
        .output();
    let torch_text = match &torch {
        Ok(out) => String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
        Err(e) => format!("skip: could not run {}: {e}", python()),
    };
    let torch_rate = |batch: usize| -> Option<f64> {
        torch_text.lines().find_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 4 && w[0] == "batch" && w[1] == batch.to_string())
                .then(|| w[3].parse().ok())
                .flatten()
        })
    };
    let gemm = gemm_rate(256, 512, 512, threads, seconds / 2.0);
    let flop = train_flop_per_sample(&config);
    println!(
        "| batch | reference samples/s | fused samples/s | PyTorch samples/s | reference / PyTorch | fused / PyTorch | fused GFLOP/s | share of GEMM rate |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut profiles = Vec::new();
    for batch in batches {
        let (r, r_split) = reference(batch, seconds);
        let (f, f_prof) = fused(batch, seconds);
        let (r, f) = (r * batch as f64, f * batch as f64);
        let gflops = f * flop / 1e9;
        let t = torch_rate(batch);
        let ratio = |x: f64| t.map_or("-".into(), |t| format!("{:.2}", x / t));
        println!(
            "| {batch} | {r:.0} | {f:.0} | {} | {} | {} | {gflops:.0} | {:.0}% |",
            t.map_or("-".into(), |t| format!("{t:.0}")),
            ratio(r),
            ratio(f),
            100.0 * gflops / gemm
        );
        profiles.push((batch, r_split, f_prof));
    }
    println!("\nGEMM 256 x 512 x 512 (gemm crate, {threads} threads): {gemm:.0} GFLOP/s");
    println!("\nProducts m x 512 x 512 (GFLOP/s): one thread; gemm's split; 1, 2 and 4 pieces per thread\n");
    println!("| m | 1 thread | gemm split | 1 piece | 2 pieces | 4 pieces |");
    println!("|---|---|---|---|---|---|");
    for m in [1usize, 8, 20, 50, 256, 1024] {
        let r = |threads, tasks| matmul_rate(m, 512, 512, threads, tasks, seconds / 8.0);
        println!(
            "| {m} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            r(1, 0),
            r(threads, 0),
            r(threads, 1),
            r(threads, 2),
            r(threads, 4)
        );
    }
    if let Some(line) = torch_text.lines().find(|l| l.starts_with("skip") || l.starts_with("torch")) {
        println!("PyTorch: {line}");
    }
    for l in torch_text.lines().filter(|l| l.starts_with("gemm ")) {
        let w: Vec<&str> = l.split_whitespace().collect();
        if let (Some(m), Some(r)) = (w.get(1), w.get(3)) {
            println!("PyTorch GEMM {m} x 512 x 512: {r} GFLOP/s");
        }
    }
    println!("\nWhere a step's time goes (ms per step)\n");
    println!("| batch | engine | forward | backward | Adam | total |");
    println!("|---|---|---|---|---|---|");
    for (batch, r, f) in &profiles {
        println!(
            "| {batch} | reference | {:.2} (with the loss) | {:.2} (autograd) | {:.2} | {:.2} |",
            1e3 * r[0],
            1e3 * r[1],
            1e3 * r[2],
            1e3 * r.iter().sum::<f64>()
        );
        let per = |x: f64| 1e3 * x / (f.steps as f64).max(1.0);
        println!(
            "| {batch} | fused | {:.2} GEMM + {:.2} element-wise | {:.2} GEMM | {:.2} | {:.2} |",
            per(f.forward_gemm),
            per(f.elementwise),
            per(f.backward_gemm),
            per(f.adam),
            per(f.forward_gemm + f.backward_gemm + f.adam + f.elementwise)
        );
    }
    println!(
        "(fused: element-wise = bias, scale, ReLU, softplus, loss and their gradients, column sums, forward and backward together)\n"
    );

    // A second job on the machine: one thread spinning beside the step, as another process on
    // one of the cores would.
    println!("Beside a second job (one busy thread), train step at batch 256, samples/s\n");
    println!("| engine, product split | quiet | beside a busy thread | slowdown |");
    println!("|---|---|---|---|");
    let default_tasks = ngdf::model::kernels::matmul::tasks_per_thread();
    for (name, tasks) in [
        ("reference (candle)", usize::MAX),
        ("fused, gemm's own split", 0),
        ("fused, 1 piece per thread", 1),
        ("fused, 4 pieces per thread", 4),
    ] {
        ngdf::model::kernels::matmul::set_tasks_per_thread(if tasks == usize::MAX {
            default_tasks
        } else {
            tasks
        });
        let run = || {
            if tasks == usize::MAX {
                reference(256, seconds).0 * 256.0
            } else {
                fused(256, seconds).0 * 256.0
            }
        };
        let quiet = run();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let spinner = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        };
        let busy = run();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        spinner.join().expect("spinner");
        println!("| {name} | {quiet:.0} | {busy:.0} | {:.2}x |", quiet / busy);
    }
    ngdf::model::kernels::matmul::set_tasks_per_thread(default_tasks);
}
