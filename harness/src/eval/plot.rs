//! The success chart: one bar per task with its 95% interval, as SVG and PNG (plotters).

use super::results::Summary;
use plotters::prelude::*;
use std::path::Path;

/// A sans-serif font for the charts' text, from the system (Debian's fonts-dejavu-core);
/// plotters needs its metrics to lay text out in both formats. Without one, the charts are
/// drawn without text.
pub fn register_font() -> bool {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ONCE.get_or_init(|| {
        for p in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        ] {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok();
            }
        }
        false
    })
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    s: &Summary,
    text: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let n = s.tasks.len().max(1);
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if text {
        builder
            .caption(
                format!("Success per task: {} ({} episodes each)", s.run.policy, s.run.episodes),
                ("sans-serif", 20),
            )
            .x_label_area_size(40)
            .y_label_area_size(200);
    }
    let mut chart = builder.build_cartesian_2d(0f64..100f64, (0..n).into_segmented()).map_err(|e| e.to_string())?;
    if text {
        let names: Vec<String> = s.tasks.iter().map(|t| t.task.clone()).collect();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc("success % (bars: rate; lines: Wilson 95% interval)")
            .y_labels(n)
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()
            .map_err(|e| e.to_string())?;
    }
    for (i, t) in s.tasks.iter().enumerate() {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, SegmentValue::Exact(i)), (100.0 * t.success_rate, SegmentValue::Exact(i + 1))],
                BLUE.mix(0.6).filled(),
            )))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(100.0 * t.ci95.0, SegmentValue::CenterOf(i)), (100.0 * t.ci95.1, SegmentValue::CenterOf(i))],
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

pub fn success_chart(s: &Summary, svg: &Path, png: &Path) -> Result<(), String> {
    let height = 120 + 40 * s.tasks.len() as u32;
    let text = register_font();
    let tmp_svg = svg.with_extension("svg.partial");
    draw(SVGBackend::new(&tmp_svg, (900, height)).into_drawing_area(), s, text)?;
    std::fs::rename(&tmp_svg, svg).map_err(|e| e.to_string())?;
    let tmp_png = png.with_extension("partial.png");
    draw(BitMapBackend::new(&tmp_png, (900, height)).into_drawing_area(), s, text)?;
    std::fs::rename(&tmp_png, png).map_err(|e| e.to_string())
}
