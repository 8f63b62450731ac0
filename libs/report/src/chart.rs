//! The experiments' charts as PNGs: grouped bars with 95 % intervals (one group per metric, one
//! bar per sampler, like the paper's Fig. 4) and success curves (one line per sampler, one panel
//! per skeleton). Text uses the DejaVu Sans Mono font embedded in the binary, so the charts need
//! no system font. Each chart is drawn into an RGB buffer and written as an 8-bit RGB PNG.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::backend::RGBPixel;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::stats::Rate;

/// The font's family name as the charts ask for it.
const FONT: &str = "sans-serif";

/// Distinct colours for up to eight series (then they repeat).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of series `i`.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (pinned by the chart tests).
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSansMono.ttf"),
        );
    });
}

/// Why a chart was not written.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// The drawing backend failed.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The image file.
        path: PathBuf,
        /// The backend's message (plotters' errors carry the backend's type, so only their
        /// text is kept).
        message: String,
    },
    /// The pixels could not be encoded as a PNG.
    #[error("encoding {}: {source}", path.display())]
    Encode {
        /// The image file.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// The PNG could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The image file.
        path: PathBuf,
        /// The file system's error.
        #[source]
        source: std::io::Error,
    },
}

fn error(path: &Path, e: impl std::fmt::Display) -> ChartError {
    ChartError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The drawing area that the chart functions draw on: an RGB buffer.
type Root<'a> = DrawingArea<BitMapBackend<'a, RGBPixel>, Shift>;

/// Draws a chart of `size` px with `draw` and writes it to `path` as a PNG.
fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Root) -> Result<(), ChartError>,
) -> Result<(), ChartError> {
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut rgb, size)
            .map_err(|e| error(path, e))?;
        let root = backend.into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| error(path, e))?;
    }
    let bytes = encode_png(size, &rgb).map_err(|source| ChartError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, bytes).map_err(|source| ChartError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// `rgb` (8-bit RGB, row by row) as the bytes of a PNG file.
fn encode_png((w, h): (u32, u32), rgb: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// One sampler's bars: its name and one rate per group.
pub struct BarSeries<'a> {
    /// Legend entry.
    pub name: &'a str,
    /// One rate per group (`None`: not applicable, no bar).
    pub rates: Vec<Option<Rate>>,
}

/// Grouped bars of rates in [0, 1] with their 95 % intervals as whiskers, into `path`.
pub fn grouped_bars(
    path: &Path,
    title: &str,
    groups: &[&str],
    series: &[BarSeries],
) -> Result<(), ChartError> {
    register_font();
    draw_png(path, (1000, 560), |root| {
        root.fill(&WHITE).map_err(|e| error(path, e))?;
        let (chart_area, legend_area) = root.split_horizontally(780);
        let n_groups = groups.len().max(1);
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(title, (FONT, 20))
            .margin(16)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..n_groups as f64, 0.0..1.05)
            .map_err(|e| error(path, e))?;
        let labels: Vec<String> = groups.iter().map(|g| g.to_string()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n_groups * 2 + 1)
            .x_label_formatter(&|x| {
                let centre = x - x.floor();
                if (centre - 0.5).abs() < 1e-6 {
                    labels.get(x.floor() as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("rate")
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| error(path, e))?;
        let width = 0.8 / series.len().max(1) as f64;
        for (s, ser) in series.iter().enumerate() {
            let c = colour(s);
            for (g, rate) in ser.rates.iter().enumerate() {
                let Some(r) = rate else { continue };
                let x0 = g as f64 + 0.1 + s as f64 * width;
                let x1 = x0 + width * 0.9;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, 0.0), (x1, r.rate)],
                        c.filled(),
                    )))
                    .map_err(|e| error(path, e))?;
                let xm = (x0 + x1) / 2.0;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(xm, r.lo), (xm, r.hi)],
                        BLACK.stroke_width(1),
                    )))
                    .map_err(|e| error(path, e))?;
            }
        }
        legend(&legend_area, series.iter().map(|s| s.name)).map_err(|e| error(path, e))?;
        Ok(())
    })
}

/// Legend entries, one coloured square and name per line.
fn legend<'n, DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    names: impl Iterator<Item = &'n str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (i, name) in names.enumerate() {
        let y = 60 + 26 * i as i32;
        area.draw(&Rectangle::new([(8, y), (24, y + 16)], colour(i).filled()))?;
        area.draw(&Text::new(name.to_string(), (32, y), (FONT, 15)))?;
    }
    Ok(())
}

/// One panel of curves: its title and one polyline per series (same order as the names).
pub struct Panel {
    /// Panel title (e.g. the skeleton).
    pub title: String,
    /// One curve of (x, success rate) per series.
    pub curves: Vec<Vec<(f64, f64)>>,
}

