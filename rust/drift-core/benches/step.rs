//! The raw kernel the Python envs wrap: one autoresetting batch step of DriftCornering with
//! uniform random actions (the workload of `benchmarks/run.py`), at several batch sizes, and
//! at N = 1024 the kernel's variants: the scalar integrator, the SIMD lanes (the default),
//! resets from a target pool, and the pose by quadrature at looser tolerances.
//!
//!     cargo bench -p drift-core --bench step

// criterion_group! and criterion_main! generate undocumented functions.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use drift_core::env::{BatchEnv, EnvConfig};
use drift_core::integrate::PoseMethod;
use drift_core::Integrator;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A reset batch of `n` envs of `config` on one thread.
fn batch(config: EnvConfig, n: usize) -> BatchEnv {
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut env = BatchEnv::new(config, &seeds).expect("valid config");
    env.reset_all().expect("the random family has targets");
    env.set_threads(false);
    env
}

/// 100 steps of uniform random actions in [-1, 1]^2 for `n` envs, from a fixed stream.
fn actions(n: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..2 * n * 100).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn bench_steps(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    mut env: BatchEnv,
) {
    let n = env.len();
    let actions = actions(n);
    let mut row = 0;
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function(id, |b| {
        b.iter(|| {
            row = (row + 1) % 100;
            env.bench(&actions[row * 2 * n..(row + 1) * 2 * n]).expect("finite actions")
        })
    });
}

fn batch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch_step_random_actions");
    group.sample_size(10);
    for n in [1usize, 16, 256, 1024] {
        bench_steps(&mut group, BenchmarkId::from_parameter(n), batch(common::env_config(common::random_family()), n));
    }
    group.finish();
}

fn kernel_variants(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernel_variants_n1024");
    group.sample_size(10);
    let n = 1024;
    let plain = common::env_config(common::random_family());
    let pooled = EnvConfig { target_pool: 4096, ..plain.clone() };
    let mut scalar = batch(plain.clone(), n);
    scalar.set_lanes(false);
    bench_steps(&mut group, BenchmarkId::from_parameter("scalar integrator"), scalar);
    bench_steps(&mut group, BenchmarkId::from_parameter("SIMD lanes"), batch(plain, n));
    bench_steps(&mut group, BenchmarkId::from_parameter("lanes, target pool"), batch(pooled.clone(), n));
    for tolerance in [1e-9, 3e-9] {
        let mut env = batch(pooled.clone(), n);
        env.set_integrator(Integrator::Adaptive { tolerance, first_step: 1e-3, pose: PoseMethod::Quadrature });
        let id = format!("lanes, target pool, pose by quadrature, tolerance {tolerance:e}");
        bench_steps(&mut group, BenchmarkId::from_parameter(id), env);
    }
    group.finish();
}

criterion_group!(benches, batch_step, kernel_variants);
criterion_main!(benches);
