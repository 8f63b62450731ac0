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
    let cloud = synthetic::cuboid_dataset(1, config.num_points, 1)
        .remove(0)
        .points;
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
        let trainer = Trainer::new(
            &config,
            &TrainConfig {
                batch_size,
                ..TrainConfig::default()
            },
        )
        .expect("trainer builds");
        let model = trainer.model();
        let batch = Batch::new(&refs, &config).expect("batch builds");
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        group.bench_function(
            format!("batch {batch_size}: forward + loss + backward"),
            |b| {
                b.iter(|| {
                    let forward = model
                        .forward(&batch, Noise::Sample(&mut rng))
                        .expect("forward runs");
                    let (total, _) = loss(&forward, &batch, 0.01).expect("loss runs");
                    total.backward().expect("backward runs")
                })
            },
        );
    }
    group.finish();
}

fn attention(c: &mut Criterion) {
    use candle_core::{Device, Tensor, Var};
    use model::gat_op::{ATTENTION_SLOPE, GatAttention, gat_attention, gat_attention_reference};
    use model::graph::KnnGraph;
    // A training batch of 64 default clouds: 6 400 nodes, hidden 64, 2 heads, k = 16.
    let clouds = synthetic::cuboid_dataset(64, 100, 3);
    let graphs: Vec<KnnGraph> = clouds
        .iter()
        .map(|s| KnnGraph::of_cloud(&s.points, 16))
        .collect();
    let graph = KnnGraph::batch(&graphs.iter().collect::<Vec<_>>(), 100);
    let op = GatAttention::new(&graph.neighbours, 16, 2, ATTENTION_SLOPE).expect("valid graph");
    let nodes = 6400;
    let var = |cols: usize| {
        Var::from_tensor(&Tensor::randn(0f32, 1.0, (nodes, cols), &Device::Cpu).expect("randn"))
            .expect("var")
    };
    let (x, s, d) = (var(64), var(2), var(2));
    let mut group =
        c.benchmark_group("gat attention forward + backward (6400 nodes, hidden 64, k 16)");
    group.sample_size(10);
    group.bench_function("fused op", |b| {
        b.iter(|| {
            gat_attention(&x, &s, &d, &op)
                .and_then(|y| y.sum_all())
                .and_then(|l| l.backward())
                .expect("runs")
        })
    });
    group.bench_function("op by op", |b| {
        b.iter(|| {
            gat_attention_reference(&x, &s, &d, &op)
                .and_then(|y| y.sum_all())
                .and_then(|l| l.backward())
                .expect("runs")
        })
    });
    group.finish();
}

criterion_group!(benches, inference, training_step, attention);
criterion_main!(benches);
