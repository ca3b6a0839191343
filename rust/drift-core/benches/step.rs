//! The raw kernel the Python envs wrap: one autoresetting batch step of DriftCornering with
//! uniform random actions (the workload of `benchmarks/run.py`), at several batch sizes.
//!
//!     cargo bench -p drift-core --bench step

// criterion_group! and criterion_main! generate undocumented functions.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use drift_core::env::BatchEnv;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn batch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch_step_random_actions");
    group.sample_size(10);
    for n in [1usize, 16, 256, 1024] {
        let seeds: Vec<u64> = (0..n as u64).collect();
        let mut env = BatchEnv::new(common::env_config(common::random_family()), &seeds).expect("valid config");
        env.reset_all().expect("the random family has targets");
        env.set_threads(false);
        group.throughput(Throughput::Elements(n as u64));
        // Uniform random actions in [-1, 1]^2 from a fixed stream.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let actions: Vec<f32> = (0..2 * n * 100).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut row = 0;
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                row = (row + 1) % 100;
                env.bench(&actions[row * 2 * n..(row + 1) * 2 * n]).expect("finite actions")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, batch_step);
criterion_main!(benches);
