//! Small hand-written SVG plots for the reports: one x–y chart per file with axes (nice 1–2–2.5–5
//! ticks, tick labels, axis labels), any number of series (line, scatter, or line with markers),
//! a legend to the right of the plot area and optional reference markers (e.g. the paper's values)
//! as hollow diamonds or dashed horizontal lines. Default size 800 × 420 px.
//!
//! The output is deterministic (fixed palette, fixed number formatting, no timestamps or random
//! ids) and self-contained (no scripts, no external fonts). Every series is drawn as exactly one
//! `<path class="series" …>` element (markers of a line-with-markers series through SVG `<marker>`
//! definitions, scatter points as circular sub-paths of the one path); reference markers are
//! `<path class="reference" …>` elements. Points with a non-finite coordinate are skipped (a line
//! is broken there).
//!
//! ```
//! use rockdem::report::plot::{Plot, Series};
//! let svg = Plot::new("Peak strength", "c̄ [MPa]", "q_peak [MPa]")
//!     .with(Series::line_markers("GPM", vec![(10.0, 20.0), (30.0, 45.0), (50.0, 60.0)]))
//!     .reference_point("paper GPM", 50.0, 107.89)
//!     .render();
//! assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
//! ```

use std::fmt::Write as _;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Polyline through the points.
    Line,
    /// Filled circles, no line.
    Scatter,
    /// Polyline with a filled circle at every point.
    LineMarkers,
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in data units; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Colour (any SVG colour); None = the next colour of the palette.
    pub color: Option<String>,
    /// Dashed line.
    pub dashed: bool,
}

impl Series {
    /// A series with the given style.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            color: None,
            dashed: false,
        }
    }

    /// A polyline.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Line)
    }

    /// Points only.
    pub fn scatter(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::Scatter)
    }

    /// A polyline with a marker at every point.
    pub fn line_markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(name, points, Style::LineMarkers)
    }

    /// Set the colour.
    pub fn color(mut self, c: impl Into<String>) -> Self {
        self.color = Some(c.into());
        self
    }

    /// Draw dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A reference marker (drawn in grey/black, listed in the legend).
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// A hollow diamond at (x, y).
    Point {
        /// Legend text.
        label: String,
        /// x [data units].
        x: f64,
        /// y [data units].
        y: f64,
        /// Outline colour (None: black).
        color: Option<String>,
    },
    /// A dashed horizontal line at y across the plot.
    HLine {
        /// Legend text.
        label: String,
        /// y [data units].
        y: f64,
    },
}

/// One chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Data series.
    pub series: Vec<Series>,
    /// Reference markers.
    pub references: Vec<Reference>,
    /// Fixed x range (else from the data, widened to nice ticks).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range.
    pub y_range: Option<(f64, f64)>,
    /// Include y = 0 in the automatic y range.
    pub y_from_zero: bool,
    /// Same scale on both axes (e.g. Mohr circles).
    pub equal_aspect: bool,
    /// Small note under the plot (e.g. a caveat).
    pub note: Option<String>,
    /// Total width [px].
    pub width: f64,
    /// Total height [px].
    pub height: f64,
}

/// Fixed palette (colour-blind-friendly Okabe–Ito order, then greys).
pub const PALETTE: [&str; 10] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000",
    "#7F7F7F", "#8C564B",
];

const LEFT: f64 = 72.0;
const RIGHT_LEGEND: f64 = 290.0;
const TOP: f64 = 36.0;
const BOTTOM: f64 = 52.0;
const NOTE_H: f64 = 18.0;

/// Escape text for XML.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            _ => o.push(c),
        }
    }
    o
}

