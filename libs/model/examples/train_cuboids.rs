//! Trains a model on synthetic cuboid records and prints one line per epoch.
//!
//! `cargo run --release --example train_cuboids -- [records] [epochs] [out-stem] [model.json]`

use std::time::Instant;

use model::io::save;
use model::train::{Event, TrainConfig, Trainer};
use model::{ModelConfig, synthetic};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if std::env::var("KEEP_FREED").is_ok() {
        model::alloc::keep_freed_memory();
    }
    let records: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(5000);
    let epochs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let stem = args
        .get(2)
        .cloned()
        .unwrap_or_else(|| "/tmp/cuboids".into());
    let config: ModelConfig = match args.get(3) {
        Some(path) => serde_json::from_str(&std::fs::read_to_string(path)?)?,
        None => ModelConfig::default(),
    };
    let train = synthetic::cuboid_dataset(records, config.num_points, 1);
    let overfit = std::env::var("OVERFIT").is_ok();
    let validation = if overfit {
        train.clone()
    } else {
        synthetic::cuboid_dataset(records / 10, config.num_points, 2)
    };
    let batch_size = std::env::var("BATCH")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(128);
    let beta_max = std::env::var("BETA")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(TrainConfig::default().beta_max);
    let tc = TrainConfig {
        epochs,
        batch_size,
        beta_max,
        patience: 1000,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(&config, &tc)?;
    println!(
        "{} parameters, {} records, batch {}",
        trainer.model().params().count(),
        records,
        tc.batch_size
    );
    let started = Instant::now();
    let checkpoint = std::path::PathBuf::from(format!("{stem}.checkpoint"));
    let outcome = trainer.run(&train, &validation, Some(&checkpoint), |e| {
        if let Event::Epoch(r) = e {
            let v = r.validation.clone().unwrap_or_default();
            println!(
                "epoch {:3} {:6.1}s beta {:.4} train {:.4} (kl {:.3}) val {:.4} (mask {:.3} pos {:.4} rot {:.4} T {:.3} exist {:.3}) | mask P {:.3} R {:.3} | palm {:.1} mm {:.1} deg | exist {:.3} | T {:?} mm {:?} deg",
                r.epoch,
                r.seconds,
                r.beta,
                r.train.total,
                r.train.kl,
                v.loss.reconstruction,
                v.loss.mask,
                v.loss.palm_position,
                v.loss.palm_rotation,
                v.loss.transform,
                v.loss.existence,
                v.mask_precision.unwrap_or(f32::NAN),
                v.mask_recall.unwrap_or(f32::NAN),
                v.palm_position_mm,
                v.palm_angle_deg,
                v.existence_accuracy,
                v.transform_position_mm,
                v.transform_angle_deg,
            );
        }
    })?;
    println!("{outcome:?} in {:.1} s", started.elapsed().as_secs_f64());
    save(
        trainer.model(),
        &trainer.model_info("grasp"),
        std::path::Path::new(&stem),
    )?;
    Ok(())
}
