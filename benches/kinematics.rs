//! FK and FK+Jacobian of the Panda at batch 1, 64 and 1024, on one thread.
//!
//! `cargo bench --bench kinematics`; criterion prints configurations per second ("elem/s").
//! The goal: FK+Jacobian under 2 us per configuration at batch 1.

ngdf::use_mimalloc!();

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ngdf::kinematics::{FkWorkspace, SerialChain};
use ngdf::robot::Panda;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn configs(chain: &SerialChain, n: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    (0..n).map(|_| chain.dof_joints().map(|j| rng.random_range(j.lower..=j.upper)).collect()).collect()
}

fn kinematics(c: &mut Criterion) {
    let chain = Panda::chain().expect("Panda chain");
    let mut ws = FkWorkspace::new(&chain);
    let mut group = c.benchmark_group("panda");
    for batch in [1usize, 64, 1024] {
        let qs = configs(&chain, batch);
        group.throughput(Throughput::Elements(batch as u64));
        group.bench_with_input(BenchmarkId::new("fk", batch), &qs, |b, qs| {
            b.iter(|| {
                for q in qs {
                    chain.fk_into(black_box(q), &mut ws.frames);
                }
                black_box(ws.frames[9]);
            })
        });
        group.bench_with_input(BenchmarkId::new("fk_jacobian", batch), &qs, |b, qs| {
            b.iter(|| {
                for q in qs {
                    chain.fk_jacobian_into(black_box(q), &mut ws);
                }
                black_box(ws.jacobian[(0, 0)]);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
