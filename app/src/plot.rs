//! PNG plots people can read: a title, labelled axes with units and ticks, and a legend naming
//! each series (training curves, true against predicted affect, distance heatmaps). Drawn with
//! plotters' bitmap backend and the Ubuntu font egui already ships, so no system font is needed.

use std::sync::Once;

use anyhow::{Result, anyhow};
use image::{RgbImage, RgbaImage};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// The font family every plot uses (registered once from the bundled font).
const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is a valid TrueType file; should it ever fail, plotters reports the
        // missing family when the plot is drawn.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// One line of a plot: its name in the legend, its (x, y) points and its colour.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// The legend's name of the line.
    pub name: &'a str,
    /// The points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Its colour (RGB).
    pub color: [u8; 3],
}

/// What a plot says about itself: its title and each axis's label with its unit.
#[derive(Debug, Clone, Copy)]
pub struct Labels<'a> {
    /// The title above the plot.
    pub title: &'a str,
    /// The horizontal axis, e.g. "training step".
    pub x: &'a str,
    /// The vertical axis, e.g. "loss (MSE, normalised units)".
    pub y: &'a str,
}

/// A tick label with as many decimals as an axis spanning `span` needs (none for steps).
fn tick(value: f64, span: f64) -> String {
    let decimals = match span.abs() {
        s if s >= 20.0 => 0,
        s if s >= 2.0 => 1,
        s if s >= 0.2 => 2,
        _ => 3,
    };
    format!("{value:.decimals$}")
}

fn drawing_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("cannot draw the plot: {e}")
}

fn to_rgba(buffer: Vec<u8>, width: u32, height: u32) -> Result<RgbaImage> {
    let rgb = RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| anyhow!("cannot draw the plot: the image buffer has the wrong size"))?;
    Ok(image::DynamicImage::ImageRgb8(rgb).to_rgba8())
}