/// Panels side by side of success curves against `x_desc` up to `x_max`, into `path`.
pub fn curves(
    path: &Path,
    x_desc: &str,
    x_max: f64,
    names: &[&str],
    panels: &[Panel],
) -> Result<(), ChartError> {
    register_font();
    let n = panels.len().max(1);
    draw_png(path, (360 * n as u32 + 180, 400), |root| {
        root.fill(&WHITE).map_err(|e| error(path, e))?;
        let (plots, legend_area) = root.split_horizontally(360 * n as u32);
        for (area, panel) in plots.split_evenly((1, n)).iter().zip(panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 18))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..x_max.max(1e-9), 0.0..1.0)
                .map_err(|e| error(path, e))?;
            let whole = x_max >= 100.0;
            chart
                .configure_mesh()
                .x_labels(6)
                .x_label_formatter(&|x| {
                    if whole {
                        format!("{x:.0}")
                    } else {
                        format!("{x:.1}")
                    }
                })
                .x_desc(x_desc)
                .y_desc("success")
                .label_style((FONT, 12))
                .draw()
                .map_err(|e| error(path, e))?;
            for (i, curve) in panel.curves.iter().enumerate() {
                chart
                    .draw_series(LineSeries::new(curve.clone(), colour(i).stroke_width(2)))
                    .map_err(|e| error(path, e))?;
            }
        }
        legend(&legend_area, names.iter().copied()).map_err(|e| error(path, e))?;
        Ok(())
    })
}

/// Width and height of a learning curve (px).
pub const CURVE_SIZE_PX: (u32, u32) = (800, 480);

/// A learning curve into `path`: the training (blue) and validation (red) series, y already in
/// log10, over epochs `0..=last_epoch`; a light grid at every power of ten and every tenth epoch,
/// and `best` (the kept epoch) as a grey vertical line. Lines only: no text, so the numbers
/// belong in the model's JSON.
pub fn learning_curve(
    path: &Path,
    train: &[(f64, f64)],
    validation: &[(f64, f64)],
    last_epoch: f64,
    best: Option<f64>,
) -> Result<(), ChartError> {
    let all = train.iter().chain(validation).map(|p| p.1);
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
    } else {
        (0.0, 1.0)
    };
    let last = last_epoch.max(1.0);
    draw_png(path, CURVE_SIZE_PX, |root| {
        root.fill(&WHITE).map_err(|e| error(path, e))?;
        let mut chart = ChartBuilder::on(root)
            .margin(24)
            .build_cartesian_2d(0.0..last, lo..hi)
            .map_err(|e| error(path, e))?;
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
                .map_err(|e| error(path, e))?;
        }
        if let Some(b) = best {
            chart
                .draw_series(LineSeries::new(
                    vec![(b, lo), (b, hi)],
                    &RGBColor(120, 120, 120),
                ))
                .map_err(|e| error(path, e))?;
        }
        chart
            .draw_series(LineSeries::new(train.to_vec(), BLUE.stroke_width(2)))
            .map_err(|e| error(path, e))?;
        chart
            .draw_series(LineSeries::new(validation.to_vec(), RED.stroke_width(2)))
            .map_err(|e| error(path, e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::File;

    fn decoded(path: &Path) -> (u32, u32, usize) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (w, h, bytes.len())
    }

    #[test]
    fn charts_are_drawn_with_text() {
        let dir = std::env::temp_dir().join(format!("rpo-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bars = dir.join("bars.png");
        grouped_bars(
            &bars,
            "single step",
            &["planning", "mask", "execution"],
            &[
                BarSeries {
                    name: "uniform",
                    rates: vec![Some(Rate::of(3, 10)), None, Some(Rate::of(9, 10))],
                },
                BarSeries {
                    name: "learned",
                    rates: vec![Some(Rate::of(8, 10)), Some(Rate::of(7, 10)), None],
                },
            ],
        )
        .unwrap();
        let (w, h, _) = decoded(&bars);
        assert_eq!((w, h), (1000, 560));
        // The whole image decodes: white background, the first legend square in its colour.
        let decoder = png::Decoder::new(std::io::BufReader::new(File::open(&bars).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(
            (info.color_type, info.bit_depth),
            (png::ColorType::Rgb, png::BitDepth::Eight)
        );
        let pixel = |x: usize, y: usize| {
            let i = (y * w as usize + x) * 3;
            RGBColor(rgb[i], rgb[i + 1], rgb[i + 2])
        };
        assert_eq!(pixel(0, 0), WHITE);
        assert_eq!(pixel(780 + 16, 68), colour(0));
        let lines = dir.join("lines.png");
        let panel = |t: &str| Panel {
            title: t.to_string(),
            curves: vec![vec![(0.0, 0.0), (5.0, 0.5)], vec![(0.0, 0.0), (5.0, 0.9)]],
        };
        curves(
            &lines,
            "time (s)",
            10.0,
            &["a", "b"],
            &[panel("PG"), panel("GP")],
        )
        .unwrap();
        let (w, _, _) = decoded(&lines);
        assert_eq!(w, 360 * 2 + 180);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