/// A "nice" tick step (1, 2, 2.5 or 5 × 10^k) giving about `target` intervals over `span`.
pub fn nice_step(span: f64, target: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let n = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 2.5 {
        2.5
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    n * mag
}

/// Decimals needed to print multiples of `step` exactly.
fn decimals(step: f64) -> usize {
    let mut d = 0;
    while d < 10 {
        let s = step * 10f64.powi(d as i32);
        if (s - s.round()).abs() < 1e-6 * s.abs().max(1.0) {
            break;
        }
        d += 1;
    }
    d
}

/// Format a tick value with `d` decimals (no "-0").
fn fmt_tick(v: f64, d: usize) -> String {
    let s = format!("{v:.d$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Data range widened to whole tick steps; degenerate ranges are padded.
fn nice_range(lo: f64, hi: f64) -> (f64, f64, f64) {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let pad = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        lo -= pad;
        hi += pad;
    }
    // A start just below zero (e.g. a stress curve's first point at −0.01) would cost a whole
    // negative tick interval: start at zero instead.
    if lo < 0.0 && hi > 0.0 && -lo < 0.02 * (hi - lo) {
        lo = 0.0;
    }
    let step = nice_step(hi - lo, 5);
    let a = (lo / step + 1e-9).floor() * step;
    let b = (hi / step - 1e-9).ceil() * step;
    (a, b, step)
}

/// Coordinates as fixed two-decimal text.
fn c(v: f64) -> String {
    format!("{v:.2}")
}

/// The plot area [px] and the axis ranges and tick steps [data units] of one render.
#[derive(Debug, Clone, Copy)]
struct Frame {
    /// Lower end of the x axis.
    x0: f64,
    /// Upper end of the x axis.
    x1: f64,
    /// x tick step.
    xs: f64,
    /// Lower end of the y axis.
    y0: f64,
    /// Upper end of the y axis.
    y1: f64,
    /// y tick step.
    ys: f64,
    /// Plot-area width [px].
    pw: f64,
    /// Plot-area height [px].
    ph: f64,
}

impl Frame {
    /// Pixel x of data x: LEFT + (v − x0)/(x1 − x0)·pw.
    fn sx(&self, v: f64) -> f64 {
        LEFT + (v - self.x0) / (self.x1 - self.x0) * self.pw
    }

    /// Pixel y of data y (upwards): TOP + ph − (v − y0)/(y1 − y0)·ph.
    fn sy(&self, v: f64) -> f64 {
        TOP + self.ph - (v - self.y0) / (self.y1 - self.y0) * self.ph
    }
}

impl Plot {
    /// An empty chart (800 × 420 px).
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            references: Vec::new(),
            x_range: None,
            y_range: None,
            y_from_zero: false,
            equal_aspect: false,
            note: None,
            width: 800.0,
            height: 420.0,
        }
    }

    /// Add a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Add a reference point (hollow black diamond).
    pub fn reference_point(mut self, label: impl Into<String>, x: f64, y: f64) -> Self {
        self.references.push(Reference::Point {
            label: label.into(),
            x,
            y,
            color: None,
        });
        self
    }

    /// Add a reference point (hollow diamond) with an outline colour.
    pub fn reference_point_colored(
        mut self,
        label: impl Into<String>,
        x: f64,
        y: f64,
        color: impl Into<String>,
    ) -> Self {
        self.references.push(Reference::Point {
            label: label.into(),
            x,
            y,
            color: Some(color.into()),
        });
        self
    }

    /// Add a reference horizontal line.
    pub fn reference_hline(mut self, label: impl Into<String>, y: f64) -> Self {
        self.references.push(Reference::HLine {
            label: label.into(),
            y,
        });
        self
    }

    /// Include y = 0 in the range.
    pub fn from_zero(mut self) -> Self {
        self.y_from_zero = true;
        self
    }

    /// Set a note line under the chart.
    pub fn note(mut self, n: impl Into<String>) -> Self {
        self.note = Some(n.into());
        self
    }

    fn data_bounds(&self) -> ((f64, f64), (f64, f64)) {
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        let mut add = |px: f64, py: f64, with_x: bool| {
            if with_x {
                x.0 = x.0.min(px);
                x.1 = x.1.max(px);
            }
            y.0 = y.0.min(py);
            y.1 = y.1.max(py);
        };
        for s in &self.series {
            for &(px, py) in &s.points {
                if px.is_finite() && py.is_finite() {
                    add(px, py, true);
                }
            }
        }
        for r in &self.references {
            match *r {
                Reference::Point { x: px, y: py, .. } if px.is_finite() && py.is_finite() => {
                    add(px, py, true)
                }
                Reference::HLine { y: py, .. } if py.is_finite() => add(0.0, py, false),
                _ => {}
            }
        }
        if self.y_from_zero {
            y.0 = y.0.min(0.0);
            y.1 = y.1.max(0.0);
        }
        (x, y)
    }

    /// The SVG document: head (title, clip path, markers), axes with grid and ticks, series,
    /// reference markers, legend, note.
    pub fn render(&self) -> String {
        let f = self.frame();
        let colors = self.series_colors();
        let mut o = String::new();
        self.write_head(&mut o, &f, &colors);
        self.write_axes(&mut o, &f);
        self.write_series(&mut o, &f, &colors);
        self.write_references(&mut o, &f);
        self.write_legend(&mut o, &f, &colors);
        if let Some(n) = &self.note {
            let _ = writeln!(
                o,
                r##"<text x="{}" y="{}" font-size="11" fill="#444444">{}</text>"##,
                c(LEFT),
                c(self.height - 8.0),
                escape(n)
            );
        }
        o.push_str("</svg>\n");
        o
    }

    /// Axis ranges and tick steps (given, or from the data widened to nice ticks; with
    /// `equal_aspect` one range is extended so both axes have the same scale) and the plot area.
    fn frame(&self) -> Frame {
        let (bx, by) = self.data_bounds();
        let (mut x0, mut x1, mut xs) = match self.x_range {
            Some((a, b)) => (a, b, nice_step(b - a, 5)),
            None => nice_range(bx.0, bx.1),
        };
        let (mut y0, mut y1, mut ys) = match self.y_range {
            Some((a, b)) => (a, b, nice_step(b - a, 5)),
            None => nice_range(by.0, by.1),
        };
        let note_h = if self.note.is_some() { NOTE_H } else { 0.0 };
        let pw = self.width - LEFT - RIGHT_LEGEND;
        let ph = self.height - TOP - BOTTOM - note_h;
        if self.equal_aspect {
            let ux = (x1 - x0) / pw;
            let uy = (y1 - y0) / ph;
            if ux > uy {
                let extra = ux * ph - (y1 - y0);
                y1 += extra;
            } else {
                let extra = uy * pw - (x1 - x0);
                x1 += extra;
            }
            xs = nice_step(x1 - x0, 5);
            ys = nice_step(y1 - y0, 5);
            if self.x_range.is_none() && x0 > 0.0 && bx.0 >= 0.0 {
                x0 = x0.max(0.0);
            }
            if self.y_range.is_none() && y0 > 0.0 && by.0 >= 0.0 {
                y0 = y0.max(0.0);
            }
        }
        Frame {
            x0,
            x1,
            xs,
            y0,
            y1,
            ys,
            pw,
            ph,
        }
    }

    /// Colour of each series: its own, else the palette in order.
    fn series_colors(&self) -> Vec<String> {
        self.series
            .iter()
            .enumerate()
            .map(|(k, s)| {
                s.color
                    .clone()
                    .unwrap_or_else(|| PALETTE[k % PALETTE.len()].to_string())
            })
            .collect()
    }

    /// `<svg>` opening, title, definitions (plot-area clip path, one marker per line-with-markers
    /// series) and the white background.
    fn write_head(&self, o: &mut String, f: &Frame, colors: &[String]) {
        let (pw, ph) = (f.pw, f.ph);
        let _ = writeln!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#,
            w = c(self.width),
            h = c(self.height)
        );
        let _ = writeln!(o, "<title>{}</title>", escape(&self.title));
        let _ = writeln!(o, "<defs>");
        let _ = writeln!(
            o,
            r#"<clipPath id="plot-area"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
            c(LEFT),
            c(TOP),
            c(pw),
            c(ph)
        );
        for (k, s) in self.series.iter().enumerate() {
            if s.style == Style::LineMarkers {
                let _ = writeln!(
                    o,
                    r#"<marker id="m{k}" viewBox="-4 -4 8 8" markerWidth="7" markerHeight="7" markerUnits="userSpaceOnUse"><circle r="3.5" fill="{}"/></marker>"#,
                    escape(&colors[k])
                );
            }
        }
        let _ = writeln!(o, "</defs>");
        let _ = writeln!(
            o,
            r#"<rect x="0" y="0" width="{}" height="{}" fill="white"/>"#,
            c(self.width),
            c(self.height)
        );
    }

    /// Grid lines, ticks and tick labels on both axes, the plot-area frame, title and axis labels.
    fn write_axes(&self, o: &mut String, f: &Frame) {
        let Frame {
            x0,
            x1,
            xs,
            y0,
            y1,
            ys,
            pw,
            ph,
        } = *f;
        let sx = |v: f64| f.sx(v);
        let sy = |v: f64| f.sy(v);
        // Grid and ticks.
        let xd = decimals(xs);
        let yd = decimals(ys);
        let mut t = (x0 / xs - 1e-9).ceil() * xs;
        while t <= x1 + 1e-9 * xs {
            let px = sx(t);
            let _ = writeln!(
                o,
                r##"<line x1="{p}" y1="{}" x2="{p}" y2="{}" stroke="#e5e5e5"/><line x1="{p}" y1="{}" x2="{p}" y2="{}" stroke="black"/><text x="{p}" y="{}" text-anchor="middle">{}</text>"##,
                c(TOP),
                c(TOP + ph),
                c(TOP + ph),
                c(TOP + ph + 5.0),
                c(TOP + ph + 18.0),
                fmt_tick(t, xd),
                p = c(px)
            );
            t += xs;
        }
        let mut t = (y0 / ys - 1e-9).ceil() * ys;
        while t <= y1 + 1e-9 * ys {
            let py = sy(t);
            let _ = writeln!(
                o,
                r##"<line x1="{}" y1="{p}" x2="{}" y2="{p}" stroke="#e5e5e5"/><line x1="{}" y1="{p}" x2="{}" y2="{p}" stroke="black"/><text x="{}" y="{}" text-anchor="end">{}</text>"##,
                c(LEFT),
                c(LEFT + pw),
                c(LEFT - 5.0),
                c(LEFT),
                c(LEFT - 8.0),
                c(py + 4.0),
                fmt_tick(t, yd),
                p = c(py)
            );
            t += ys;
        }
        let _ = writeln!(
            o,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="black"/>"#,
            c(LEFT),
            c(TOP),
            c(pw),
            c(ph)
        );
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"#,
            c(LEFT + 0.5 * pw),
            c(TOP - 14.0),
            escape(&self.title)
        );
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            c(LEFT + 0.5 * pw),
            c(TOP + ph + 38.0),
            escape(&self.x_label)
        );
        let _ = writeln!(
            o,
            r#"<text x="{x}" y="{y}" text-anchor="middle" transform="rotate(-90 {x} {y})">{}</text>"#,
            escape(&self.y_label),
            x = c(18.0),
            y = c(TOP + 0.5 * ph)
        );
    }

    /// One `<path class="series">` per series, clipped to the plot area.
    fn write_series(&self, o: &mut String, f: &Frame, colors: &[String]) {
        let sx = |v: f64| f.sx(v);
        let sy = |v: f64| f.sy(v);
        // Series.
        for (k, s) in self.series.iter().enumerate() {
            let mut d = String::new();
            let mut pen_down = false;
            for &(px, py) in &s.points {
                if !(px.is_finite() && py.is_finite()) {
                    pen_down = false;
                    continue;
                }
                let (qx, qy) = (sx(px), sy(py));
                match s.style {
                    Style::Scatter => {
                        let r = 3.5;
                        let _ = write!(
                            d,
                            "M{} {}a{r} {r} 0 1 0 {} 0a{r} {r} 0 1 0 -{} 0",
                            c(qx - r),
                            c(qy),
                            c(2.0 * r),
                            c(2.0 * r)
                        );
                    }
                    _ => {
                        let _ =
                            write!(d, "{}{} {}", if pen_down { "L" } else { "M" }, c(qx), c(qy));
                        pen_down = true;
                    }
                }
            }
            let color = escape(&colors[k]);
            let dash = if s.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            };
            let (fill, stroke, markers) = match s.style {
                Style::Scatter => (color.clone(), "none".to_string(), String::new()),
                Style::Line => ("none".into(), color.clone(), String::new()),
                Style::LineMarkers => (
                    "none".into(),
                    color.clone(),
                    format!(
                        r#" marker-start="url(#m{k})" marker-mid="url(#m{k})" marker-end="url(#m{k})""#
                    ),
                ),
            };
            let _ = writeln!(
                o,
                r#"<path class="series" data-name="{}" d="{d}" fill="{fill}" stroke="{stroke}" stroke-width="1.8"{dash}{markers} clip-path="url(#plot-area)"/>"#,
                escape(&s.name)
            );
        }
    }

    /// Reference diamonds and dashed horizontal lines (the latter only inside the y range).
    fn write_references(&self, o: &mut String, f: &Frame) {
        let (y0, y1, pw) = (f.y0, f.y1, f.pw);
        let sx = |v: f64| f.sx(v);
        let sy = |v: f64| f.sy(v);
        // References.
        for r in &self.references {
            match r {
                Reference::Point { label, x, y, color } if x.is_finite() && y.is_finite() => {
                    let (qx, qy) = (sx(*x), sy(*y));
                    let a = 6.0;
                    let _ = writeln!(
                        o,
                        r#"<path class="reference" data-name="{}" d="M{} {}L{} {}L{} {}L{} {}Z" fill="none" stroke="{}" stroke-width="1.6"/>"#,
                        escape(label),
                        c(qx),
                        c(qy - a),
                        c(qx + a),
                        c(qy),
                        c(qx),
                        c(qy + a),
                        c(qx - a),
                        c(qy),
                        escape(color.as_deref().unwrap_or("black"))
                    );
                }
                Reference::HLine { label, y } if y.is_finite() && *y >= y0 && *y <= y1 => {
                    let qy = sy(*y);
                    let _ = writeln!(
                        o,
                        r##"<path class="reference" data-name="{}" d="M{} {}L{} {}" fill="none" stroke="#555555" stroke-width="1.2" stroke-dasharray="3 3"/>"##,
                        escape(label),
                        c(LEFT),
                        c(qy),
                        c(LEFT + pw),
                        c(qy)
                    );
                }
                _ => {}
            }
        }
    }

    /// The legend right of the plot area: one row per series, then one per reference.
    fn write_legend(&self, o: &mut String, f: &Frame, colors: &[String]) {
        let lx = LEFT + f.pw + 14.0;
        let mut ly = TOP + 8.0;
        for (k, s) in self.series.iter().enumerate() {
            let color = escape(&colors[k]);
            match s.style {
                Style::Scatter => {
                    let _ = write!(
                        o,
                        r#"<circle cx="{}" cy="{}" r="3.5" fill="{color}"/>"#,
                        c(lx + 11.0),
                        c(ly)
                    );
                }
                _ => {
                    let dash = if s.dashed {
                        r#" stroke-dasharray="6 4""#
                    } else {
                        ""
                    };
                    let _ = write!(
                        o,
                        r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="{color}" stroke-width="1.8"{dash}/>"#,
                        c(lx),
                        c(lx + 22.0),
                        y = c(ly)
                    );
                    if s.style == Style::LineMarkers {
                        let _ = write!(
                            o,
                            r#"<circle cx="{}" cy="{}" r="3.5" fill="{color}"/>"#,
                            c(lx + 11.0),
                            c(ly)
                        );
                    }
                }
            }
            let _ = writeln!(
                o,
                r#"<text x="{}" y="{}">{}</text>"#,
                c(lx + 28.0),
                c(ly + 4.0),
                escape(&s.name)
            );
            ly += 17.0;
        }
        for r in &self.references {
            match r {
                Reference::Point { label, color, .. } => {
                    let (qx, qy, a) = (lx + 11.0, ly, 5.0);
                    let _ = write!(
                        o,
                        r#"<polygon points="{},{} {},{} {},{} {},{}" fill="none" stroke="{}" stroke-width="1.4"/>"#,
                        c(qx),
                        c(qy - a),
                        c(qx + a),
                        c(qy),
                        c(qx),
                        c(qy + a),
                        c(qx - a),
                        c(qy),
                        escape(color.as_deref().unwrap_or("black"))
                    );
                    let _ = writeln!(
                        o,
                        r#"<text x="{}" y="{}">{}</text>"#,
                        c(lx + 28.0),
                        c(ly + 4.0),
                        escape(label)
                    );
                }
                Reference::HLine { label, .. } => {
                    let _ = write!(
                        o,
                        r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#555555" stroke-width="1.2" stroke-dasharray="3 3"/>"##,
                        c(lx),
                        c(lx + 22.0),
                        y = c(ly)
                    );
                    let _ = writeln!(
                        o,
                        r#"<text x="{}" y="{}">{}</text>"#,
                        c(lx + 28.0),
                        c(ly + 4.0),
                        escape(label)
                    );
                }
            }
            ly += 17.0;
        }
    }

    /// Render and write to `path` (atomically).
    pub fn write(&self, path: &std::path::Path) -> crate::Result<()> {
        crate::lab::specimen::write_atomic(path, self.render().as_bytes())
    }
}
