//! A few SVG primitives written by hand (no plotting crate): a document
//! builder, data-to-pixel axes with "nice" ticks, a colour palette and a
//! line chart. Every number is written with a fixed, small number of
//! decimals so the files stay small and diff well.

use std::fmt::Write as _;

/// Escapes `&`, `<`, `>`, `"` and `'` for XML text and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}

/// Colour `i` of a qualitative palette (the ten "tab10" colours, then hues
/// spread by the golden angle, so any team size gets distinct colours).
pub fn colour(i: usize) -> String {
    const TAB10: [&str; 10] = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
        "#bcbd22", "#17becf",
    ];
    match TAB10.get(i) {
        Some(c) => (*c).to_string(),
        None => format!("hsl({:.0},70%,45%)", (i as f64 * 137.508) % 360.0),
    }
}

/// An SVG document under construction.
#[derive(Clone, Debug)]
pub struct Svg {
    width: f64,
    height: f64,
    body: String,
}

impl Svg {
    /// An empty `width × height` px document with a white background.
    pub fn new(width: f64, height: f64) -> Self {
        let mut s = Self {
            width,
            height,
            body: String::new(),
        };
        s.raw(&format!(
            r##"<rect x="0" y="0" width="{width:.0}" height="{height:.0}" fill="#ffffff"/>"##
        ));
        s
    }

    /// Appends raw SVG markup (must be well formed).
    pub fn raw(&mut self, markup: &str) {
        self.body.push_str(markup);
        self.body.push('\n');
    }

    /// A straight line.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), stroke: &str, width: f64, extra: &str) {
        self.raw(&format!(
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{stroke}" stroke-width="{width}" {extra}/>"#,
            a.0, a.1, b.0, b.1
        ));
    }

    /// A polyline through pixel points (nothing when fewer than two).
    pub fn polyline(&mut self, pts: &[(f64, f64)], stroke: &str, width: f64, extra: &str) {
        if pts.len() < 2 {
            return;
        }
        self.raw(&format!(
            r#"<polyline points="{}" fill="none" stroke="{stroke}" stroke-width="{width}" stroke-linejoin="round" {extra}/>"#,
            points(pts)
        ));
    }

    /// A closed polygon through pixel points (nothing when fewer than three).
    pub fn polygon(&mut self, pts: &[(f64, f64)], fill: &str, stroke: &str, extra: &str) {
        if pts.len() < 3 {
            return;
        }
        self.raw(&format!(
            r#"<polygon points="{}" fill="{fill}" stroke="{stroke}" {extra}/>"#,
            points(pts)
        ));
    }

    /// A circle of pixel radius `r`.
    pub fn circle(&mut self, c: (f64, f64), r: f64, fill: &str, stroke: &str, extra: &str) {
        self.raw(&format!(
            r#"<circle cx="{:.1}" cy="{:.1}" r="{:.2}" fill="{fill}" stroke="{stroke}" {extra}/>"#,
            c.0, c.1, r
        ));
    }

    /// Text at a pixel position; `anchor` is `start`, `middle` or `end`.
    pub fn text(&mut self, p: (f64, f64), size: f64, anchor: &str, text: &str, extra: &str) {
        self.raw(&format!(
            r#"<text x="{:.1}" y="{:.1}" font-size="{size}" text-anchor="{anchor}" font-family="sans-serif" {extra}>{}</text>"#,
            p.0,
            p.1,
            esc(text)
        ));
    }

    /// The finished document (with an XML declaration).
    pub fn finish(self) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n{}</svg>\n",
            self.body,
            w = self.width,
            h = self.height
        )
    }
}

fn points(pts: &[(f64, f64)]) -> String {
    let mut s = String::with_capacity(pts.len() * 12);
    for (i, p) in pts.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{:.1},{:.1}", p.0, p.1);
    }
    s
}

/// About `n` "nice" tick values (1, 2, 5 × 10^k steps) covering `[lo, hi]`.
/// Returns `[lo]` for an empty or non-finite range.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || n == 0 {
        return vec![if lo.is_finite() { lo } else { 0.0 }];
    }
    let raw = (hi - lo) / n as f64;
    let e = raw.log10().floor() as i32;
    let mag = 10f64.powi(e);
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| m * mag >= raw)
        .unwrap_or(10.0);
    let step = m * mag;
    // k·m·10^e, dividing by 10^−e for e < 0 so that 0.3 is 3/10, not 3 × 0.1.
    let value = |k: i64| {
        if e < 0 {
            k as f64 * m / 10f64.powi(-e)
        } else {
            k as f64 * step
        }
    };
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(value).collect()
}

