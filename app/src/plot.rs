//! Small PNG line plots (true vs predicted series), drawn with the `image` crate: a framed
//! plot area, a zero line, and one polyline per series in its colour.

use image::{Rgba, RgbaImage};

fn line(
    img: &mut RgbaImage,
    (x0, y0): (f32, f32),
    (x1, y1): (f32, f32),
    color: Rgba<u8>,
    width: i32,
) {
    let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i32).max(1);
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let (x, y) = ((x0 + (x1 - x0) * t) as i32, (y0 + (y1 - y0) * t) as i32);
        for dx in -width / 2..=width / 2 {
            for dy in -width / 2..=width / 2 {
                let (px, py) = (x + dx, y + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, color);
                }
            }
        }
    }
}

/// Plots series (values, colour) over their index on a fixed value range.
pub fn line_plot(
    series: &[(&[f64], [u8; 3])],
    range: (f64, f64),
    width: u32,
    height: u32,
) -> RgbaImage {
    let mut img = RgbaImage::from_pixel(width, height, Rgba([255, 255, 255, 255]));
    let margin = 30.0;
    let (w, h) = (width as f32 - 2.0 * margin, height as f32 - 2.0 * margin);
    let frame = Rgba([90, 90, 90, 255]);
    let corners = [
        (margin, margin),
        (margin + w, margin),
        (margin + w, margin + h),
        (margin, margin + h),
    ];
    for k in 0..4 {
        line(&mut img, corners[k], corners[(k + 1) % 4], frame, 1);
    }
    let to_y = |v: f64| {
        margin + h * (1.0 - ((v.clamp(range.0, range.1) - range.0) / (range.1 - range.0)) as f32)
    };
    if range.0 < 0.0 && range.1 > 0.0 {
        line(
            &mut img,
            (margin, to_y(0.0)),
            (margin + w, to_y(0.0)),
            Rgba([200, 200, 200, 255]),
            1,
        );
    }
    for (values, color) in series {
        let n = values.len().max(2);
        let to_x = |i: usize| margin + w * i as f32 / (n - 1) as f32;
        for i in 1..values.len() {
            let rgba = Rgba([color[0], color[1], color[2], 255]);
            line(
                &mut img,
                (to_x(i - 1), to_y(values[i - 1])),
                (to_x(i), to_y(values[i])),
                rgba,
                2,
            );
        }
    }
    img
}

/// A heatmap of a square matrix (cells of `cell` pixels, white at 0 to dark blue at `max`),
/// with a grey grid; row and column labels go in the accompanying text.
pub fn heatmap(matrix: &[Vec<f64>], max: f64, cell: u32) -> RgbaImage {
    let n = matrix.len() as u32;
    let size = n * cell + 1;
    let mut img = RgbaImage::from_pixel(size, size, Rgba([150, 150, 150, 255]));
    let max = if max > 0.0 { max } else { 1.0 };
    for (r, row) in matrix.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let t = (v / max).clamp(0.0, 1.0) as f32;
            let color = Rgba([
                (255.0 - 225.0 * t) as u8,
                (255.0 - 185.0 * t) as u8,
                (255.0 - 100.0 * t) as u8,
                255,
            ]);
            for y in 1..cell {
                for x in 1..cell {
                    img.put_pixel(c as u32 * cell + x, r as u32 * cell + y, color);
                }
            }
        }
    }
    img
}
