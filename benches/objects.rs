//! Objects and perception: make, decompose and SDF one mug; render the four-view rig.
//!
//! `cargo bench --bench objects`.

ngdf::use_mimalloc!();

use criterion::{Criterion, criterion_group, criterion_main};
use ngdf::geometry::Pose;
use ngdf::objects::decompose::{DecomposeOptions, decompose};
use ngdf::objects::sdf_grid::{SdfGrid, SdfGridOptions};
use ngdf::objects::{DEFAULT_CELL_M, Family, make_mesh};
use ngdf::perception::{default_rig, render_depth};
use std::hint::black_box;

fn objects(c: &mut Criterion) {
    let params = Family::Mug.sample(0);
    let mesh = make_mesh(&params, DEFAULT_CELL_M).expect("mug");
    let mut group = c.benchmark_group("mug");
    group.sample_size(10);
    group.bench_function("make_mesh", |b| b.iter(|| make_mesh(black_box(&params), DEFAULT_CELL_M).unwrap()));
    group.bench_function("decompose", |b| b.iter(|| decompose(&mesh, &DecomposeOptions::default()).unwrap()));
    group.bench_function("sdf_grid_default", |b| {
        b.iter(|| SdfGrid::from_mesh(&mesh, &SdfGridOptions::default()).unwrap())
    });
    let parry = mesh.to_parry().unwrap();
    let rig = default_rig(&mesh.volume_centroid().unwrap()).unwrap();
    group.bench_function("render_four_views_640x480", |b| {
        b.iter(|| {
            rig.iter()
                .map(|cam| render_depth(cam, &parry, &Pose::identity(), 3.0).valid_pixels())
                .sum::<usize>()
        })
    });
    group.finish();
}

criterion_group!(benches, objects);
criterion_main!(benches);