/// A tick label: as few decimals as the tick step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let dec = if step >= 1.0 || step <= 0.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.dec$}")
}

/// A rectangle of the page mapped to data coordinates (y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axes {
    /// Left edge (px).
    pub left: f64,
    /// Top edge (px).
    pub top: f64,
    /// Width (px).
    pub width: f64,
    /// Height (px).
    pub height: f64,
    /// Data x at the left edge.
    pub x0: f64,
    /// Data x at the right edge.
    pub x1: f64,
    /// Data y at the bottom edge.
    pub y0: f64,
    /// Data y at the top edge.
    pub y1: f64,
}

impl Axes {
    /// Pixel position of data point `(x, y)`.
    pub fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let sx = if self.x1 > self.x0 {
            (x - self.x0) / (self.x1 - self.x0)
        } else {
            0.5
        };
        let sy = if self.y1 > self.y0 {
            (y - self.y0) / (self.y1 - self.y0)
        } else {
            0.5
        };
        (
            self.left + sx * self.width,
            self.top + (1.0 - sy) * self.height,
        )
    }

    /// Pixels per data unit along x.
    pub fn scale_x(&self) -> f64 {
        if self.x1 > self.x0 {
            self.width / (self.x1 - self.x0)
        } else {
            1.0
        }
    }

    /// A clip path with `id` covering the plot area.
    pub fn clip(&self, svg: &mut Svg, id: &str) {
        svg.raw(&format!(
            r#"<defs><clipPath id="{id}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath></defs>"#,
            self.left, self.top, self.width, self.height
        ));
    }

    /// Frame, grid, ticks and axis labels.
    pub fn frame(&self, svg: &mut Svg, xlabel: &str, ylabel: &str) {
        let xt = nice_ticks(self.x0, self.x1, 8);
        let yt = nice_ticks(self.y0, self.y1, 6);
        let step = |t: &[f64]| if t.len() > 1 { t[1] - t[0] } else { 1.0 };
        let (xs, ys) = (step(&xt), step(&yt));
        for &x in &xt {
            let (px, _) = self.px(x, self.y0);
            svg.line(
                (px, self.top),
                (px, self.top + self.height),
                "#e6e6e6",
                1.0,
                "",
            );
            svg.text(
                (px, self.top + self.height + 14.0),
                11.0,
                "middle",
                &tick_label(x, xs),
                "",
            );
        }
        for &y in &yt {
            let (_, py) = self.px(self.x0, y);
            svg.line(
                (self.left, py),
                (self.left + self.width, py),
                "#e6e6e6",
                1.0,
                "",
            );
            svg.text(
                (self.left - 5.0, py + 4.0),
                11.0,
                "end",
                &tick_label(y, ys),
                "",
            );
        }
        svg.raw(&format!(
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#333333"/>"##,
            self.left, self.top, self.width, self.height
        ));
        svg.text(
            (self.left + self.width / 2.0, self.top + self.height + 32.0),
            12.0,
            "middle",
            xlabel,
            "",
        );
        let (lx, ly) = (self.left - 42.0, self.top + self.height / 2.0);
        svg.text(
            (lx, ly),
            12.0,
            "middle",
            ylabel,
            &format!(r#"transform="rotate(-90 {lx:.1} {ly:.1})""#),
        );
    }
}

/// One line of a [`line_chart`]: `None` points break the line.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Stroke colour.
    pub colour: String,
    /// Data points in order; `None` leaves a gap.
    pub points: Vec<Option<(f64, f64)>>,
    /// Draw as a staircase (value held until the next point).
    pub steps: bool,
    /// Mark every data point with a dot.
    pub markers: bool,
    /// Extra attributes of every polyline of the series (e.g. `class=".."`).
    pub attrs: String,
}

impl Series {
    /// A plain line series.
    pub fn new(name: impl Into<String>, colour: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            colour: colour.into(),
            points: Vec::new(),
            steps: false,
            markers: false,
            attrs: String::new(),
        }
    }
}

