//! The learning curve as a PNG: per epoch, the training loss (blue) and the validation loss
//! (red) on a log scale, the best epoch as a grey vertical line, a light grid at every power of
//! ten and every tenth epoch. Lines only: the plot carries no text, so it needs no system font;
//! the numbers behind it are in the model's JSON (`extra.history`).

use std::path::Path;

use model::train::EpochReport;
use report::chart::{ChartError, learning_curve};

/// The curve's points: (epoch, log10 training loss), (epoch, log10 validation loss).
pub type Curves = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// The two curves of `history` in log10 (non-positive or non-finite losses are left out).
pub fn curves(history: &[EpochReport]) -> Curves {
    let log = |v: f32| (v.is_finite() && v > 0.0).then(|| f64::from(v).log10());
    let train = history
        .iter()
        .filter_map(|r| Some((r.epoch as f64, log(r.train.reconstruction)?)))
        .collect();
    let validation = history
        .iter()
        .filter_map(|r| {
            let v = r.validation.as_ref()?;
            Some((r.epoch as f64, log(v.loss.reconstruction)?))
        })
        .collect();
    (train, validation)
}

/// Draws the curve of `history` into `path`; `best` marks the epoch whose weights were kept.
pub fn draw(path: &Path, history: &[EpochReport], best: Option<usize>) -> Result<(), ChartError> {
    let (train, validation) = curves(history);
    let last = history.last().map_or(1.0, |r| r.epoch.max(1) as f64);
    learning_curve(path, &train, &validation, last, best.map(|b| b as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::LossTerms;
    use model::train::Metrics;
    use report::chart::CURVE_SIZE_PX;

    fn report(epoch: usize, train: f32, validation: f32) -> EpochReport {
        EpochReport {
            epoch,
            beta: 0.0,
            train: LossTerms {
                reconstruction: train,
                ..LossTerms::default()
            },
            validation: Some(Metrics {
                loss: LossTerms {
                    reconstruction: validation,
                    ..LossTerms::default()
                },
                ..Metrics::default()
            }),
            seconds: 1.0,
            improved: true,
        }
    }

    #[test]
    fn the_curve_is_a_png_of_the_stated_size_with_both_lines() {
        let history = vec![
            report(0, 10.0, 12.0),
            report(1, 3.0, 5.0),
            report(2, 1.0, 4.0),
        ];
        let (train, validation) = curves(&history);
        assert_eq!(train.len(), 3);
        assert!((validation[0].1 - 12f64.log10()).abs() < 1e-9);
        let dir = std::env::temp_dir().join(format!("rpo_curve_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("curve.png");
        draw(&path, &history, Some(2)).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24.
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((w, h), CURVE_SIZE_PX);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn non_positive_losses_are_left_out() {
        let history = vec![report(0, 0.0, f32::NAN), report(1, 2.0, 3.0)];
        let (train, validation) = curves(&history);
        assert_eq!((train.len(), validation.len()), (1, 1));
    }
}
