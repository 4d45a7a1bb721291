//! Small self-contained SVG charts for the HTML report (no scripts, fonts or external URLs).

use std::fmt::Write;

const W: f64 = 560.0;
const H: f64 = 260.0;
const LEFT: f64 = 64.0;
const RIGHT: f64 = 16.0;
const TOP: f64 = 34.0;
const BOTTOM: f64 = 44.0;

/// One named data series and its colour (any CSS colour).
pub struct Series<'a, T: ?Sized> {
    pub name: &'a str,
    pub color: &'a str,
    pub data: &'a T,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// About five round tick values covering `lo..=hi`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 6.0).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn label(v: f64) -> String {
    if v == 0.0 || (v.abs() >= 0.01 && v.abs() < 1e5) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.1e}")
    }
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x0) / (self.x1 - self.x0).max(f64::MIN_POSITIVE) * (W - LEFT - RIGHT)
    }
    fn py(&self, y: f64) -> f64 {
        H - BOTTOM - (y - self.y0) / (self.y1 - self.y0).max(f64::MIN_POSITIVE) * (H - TOP - BOTTOM)
    }
}

fn open(svg: &mut String, title: &str, x_label: &str, y_label: &str) {
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="11"><rect width="{W}" height="{H}" fill="white"/><text x="{}" y="18" text-anchor="middle" font-size="13" font-weight="bold">{}</text><text x="{}" y="{}" text-anchor="middle">{}</text><text transform="translate(14,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        W / 2.0,
        escape(title),
        (LEFT + W - RIGHT) / 2.0,
        H - 8.0,
        escape(x_label),
        (TOP + H - BOTTOM) / 2.0,
        escape(y_label)
    );
}

fn axes(svg: &mut String, f: &Frame, x_ticks: bool) {
    let _ = write!(
        svg,
        r##"<line x1="{LEFT}" y1="{b}" x2="{r}" y2="{b}" stroke="#333"/><line x1="{LEFT}" y1="{TOP}" x2="{LEFT}" y2="{b}" stroke="#333"/>"##,
        b = H - BOTTOM,
        r = W - RIGHT
    );
    for y in ticks(f.y0, f.y1) {
        let py = f.py(y);
        let _ = write!(
            svg,
            r##"<line x1="{LEFT}" y1="{py:.1}" x2="{}" y2="{py:.1}" stroke="#eee"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - RIGHT,
            LEFT - 4.0,
            py + 4.0,
            label(y)
        );
    }
    if x_ticks {
        for x in ticks(f.x0, f.x1) {
            let px = f.px(x);
            let _ = write!(
                svg,
                r##"<line x1="{px:.1}" y1="{b}" x2="{px:.1}" y2="{}" stroke="#333"/><text x="{px:.1}" y="{}" text-anchor="middle">{}</text>"##,
                H - BOTTOM + 4.0,
                H - BOTTOM + 16.0,
                label(x),
                b = H - BOTTOM
            );
        }
    }
}

