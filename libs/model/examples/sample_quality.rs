//! Draws K latents from the prior for unseen synthetic cuboids and scores the best-of-K and mean
//! mask precision of a model, and of its checkpoint if given one.
//!
//! `cargo run --release --example sample_quality -- <model-stem | checkpoint-stem> [checkpoint]`

use model::io::{Expect, load};
use model::train::Trainer;
use model::{Cvae, synthetic};
use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let stem = std::path::PathBuf::from(args.first().ok_or("give a model stem")?);
    let owned;
    let model: &Cvae = if args.get(1).map(String::as_str) == Some("checkpoint") {
        owned = Trainer::resume(&stem)?;
        owned.model()
    } else {
        let (m, _) = load(&stem, &Expect::default())?;
        Box::leak(Box::new(m))
    };
    let k = model.config().mask_top_k;
    let records = synthetic::cuboid_dataset(200, model.config().num_points, 99);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (mut best, mut mean) = (0.0, 0.0);
    for r in &records {
        let out = model.infer(&r.points, 32, &mut rng)?;
        let precisions: Vec<f64> = out
            .draws
            .iter()
            .filter_map(|d| d.top_k_mask(k))
            .map(|m| m.iter().zip(&r.mask).filter(|(a, b)| **a && **b).count() as f64 / k as f64)
            .collect();
        best += precisions.iter().cloned().fold(0.0, f64::max);
        mean += precisions.iter().sum::<f64>() / precisions.len().max(1) as f64;
    }
    let n = records.len() as f64;
    println!(
        "top-{k} mask precision from the prior, 32 draws: best of 32 {:.3}, mean {:.3}",
        best / n,
        mean / n
    );
    Ok(())
}
