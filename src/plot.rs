//! A small line-and-point chart rasterized to RGBA (the bench's error-against-time plot,
//! `target/bench/accuracy.png`): linear axes with ticks and labels, each series a polyline
//! through its points, each point labelled. Text is the public-domain 8x8 bitmap font of the
//! `font8x8` crate, so the picture needs no font on the machine.

use font8x8::UnicodeFonts;

/// One series of the chart.
pub struct Series {
    /// Legend text.
    pub name: String,
    /// RGB colour.
    pub color: [u8; 3],
    /// Points `(x, y, label)`, joined in this order.
    pub points: Vec<(f64, f64, String)>,
    /// Join the points with lines.
    pub lines: bool,
    /// Write each point's label beside it.
    pub labels: bool,
}

/// A chart to draw.
pub struct Chart {
    /// Title, at the top.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
}

struct Canvas {
    w: usize,
    h: usize,
    rgba: Vec<u8>,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = 4 * (y as usize * self.w + x as usize);
            self.rgba[i..i + 3].copy_from_slice(&c);
        }
    }

    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], width: i64) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = ((x0 + t * (x1 - x0)).round() as i64, (y0 + t * (y1 - y0)).round() as i64);
            for dy in 0..width {
                for dx in 0..width {
                    self.put(x + dx - width / 2, y + dy - width / 2, c);
                }
            }
        }
    }

    fn dot(&mut self, (x, y): (f64, f64), r: i64, c: [u8; 3]) {
        for dy in -r..=r {
            for dx in -r..=r {
                if dx * dx + dy * dy <= r * r {
                    self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
                }
            }
        }
    }

    /// Text at (x, y) (top left), `scale` pixels per font pixel; vertical reads bottom to top.
    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3], scale: i64, vertical: bool) {
        for (k, ch) in s.chars().enumerate() {
            let glyph = font8x8::BASIC_FONTS.get(ch).unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 0 {
                        continue;
                    }
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let (gx, gy) = ((k as i64 * 8 + col) * scale + sx, row as i64 * scale + sy);
                            if vertical {
                                self.put(x + gy, y - gx, c);
                            } else {
                                self.put(x + gx, y + gy, c);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// "Nice" tick step for a range: 1, 2 or 5 times a power of ten, about `n` ticks.
fn tick_step(range: f64, n: f64) -> f64 {
    let raw = (range / n).max(1.0e-12);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p)
}

fn tick_label(v: f64, step: f64) -> String {
    if step >= 1.0 {
        format!("{v:.0}")
    } else {
        let digits = (-step.log10().floor()) as usize;
        format!("{v:.digits$}")
    }
}

/// Draws the chart at `width` x `height`; RGBA8 rows, top first. Both axes start at 0.
pub fn draw(chart: &Chart, width: u32, height: u32) -> Vec<u8> {
    let (w, h) = (width as usize, height as usize);
    let mut cv = Canvas { w, h, rgba: [255u8, 255, 255, 255].repeat(w * h) };
    let (left, right, top, bottom) = (80.0, 24.0, 40.0, 56.0);
    let pts = chart.series.iter().flat_map(|s| s.points.iter());
    let x_max = pts.clone().map(|p| p.0).filter(|v| v.is_finite()).fold(0.0f64, f64::max).max(1.0e-9) * 1.08;
    let y_max = pts.map(|p| p.1).filter(|v| v.is_finite()).fold(0.0f64, f64::max).max(1.0e-9) * 1.12;
    let plot_w = w as f64 - left - right;
    let plot_h = h as f64 - top - bottom;
    let map = |x: f64, y: f64| (left + x / x_max * plot_w, top + plot_h - y / y_max * plot_h);
    let grey = [200, 200, 200];
    let black = [20, 20, 20];
    // Grid and ticks.
    let xs = tick_step(x_max, 8.0);
    let mut v = 0.0;
    while v <= x_max {
        let (px, _) = map(v, 0.0);
        cv.line((px, top), (px, top + plot_h), grey, 1);
        let label = tick_label(v, xs);
        cv.text(px as i64 - 4 * label.len() as i64, (top + plot_h + 6.0) as i64, &label, black, 1, false);
        v += xs;
    }
    let ys = tick_step(y_max, 6.0);
    let mut v = 0.0;
    while v <= y_max {
        let (_, py) = map(0.0, v);
        cv.line((left, py), (left + plot_w, py), grey, 1);
        let label = tick_label(v, ys);
        cv.text(left as i64 - 8 - 8 * label.len() as i64, py as i64 - 4, &label, black, 1, false);
        v += ys;
    }
    cv.line((left, top), (left, top + plot_h), black, 2);
    cv.line((left, top + plot_h), (left + plot_w, top + plot_h), black, 2);
    cv.text(left as i64, 14, &chart.title, black, 1, false);
    let xl = &chart.x_label;
    cv.text((left + plot_w / 2.0) as i64 - 4 * xl.len() as i64, h as i64 - 22, xl, black, 1, false);
    let yl = &chart.y_label;
    cv.text(14, (top + plot_h / 2.0) as i64 + 4 * yl.len() as i64, yl, black, 1, true);
    // Series, then the legend.
    for s in &chart.series {
        let finite: Vec<_> = s.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
        if s.lines {
            for pair in finite.windows(2) {
                cv.line(map(pair[0].0, pair[0].1), map(pair[1].0, pair[1].1), s.color, 2);
            }
        }
        for p in &finite {
            let at = map(p.0, p.1);
            cv.dot(at, 4, s.color);
            if s.labels {
                cv.text(at.0 as i64 + 7, at.1 as i64 - 12, &p.2, s.color, 1, false);
            }
        }
    }
    for (k, s) in chart.series.iter().enumerate() {
        let (x, y) = (left as i64 + plot_w as i64 - 8 * s.name.len() as i64 - 30, top as i64 + 8 + 14 * k as i64);
        cv.dot((x as f64, y as f64 + 3.0), 4, s.color);
        cv.text(x + 10, y, &s.name, s.color, 1, false);
    }
    cv.rgba
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(tick_step(10.0, 5.0), 2.0);
        assert_eq!(tick_step(0.3, 6.0), 0.05);
        assert_eq!(tick_label(0.15, 0.05), "0.15");
    }

    #[test]
    fn a_chart_draws_its_series_in_their_colours() {
        let chart = Chart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                name: "a".into(),
                color: [200, 0, 0],
                points: vec![(1.0, 1.0, "p".into()), (2.0, 3.0, "q".into()), (f64::NAN, 1.0, "nan".into())],
                lines: true,
                labels: true,
            }],
        };
        let rgba = draw(&chart, 320, 200);
        assert_eq!(rgba.len(), 320 * 200 * 4);
        let red = rgba.chunks(4).filter(|p| p[..3] == [200, 0, 0]).count();
        assert!(red > 50, "{red} red pixels");
    }
}