fn legend<T: ?Sized>(svg: &mut String, series: &[Series<'_, T>]) {
    for (i, s) in series.iter().enumerate() {
        let x = W - RIGHT - 150.0;
        let y = TOP + 6.0 + 16.0 * i as f64;
        let _ = write!(
            svg,
            r#"<rect x="{x}" y="{}" width="12" height="10" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            y - 9.0,
            escape(s.color),
            x + 16.0,
            y,
            escape(s.name)
        );
    }
}

/// A line chart of `(x, y)` points per series.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series<'_, [(f64, f64)]>]) -> String {
    let points = series.iter().flat_map(|s| s.data.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    let f = Frame { x0, x1, y0: 0.0, y1: if y1 > 0.0 { y1 * 1.05 } else { 1.0 } };
    let mut svg = String::new();
    open(&mut svg, title, x_label, y_label);
    axes(&mut svg, &f, true);
    for s in series {
        let path: Vec<String> =
            s.data.iter().map(|&(x, y)| format!("{:.1},{:.1}", f.px(x), f.py(y))).collect();
        let _ = write!(
            svg,
            r#"<polyline fill="none" stroke="{}" stroke-width="1.6" points="{}"/>"#,
            escape(s.color),
            path.join(" ")
        );
    }
    legend(&mut svg, series);
    svg.push_str("</svg>");
    svg
}

/// Grouped bars: one group per category, one bar per series (values ≥ 0; NaN draws nothing).
pub fn bar_chart(title: &str, y_label: &str, categories: &[String], series: &[Series<'_, [f64]>]) -> String {
    let y1 =
        series.iter().flat_map(|s| s.data.iter()).copied().filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    let f = Frame {
        x0: 0.0,
        x1: categories.len().max(1) as f64,
        y0: 0.0,
        y1: if y1 > 0.0 { y1 * 1.1 } else { 1.0 },
    };
    let mut svg = String::new();
    open(&mut svg, title, "", y_label);
    axes(&mut svg, &f, false);
    let group_w = f.px(1.0) - f.px(0.0);
    let bar_w = group_w * 0.8 / series.len().max(1) as f64;
    for (c, name) in categories.iter().enumerate() {
        let gx = f.px(c as f64) + group_w * 0.1;
        for (k, s) in series.iter().enumerate() {
            let Some(&v) = s.data.get(c).filter(|v| v.is_finite()) else { continue };
            let (top, base) = (f.py(v), f.py(0.0));
            let _ = write!(
                svg,
                r#"<rect x="{:.1}" y="{top:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>{}: {}</title></rect>"#,
                gx + bar_w * k as f64,
                bar_w * 0.95,
                base - top,
                escape(s.color),
                escape(s.name),
                label(v)
            );
        }
        let _ = write!(
            svg,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            f.px(c as f64 + 0.5),
            H - BOTTOM + 16.0,
            escape(name)
        );
    }
    legend(&mut svg, series);
    svg.push_str("</svg>");
    svg
}

/// Event times (seconds) as ticks, one row per series, over `0..duration_s`.
pub fn timeline(title: &str, duration_s: f64, series: &[Series<'_, [f64]>]) -> String {
    let f = Frame { x0: 0.0, x1: duration_s.max(1e-9), y0: 0.0, y1: series.len().max(1) as f64 };
    let mut svg = String::new();
    open(&mut svg, title, "time (s)", "");
    let _ = write!(
        svg,
        r##"<line x1="{LEFT}" y1="{b}" x2="{}" y2="{b}" stroke="#333"/>"##,
        W - RIGHT,
        b = H - BOTTOM
    );
    for x in ticks(f.x0, f.x1) {
        let px = f.px(x);
        let _ = write!(
            svg,
            r##"<line x1="{px:.1}" y1="{TOP}" x2="{px:.1}" y2="{}" stroke="#eee"/><text x="{px:.1}" y="{}" text-anchor="middle">{}</text>"##,
            H - BOTTOM,
            H - BOTTOM + 16.0,
            label(x)
        );
    }
    for (row, s) in series.iter().enumerate() {
        let (top, bottom) = (f.py(row as f64 + 0.85), f.py(row as f64 + 0.15));
        let _ = write!(
            svg,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 4.0,
            (top + bottom) / 2.0 + 4.0,
            escape(s.name)
        );
        for &t in s.data.iter().filter(|t| (0.0..=duration_s).contains(*t)) {
            let px = f.px(t);
            let _ = write!(
                svg,
                r#"<line x1="{px:.1}" y1="{top:.1}" x2="{px:.1}" y2="{bottom:.1}" stroke="{}" stroke-width="1.4"/>"#,
                escape(s.color)
            );
        }
    }
    svg.push_str("</svg>");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(0.0, 0.3).len(), 7);
    }

    #[test]
    fn charts_are_escaped_svg() {
        let pts = [(0.0, 1.0), (1.0, 2.0)];
        let svg = line_chart("a<b", "x", "y", &[Series { name: "ref & gen", color: "#123", data: &pts[..] }]);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert!(svg.contains("a&lt;b") && svg.contains("ref &amp; gen") && svg.contains("<polyline"));
        let bars =
            bar_chart("t", "y", &["A".into()], &[Series { name: "s", color: "red", data: &[2.0][..] }]);
        assert!(bars.contains("<rect x=") && bars.contains(">A</text>"));
        let tl = timeline("t", 2.0, &[Series { name: "onsets", color: "blue", data: &[0.5, 1.5, 3.0][..] }]);
        assert_eq!(tl.matches("stroke=\"blue\"").count(), 2);
    }
}
