//! `loss.png`: the training and validation loss against the step, log-scale loss axis.

use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

use crate::log::LogEntry;
use crate::Result;

const SIZE: (u32, u32) = (960, 540);

/// Font files tried for the labels (Debian's fonts-dejavu-core and fonts-liberation).
const FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers a system font with plotters once; false when none is installed (the plot then has no text).
fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let Some(bytes) = FONTS.iter().find_map(|p| std::fs::read(p).ok()) else {
            tracing::warn!("no font found ({}): loss.png is drawn without labels", FONTS.join(", "));
            return false;
        };
        plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
            .is_ok()
    })
}

/// Renders the curves of `entries` into a PNG file (written atomically).
pub fn write(path: &Path, entries: &[LogEntry]) -> Result<()> {
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    draw(&mut rgb, entries).map_err(|e| crate::Error::run(path, format!("drawing the loss curve: {e}")))?;
    let mut png = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| crate::Error::run(path, format!("encoding PNG: {e}")))?;
    Ok(fileio::write_atomic(path, &png)?)
}

fn draw(rgb: &mut [u8], entries: &[LogEntry]) -> std::result::Result<(), String> {
    draw_chart(rgb, entries).map_err(|e| e.to_string())
}

type DrawResult<'a> =
    std::result::Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

fn draw_chart<'a>(rgb: &'a mut [u8], entries: &[LogEntry]) -> DrawResult<'a> {
    let root = BitMapBackend::with_buffer(rgb, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let train: Vec<(f64, f64)> =
        entries.iter().filter(|e| e.loss > 0.0).map(|e| (e.step as f64, e.loss)).collect();
    let valid: Vec<(f64, f64)> = entries
        .iter()
        .filter_map(|e| e.valid_loss.filter(|v| *v > 0.0).map(|v| (e.step as f64, v)))
        .collect();
    let all = train.iter().chain(&valid);
    let (lo, hi) = all.clone().fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let last = all.fold(1.0f64, |m, p| m.max(p.0));
    let (lo, hi) = if lo <= hi { (lo * 0.8, hi * 1.25) } else { (1e-3, 1.0) };
    let text = font_available();
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20).x_label_area_size(if text { 50 } else { 10 }).y_label_area_size(if text {
        80
    } else {
        10
    });
    if text {
        builder.caption("Diffusion loss (Huber on the predicted x0)", ("sans-serif", 24));
    }
    let mut chart = builder.build_cartesian_2d(0.0..last, (lo..hi).log_scale())?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("step")
            .y_desc("loss (log scale)")
            .label_style(("sans-serif", 16))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| if *y >= 0.01 { format!("{y:.3}") } else { format!("{y:.1e}") });
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw()?;
    let series = [(train, BLUE, "training"), (valid, RED, "validation")];
    for (points, color, name) in series.into_iter().filter(|(p, _, _)| !p.is_empty()) {
        let drawn = chart.draw_series(LineSeries::new(points, color.stroke_width(2)))?;
        if text {
            drawn.label(name).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_of_the_curves_and_copes_with_an_empty_log() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("loss.png");
        let entries: Vec<LogEntry> = (1..50)
            .map(|s| LogEntry {
                step: s,
                loss: 1.0 / s as f64,
                lr: 1e-3,
                samples_per_s: 1.0,
                valid_loss: (s % 10 == 0).then_some(2.0 / s as f64),
            })
            .collect();
        for log in [&entries[..], &[]] {
            write(&path, log).unwrap();
            let png = std::fs::read(&path).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
            assert_eq!(width, SIZE.0);
        }
    }
}
