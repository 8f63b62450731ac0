//! Prints training-step and inference times for a model size on synthetic cuboids.
//!
//! `cargo run --release --example timing -- [hidden] [layers] [knn_k] [heads] [encoder]`
//! Run with `RAYON_NUM_THREADS=1` for one-thread numbers.

use std::time::Instant;

use model::train::{TrainConfig, Trainer};
use model::{Cvae, EncoderKind, ModelConfig, synthetic};
use rand::SeedableRng;

/// CPU time of the process, s (all threads; time they were descheduled excluded).
fn process_cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg =
        |i: usize, default: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(default);
    let mut config = ModelConfig::default();
    config.hidden = arg(0, config.hidden);
    config.layers = arg(1, config.layers);
    config.knn_k = arg(2, config.knn_k);
    config.heads = arg(3, config.heads);
    if args.get(4).map(String::as_str) == Some("pointnet2") {
        config.encoder = EncoderKind::Pointnet2;
    }
    if std::env::var("KEEP_FREED").is_ok() {
        model::alloc::keep_freed_memory();
    }
    let model = Cvae::new(&config, 0)?;
    println!(
        "hidden {} layers {} k {} heads {} {}: {} parameters ({:.2} MB f32)",
        config.hidden,
        config.layers,
        config.knn_k,
        config.heads,
        config.variant_name(),
        model.params().count(),
        model.params().count() as f64 * 4.0 / 1e6
    );
    let cloud = synthetic::cuboid_dataset(1, config.num_points, 1)
        .remove(0)
        .points;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for _ in 0..5 {
        model.infer(&cloud, 32, &mut rng)?;
    }
    let reps = if args.get(5).map(String::as_str) == Some("infer") {
        500
    } else {
        50
    };
    let (t, cpu) = (Instant::now(), process_cpu_s());
    for _ in 0..reps {
        model.infer(&cloud, 32, &mut rng)?;
    }
    println!(
        "inference K=32: {:.2} ms wall, {:.2} ms process CPU (one core with RAYON_NUM_THREADS=1)",
        t.elapsed().as_secs_f64() * 1e3 / reps as f64,
        (process_cpu_s() - cpu) * 1e3 / reps as f64
    );
    if reps == 500 {
        return Ok(());
    }
    for batch in [32, 128] {
        let data = synthetic::cuboid_dataset(batch * 4, config.num_points, 2);
        let train = TrainConfig {
            epochs: 1,
            batch_size: batch,
            ..TrainConfig::default()
        };
        let mut trainer = Trainer::new(&config, &train)?;
        let t = Instant::now();
        trainer.run(&data, &[], None, |_| {})?;
        println!(
            "train step batch {batch}: {:.3} s",
            t.elapsed().as_secs_f64() / 4.0
        );
    }
    Ok(())
}