/// Data range of the series' points, padded by `pad` × span (±0.5 when flat).
fn range(series: &[Series], pick: impl Fn((f64, f64)) -> f64, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in series.iter().flat_map(|s| s.points.iter().flatten()) {
        let v = pick(*p);
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = pad * (hi - lo);
    (lo - pad, hi + pad)
}

/// A titled line chart of `series` with a legend on the right; `ylim`
/// fixes the y range (else the data range, padded).
pub fn line_chart(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    ylim: Option<(f64, f64)>,
) -> String {
    let legend_w = if series.len() > 1 { 130.0 } else { 20.0 };
    let (w, h) = (640.0 + legend_w, 340.0);
    let mut svg = Svg::new(w, h);
    let (x0, x1) = range(series, |p| p.0, 0.0);
    let (y0, y1) = ylim.unwrap_or_else(|| range(series, |p| p.1, 0.05));
    let ax = Axes {
        left: 64.0,
        top: 30.0,
        width: 560.0,
        height: h - 30.0 - 50.0,
        x0,
        x1,
        y0,
        y1,
    };
    svg.text(
        (w / 2.0, 18.0),
        14.0,
        "middle",
        title,
        r#"font-weight="bold""#,
    );
    ax.frame(&mut svg, xlabel, ylabel);
    for s in series {
        for run in s.points.split(Option::is_none) {
            let mut pts = Vec::with_capacity(run.len() * 2);
            for (k, p) in run.iter().flatten().enumerate() {
                if s.steps && k > 0 {
                    let prev = pts.last().copied().unwrap_or((0.0, 0.0));
                    pts.push((ax.px(p.0, p.1).0, prev.1));
                }
                pts.push(ax.px(p.0, p.1));
            }
            if pts.len() == 1 {
                svg.circle(pts[0], 2.0, &s.colour, "none", &s.attrs);
            }
            svg.polyline(&pts, &s.colour, 1.6, &s.attrs);
            if s.markers {
                for p in run.iter().flatten() {
                    svg.circle(ax.px(p.0, p.1), 3.0, &s.colour, "none", "");
                }
            }
        }
    }
    if series.len() > 1 {
        legend(
            &mut svg,
            ax.left + ax.width + 14.0,
            ax.top + 4.0,
            series.iter().map(|s| (s.name.as_str(), s.colour.as_str())),
        );
    }
    svg.finish()
}

/// A legend: one coloured swatch and name per entry, top-left at `(x, y)`.
pub fn legend<'a>(
    svg: &mut Svg,
    x: f64,
    y: f64,
    entries: impl Iterator<Item = (&'a str, &'a str)>,
) {
    for (i, (name, colour)) in entries.enumerate() {
        let yy = y + 16.0 * i as f64;
        svg.line((x, yy + 6.0), (x + 18.0, yy + 6.0), colour, 3.0, "");
        svg.text((x + 24.0, yy + 10.0), 11.0, "start", name, "");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(
            nice_ticks(0.0, 35.0, 8),
            vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0]
        );
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(
            nice_ticks(-0.3, 0.3, 6),
            vec![-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
        );
        assert_eq!(nice_ticks(1.0, 1.0, 5), vec![1.0]);
        assert_eq!(nice_ticks(f64::NAN, 1.0, 5), vec![0.0]);
        assert_eq!(tick_label(0.6, 0.2), "0.6");
        assert_eq!(tick_label(15.0, 5.0), "15");
    }

    #[test]
    fn axes_map_corners() {
        let ax = Axes {
            left: 10.0,
            top: 20.0,
            width: 100.0,
            height: 50.0,
            x0: 0.0,
            x1: 10.0,
            y0: -1.0,
            y1: 1.0,
        };
        assert_eq!(ax.px(0.0, -1.0), (10.0, 70.0));
        assert_eq!(ax.px(10.0, 1.0), (110.0, 20.0));
        assert_eq!(ax.px(5.0, 0.0), (60.0, 45.0));
        assert_eq!(ax.scale_x(), 10.0);
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(esc(r#"a<b & "c">"#), "a&lt;b &amp; &quot;c&quot;&gt;");
        let mut s = Svg::new(10.0, 10.0);
        s.text((1.0, 1.0), 10.0, "start", "δ_t < 1 & ok", "");
        let doc = s.finish();
        assert!(doc.contains("δ_t &lt; 1 &amp; ok"));
    }
}