/// The x and y extent of the series, y widened by 5% (or `y_range` when given); an empty or
/// flat extent gets a unit width so that the axes can still be drawn.
fn extent(series: &[Series<'_>], y_range: Option<(f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let points = || series.iter().flat_map(|s| s.points.iter());
    let bounds = |values: &mut dyn Iterator<Item = f64>| {
        values
            .filter(|v| v.is_finite())
            .fold(None, |acc: Option<(f64, f64)>, v| {
                Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
            })
            .map_or((0.0, 1.0), |(lo, hi)| {
                if hi > lo {
                    (lo, hi)
                } else {
                    (lo - 0.5, hi + 0.5)
                }
            })
    };
    let x = bounds(&mut points().map(|p| p.0));
    let y = y_range.unwrap_or_else(|| {
        let (lo, hi) = bounds(&mut points().map(|p| p.1));
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    });
    (x, y)
}

/// Plots lines with a title, labelled axes, ticks and a legend. `y_range` fixes the vertical
/// axis (e.g. valence from -1 to 1); otherwise it fits the data.
pub fn line_plot(
    series: &[Series<'_>],
    labels: Labels<'_>,
    y_range: Option<(f64, f64)>,
    (width, height): (u32, u32),
) -> Result<RgbaImage> {
    register_font();
    let ((x0, x1), (y0, y1)) = extent(series, y_range);
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing_error)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(labels.title, (FONT, 18))
            .margin(12)
            .margin_right(28)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(drawing_error)?;
        chart
            .configure_mesh()
            .x_desc(labels.x)
            .y_desc(labels.y)
            .x_label_formatter(&|v| tick(*v, x1 - x0))
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(drawing_error)?;
        if y0 < 0.0 && y1 > 0.0 {
            chart
                .draw_series(LineSeries::new(
                    [(x0, 0.0), (x1, 0.0)],
                    RGBColor(170, 170, 170),
                ))
                .map_err(drawing_error)?;
        }
        for s in series {
            let color = RGBColor(s.color[0], s.color[1], s.color[2]);
            let points = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (x, y.clamp(y0, y1)));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(drawing_error)?
                .label(s.name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 22, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(drawing_error)?;
        root.present().map_err(drawing_error)?;
    }
    to_rgba(buffer, width, height)
}

/// The heatmap's colour of `t` in [0, 1]: white to dark blue.
fn shade(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    RGBColor(
        (255.0 - 225.0 * t) as u8,
        (255.0 - 185.0 * t) as u8,
        (255.0 - 100.0 * t) as u8,
    )
}

/// A heatmap of a square matrix with its row and column names, a title, and a colour bar that
/// reads from 0 (white) to `max` (dark blue) in `unit`.
pub fn heatmap(
    matrix: &[Vec<f64>],
    names: &[&str],
    max: f64,
    title: &str,
    unit: &str,
) -> Result<RgbaImage> {
    register_font();
    let n = matrix.len();
    let max = if max > 0.0 && max.is_finite() {
        max
    } else {
        1.0
    };
    let cell = 44u32;
    let label_space = 96u32;
    let bar_space = 110u32;
    let (width, height) = (
        label_space + cell * n as u32 + bar_space,
        40 + label_space + cell * n as u32 + 16,
    );
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing_error)?;
        let root = root
            .titled(title, (FONT, 18).into_font())
            .map_err(drawing_error)?;
        let (grid, bar) = root.split_horizontally(label_space + cell * n as u32 + 16);
        let name = |i: usize| names.get(i).copied().unwrap_or("?").to_string();
        let mut chart = ChartBuilder::on(&grid)
            .margin_right(16)
            .x_label_area_size(label_space)
            .y_label_area_size(label_space)
            .build_cartesian_2d(0..n, 0..n)
            .map_err(drawing_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(n)
            .y_labels(n)
            .x_label_formatter(&|i| name(*i))
            .y_label_formatter(&|i| name(n.saturating_sub(1 + *i)))
            .x_label_style((FONT, 12).into_font().transform(FontTransform::Rotate90))
            .y_label_style((FONT, 12))
            .draw()
            .map_err(drawing_error)?;
        chart
            .draw_series(matrix.iter().enumerate().flat_map(|(r, row)| {
                row.iter().enumerate().map(move |(c, &v)| {
                    let y = n - 1 - r;
                    Rectangle::new([(c, y), (c + 1, y + 1)], shade(v / max).filled())
                })
            }))
            .map_err(drawing_error)?;
        let mut legend = ChartBuilder::on(&bar)
            .margin_top(8)
            .margin_bottom(label_space as i32)
            .y_label_area_size(46)
            .set_label_area_size(LabelAreaPosition::Right, 0)
            .build_cartesian_2d(0.0..1.0, 0.0..max)
            .map_err(drawing_error)?;
        legend
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(unit)
            .y_labels(5)
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 12))
            .draw()
            .map_err(drawing_error)?;
        let steps = 50;
        legend
            .draw_series((0..steps).map(|i| {
                let (lo, hi) = (
                    max * i as f64 / steps as f64,
                    max * (i + 1) as f64 / steps as f64,
                );
                Rectangle::new([(0.0, lo), (0.4, hi)], shade(lo / max).filled())
            }))
            .map_err(drawing_error)?;
        root.present().map_err(drawing_error)?;
    }
    to_rgba(buffer, width, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether a pixel carries ink (is not nearly white).
    fn is_ink(p: &image::Rgba<u8>) -> bool {
        p.0[..3].iter().any(|&c| c < 200)
    }

    fn ink_in(img: &RgbaImage, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>) -> usize {
        ys.flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| is_ink(img.get_pixel(x, y)))
            .count()
    }

    fn curve() -> Vec<Series<'static>> {
        vec![
            Series {
                name: "training batches",
                points: (0..9)
                    .map(|i| (250.0 * i as f64, 1.0 / (1.0 + i as f64)))
                    .collect(),
                color: [40, 90, 200],
            },
            Series {
                name: "held-out windows",
                points: (0..9)
                    .map(|i| (250.0 * i as f64, 1.2 / (1.0 + i as f64)))
                    .collect(),
                color: [220, 80, 40],
            },
        ]
    }

    #[test]
    fn a_line_plot_has_text_in_its_axis_margins_and_its_colours_in_the_plot() {
        let labels = Labels {
            title: "loss",
            x: "training step",
            y: "loss",
        };
        let img = line_plot(&curve(), labels, None, (720, 360)).unwrap();
        assert_eq!(img.dimensions(), (720, 360));
        // Tick labels and the axis description sit left of the plot area and below it.
        assert!(ink_in(&img, 0..60, 40..300) > 150, "no y-axis labels");
        assert!(ink_in(&img, 80..700, 320..360) > 150, "no x-axis labels");
        let has = |c: [u8; 3]| img.pixels().any(|p| p.0[..3] == c);
        assert!(
            has([40, 90, 200]) && has([220, 80, 40]),
            "both series drawn"
        );
    }

    #[test]
    fn the_legend_names_each_series() {
        let labels = Labels {
            title: "loss",
            x: "step",
            y: "loss",
        };
        let named = |name: &'static str| {
            let mut series = curve();
            series[1].name = name;
            line_plot(&series, labels, None, (720, 360)).unwrap()
        };
        // The same lines, only the second one's name differs: the difference is the legend's
        // text, in the upper right.
        let short = named("b");
        let long = named("held-out windows, EMA weights");
        let region = |img: &RgbaImage| ink_in(img, 300..705, 30..120);
        assert!(
            region(&long) > region(&short) + 100,
            "{} vs {}",
            region(&long),
            region(&short)
        );
        let elsewhere = |img: &RgbaImage| ink_in(img, 70..300, 130..300);
        assert_eq!(
            elsewhere(&long),
            elsewhere(&short),
            "the lines are the same"
        );
    }

    #[test]
    fn a_heatmap_labels_its_rows_and_shades_its_cells_by_value() {
        let matrix = vec![vec![0.0, 2.0], vec![2.0, 0.0]];
        let img = heatmap(&matrix, &["praise", "hint"], 2.0, "distances", "distance").unwrap();
        let dark = img.pixels().filter(|p| p.0[..3] == [30, 70, 155]).count();
        assert!(
            dark > 2 * 40 * 40,
            "two dark cells, found {dark} dark pixels"
        );
        assert!(ink_in(&img, 0..90, 60..150) > 60, "row names");
    }
}
