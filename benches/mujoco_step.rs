//! MuJoCo steps per second for the small contact scene (the falling box), on one thread.
//!
//! `cargo bench --bench mujoco_step`; criterion prints the throughput in steps/s ("elem/s").

ngdf::use_mimalloc!();

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ngdf::sim::selftest;

fn falling_box(c: &mut Criterion) {
    let scene = selftest::falling_box_scene().expect("self-test scene");
    let mut group = c.benchmark_group("mujoco");
    // 1000 steps = 2 s simulated: the fall, the tumble and the box at rest on the plane.
    let steps = 1000;
    group.throughput(Throughput::Elements(steps as u64));
    group.bench_function("falling_box_1000_steps", |b| {
        b.iter(|| selftest::run_falling_box(&scene, steps).expect("step"))
    });
    group.finish();
}

criterion_group!(benches, falling_box);
criterion_main!(benches);
