//! The learning curve as a PNG: per epoch, the training loss (blue) and the validation loss
//! (red) on a log scale, the best epoch as a grey vertical line, a light grid at every power of
//! ten and every tenth epoch. Lines only: the plot carries no text, so it needs no system font;
//! the numbers behind it are in the model's JSON (`extra.history`).

use std::path::Path;

use model::train::EpochReport;
use plotters::prelude::*;

/// Width and height of the image (px).
pub const SIZE_PX: (u32, u32) = (800, 480);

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
pub fn draw(path: &Path, history: &[EpochReport], best: Option<usize>) -> Result<(), String> {
    let (train, validation) = curves(history);
    let all = train.iter().chain(&validation).map(|p| p.1);
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
    } else {
        (0.0, 1.0)
    };
    let last = history.last().map_or(1.0, |r| r.epoch.max(1) as f64);
    let root = BitMapBackend::new(path, SIZE_PX).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(24)
        .build_cartesian_2d(0.0..last, lo..hi)
        .map_err(|e| err(&e))?;
    let grid = RGBColor(225, 225, 225);
    let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut decade = lo;
    while decade <= hi {
        lines.push(vec![(0.0, decade), (last, decade)]);
        decade += 1.0;
    }
    let mut epoch = 0.0;
    while epoch <= last {
        lines.push(vec![(epoch, lo), (epoch, hi)]);
        epoch += 10.0;
    }
    for line in lines {
        chart
            .draw_series(LineSeries::new(line, &grid))
            .map_err(|e| err(&e))?;
    }
    if let Some(b) = best {
        chart
            .draw_series(LineSeries::new(
                vec![(b as f64, lo), (b as f64, hi)],
                &RGBColor(120, 120, 120),
            ))
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(LineSeries::new(train, BLUE.stroke_width(2)))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(validation, RED.stroke_width(2)))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::LossTerms;
    use model::train::Metrics;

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
        assert_eq!((w, h), SIZE_PX);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn non_positive_losses_are_left_out() {
        let history = vec![report(0, 0.0, f32::NAN), report(1, 2.0, 3.0)];
        let (train, validation) = curves(&history);
        assert_eq!((train.len(), validation.len()), (1, 1));
    }
}
