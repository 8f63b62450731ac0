//! Decoder-only inference (K = 32 draws) and one training step, on seeded synthetic cuboids.
//!
//! Run with `RAYON_NUM_THREADS=1` for the one-core numbers. The inference runs twice: with
//! glibc's default allocator settings, then after `model::alloc::keep_freed_memory`.

use criterion::{Criterion, criterion_group, criterion_main};
use model::train::{TrainConfig, Trainer};
use model::{Batch, Cvae, ModelConfig, Noise, Sample, loss, synthetic};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn inference(c: &mut Criterion) {
    let config = ModelConfig::default();
    let model = Cvae::new(&config, 0).expect("default config builds");
    let cloud = synthetic::cuboid_dataset(1, config.num_points, 1).remove(0).points;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    c.bench_function("infer K=32 (default model, default malloc)", |b| {
        b.iter(|| model.infer(&cloud, 32, &mut rng).expect("inference runs"))
    });
    model::alloc::keep_freed_memory();
    c.bench_function("infer K=32 (default model, freed memory kept)", |b| {
        b.iter(|| model.infer(&cloud, 32, &mut rng).expect("inference runs"))
    });
}

fn training_step(c: &mut Criterion) {
    let config = ModelConfig::default();
    let mut group = c.benchmark_group("train step (default model)");
    group.sample_size(10);
    for batch_size in [32usize, 128] {
        let data = synthetic::cuboid_dataset(batch_size, config.num_points, 2);
        let refs: Vec<&Sample> = data.iter().collect();
        let trainer = Trainer::new(&config, &TrainConfig { batch_size, ..TrainConfig::default() }).expect("trainer builds");
        let model = trainer.model();
        let batch = Batch::new(&refs, &config).expect("batch builds");
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        group.bench_function(format!("batch {batch_size}: forward + loss + backward"), |b| {
            b.iter(|| {
                let forward = model.forward(&batch, Noise::Sample(&mut rng)).expect("forward runs");
                let (total, _) = loss(&forward, &batch, 0.01).expect("loss runs");
                total.backward().expect("backward runs")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, inference, training_step);
criterion_main!(benches);
