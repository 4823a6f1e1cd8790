//! The one plot style of the crate's reports (plotters' SVG backend): linear or logarithmic axes
//! over the data's range, logarithmic ones labelled at every decade inside it (10⁻², 10⁻¹, …; and
//! at 2·10ᵏ, 5·10ᵏ where the range holds fewer than two decades); a marker at each data point
//! where the points are data (not a sampled curve), and no other marker; vertical intervals where
//! a series has them, drawn as plain segments with caps (what they span is the caller's caption);
//! the title wrapped to fit the canvas; the legend outside the data, to the right, its labels
//! wrapped to its width; axis labels with symbols and units; one palette (matplotlib's tab10).
//! Every SVG the crate draws goes through [`draw`].

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::prelude::*;
use plotters::style::text_anchor;

use crate::error::{Error, Result};

/// One named series.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// The points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Vertical intervals (x, lo, hi), drawn as error bars.
    pub intervals: Vec<(f64, f64, f64)>,
    /// Draw a marker at each point (data, not a sampled curve).
    pub markers: bool,
    /// Draw a dashed line (a bound or a reference, beside measured data).
    pub dashed: bool,
    /// The palette index of the colour (None: the series' own index), so that a reference curve
    /// can share the colour of the data it belongs to.
    pub colour: Option<usize>,
}

impl Series {
    /// A curve (line, no markers).
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            ..Series::default()
        }
    }

    /// Data points (line and markers).
    pub fn data(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            markers: true,
            ..Series::default()
        }
    }
}

/// A figure: title, axes, series.
#[derive(Debug, Clone, Default)]
pub struct Figure {
    /// What is compared.
    pub title: String,
    /// The x-axis label, with symbol and unit.
    pub x_label: String,
    /// The y-axis label, with symbol and unit.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// The series.
    pub series: Vec<Series>,
}

/// matplotlib's tab10, then plotters' palette.
fn colour(k: usize) -> RGBAColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    match TAB10.get(k) {
        Some(&(r, g, b)) => RGBColor(r, g, b).to_rgba(),
        None => Palette99::pick(k).to_rgba(),
    }
}

/// "10⁻³" for 1e-3: a decade label with superscript digits.
pub fn decade_label(v: f64) -> String {
    let e = v.log10().round() as i64;
    if (v.log10() - e as f64).abs() > 1e-6 {
        // not a decade: plain short form
        return format!("{v:.2e}");
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(SUP[c.to_digit(10).expect("digit") as usize]);
    }
    s
}

/// The span of the values in plot coordinates (log10 of the values on a log axis, positive values
/// only), padded by 4% of the span on each side: the axis runs over the data, not to whole decades.
fn span(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() && (!log || v > 0.0) {
            let u = if log { v.log10() } else { v };
            lo = lo.min(u);
            hi = hi.max(u);
        }
    }
    if !lo.is_finite() {
        return if log { (-1.0, 1.0) } else { (0.0, 1.0) };
    }
    let pad = if hi > lo {
        0.04 * (hi - lo)
    } else if log {
        0.5
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// The tick positions of an axis over [a, b] in plot coordinates: labelled (bold) and grid-only
/// (light). A log axis labels every decade inside the range, and 2·10ᵏ and 5·10ᵏ as well when the
/// range holds fewer than two decades; its light lines are at m·10ᵏ, m = 2…9. A linear axis has
/// about six labelled ticks at multiples of 1, 2 or 5 × 10ᵏ.
pub fn ticks(a: f64, b: f64, log: bool) -> (Vec<f64>, Vec<f64>) {
    let inside = |u: f64| u >= a - 1e-9 * (b - a).abs() && u <= b + 1e-9 * (b - a).abs();
    if log {
        let (k0, k1) = (a.floor() as i64, b.ceil() as i64);
        let mut bold: Vec<f64> = (k0..=k1).map(|k| k as f64).filter(|&u| inside(u)).collect();
        for mantissas in [
            &[2.0, 5.0][..],
            &[2.0, 3.0, 5.0, 7.0][..],
            &[1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0][..],
        ] {
            if bold.len() >= 2 {
                break;
            }
            for k in k0..=k1 {
                for m in mantissas {
                    let u = (m * 10f64.powi(k as i32)).log10();
                    if inside(u) && !bold.iter().any(|x| (x - u).abs() < 1e-9) {
                        bold.push(u);
                    }
                }
            }
            bold.sort_by(f64::total_cmp);
        }
        if bold.len() < 2 {
            // a range inside one step of the mantissas (e.g. 0.11 to 0.13): the linear axis's
            // ticks of the values, at their logarithms
            let (bl, _) = ticks(10f64.powf(a), 10f64.powf(b), false);
            bold = bl
                .into_iter()
                .filter(|&v| v > 0.0)
                .map(f64::log10)
                .filter(|&u| inside(u))
                .collect();
        }
        let light = (k0..=k1)
            .flat_map(|k| (1..10).map(move |m| (m as f64 * 10f64.powi(k as i32)).log10()))
            .filter(|&u| inside(u))
            .collect();
        (bold, light)
    } else {
        let raw = (b - a).abs() / 6.0;
        if raw <= 0.0 || !raw.is_finite() {
            return (vec![a], vec![]);
        }
        let e = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * e)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * e);
        let mult = |st: f64| -> Vec<f64> {
            let (i0, i1) = ((a / st).ceil() as i64, (b / st).floor() as i64);
            (i0..=i1).map(|i| i as f64 * st).collect()
        };
        (mult(step), mult(step / 5.0))
    }
}

/// A linear axis in plot coordinates with its own ticks ([`ticks`]).
struct Axis {
    lo: f64,
    hi: f64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Ranged for Axis {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi.to_bits() == self.lo.to_bits() {
            return (limit.1 - limit.0) / 2;
        }
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (t * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The label of a tick of a log axis at u = log10(v): "10ᵏ" at a decade, "m·10ᵏ" between.
fn log_label(u: f64) -> String {
    let k = u.floor();
    if (u - u.round()).abs() < 1e-9 {
        return decade_label(10f64.powf(u.round()));
    }
    let m = 10f64.powf(u - k);
    let m = (m * 100.0).round() / 100.0;
    let m = if (m - m.round()).abs() < 1e-9 {
        format!("{}", m.round() as i64)
    } else {
        // up to two decimals (a narrow axis's linear ticks, e.g. 1.15·10⁻¹), no trailing zero
        format!("{m:.2}").trim_end_matches('0').to_string()
    };
    format!("{m}·{}", decade_label(10f64.powf(k)))
}

/// Splits `text` into lines of at most `width` characters at spaces (a longer word is its own
/// line).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in text.split(' ') {
        if !cur.is_empty() && cur.chars().count() + 1 + w.chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// The average advance of a character of the sans-serif font, in units of its size (DejaVu Sans
/// is about 0.55; a little more, so that estimated widths are not short).
const CHAR_WIDTH: f64 = 0.6;

fn io_err(path: &std::path::Path, e: impl std::fmt::Display) -> Error {
    Error::io("write", path, std::io::Error::other(e.to_string()))
}

/// The canvas (pixels): width, height, the legend's width at the right.
const WIDTH: u32 = 960;
const HEIGHT: u32 = 560;
const LEGEND: u32 = 270;

/// Draws `fig` as an SVG at `path`: the title wrapped to fit the canvas, the axes over the data's
/// range (log axes in log10 coordinates, every decade in the range labelled), the series, the
/// error bars as plain vertical segments with caps (no marker that is not data), the legend at the
/// right with labels wrapped to its width.
pub fn draw(path: &std::path::Path, fig: &Figure) -> Result<()> {
    let tx = |v: f64| if fig.x_log { v.log10() } else { v };
    let ty = |v: f64| if fig.y_log { v.log10() } else { v };
    let xs = fig.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = fig.series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.intervals.iter().flat_map(|i| [i.1, i.2]))
    });
    let (x0, x1) = span(xs, fig.x_log);
    let (y0, y1) = span(ys, fig.y_log);
    let (xb, xl) = ticks(x0, x1, fig.x_log);
    let (yb, yl) = ticks(y0, y1, fig.y_log);
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io_err(path, e))?;
    // the title: one line at 17 px if it fits the canvas, else wrapped to two or more at 15 px
    let usable = (WIDTH - 20) as f64;
    let (size, lines) = {
        let one = (usable / (CHAR_WIDTH * 17.0)) as usize;
        if fig.title.chars().count() <= one {
            (17.0, vec![fig.title.clone()])
        } else {
            (
                15.0,
                wrap(&fig.title, (usable / (CHAR_WIDTH * 15.0)) as usize),
            )
        }
    };
    let title_h = 14 + lines.len() as u32 * (size as u32 + 3);
    let (title_area, body) = root.split_vertically(title_h);
    for (k, l) in lines.iter().enumerate() {
        let style = TextStyle::from(("sans-serif", size).into_font()).pos(text_anchor::Pos::new(
            text_anchor::HPos::Center,
            text_anchor::VPos::Top,
        ));
        title_area
            .draw(&Text::new(
                l.clone(),
                ((WIDTH / 2) as i32, 6 + k as i32 * (size as i32 + 3)),
                style,
            ))
            .map_err(|e| io_err(path, e))?;
    }
    let (plot_area, legend_area) = body.split_horizontally(WIDTH - LEGEND);
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(78)
        .build_cartesian_2d(
            Axis {
                lo: x0,
                hi: x1,
                bold: xb,
                light: xl,
            },
            Axis {
                lo: y0,
                hi: y1,
                bold: yb,
                light: yl,
            },
        )
        .map_err(|e| io_err(path, e))?;
    // a tick at zero computed as a difference of round numbers prints as 0, not 1e-17
    let spn = (y1 - y0).abs().max((x1 - x0).abs());
    let lin = |v: &f64| {
        if v.abs() < 1e-12 * spn.max(1e-300) {
            "0".to_string()
        } else if v.abs() >= 1e4 || (v.abs() < 1e-3 && *v != 0.0) {
            format!("{v:.1e}")
        } else {
            format!("{v:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        }
    };
    let xf = |v: &f64| if fig.x_log { log_label(*v) } else { lin(v) };
    let yf = |v: &f64| if fig.y_log { log_label(*v) } else { lin(v) };
    chart
        .configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style(("sans-serif", 13))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .draw()
        .map_err(|e| io_err(path, e))?;
    let ok = |x: f64, y: f64| {
        x.is_finite() && y.is_finite() && (!fig.x_log || x > 0.0) && (!fig.y_log || y > 0.0)
    };
    for (k, s) in fig.series.iter().enumerate() {
        let c = colour(s.colour.unwrap_or(k));
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| ok(x, y))
            .map(|(x, y)| (tx(x), ty(y)))
            .collect();
        if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, c.stroke_width(2)))
                .map_err(|e| io_err(path, e))?;
        } else {
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(|e| io_err(path, e))?;
        }
        if s.markers {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(|e| io_err(path, e))?;
        }
        for &(x, lo, hi) in &s.intervals {
            if !(ok(x, lo) && ok(x, hi)) || hi <= lo {
                continue;
            }
            let (x, lo, hi) = (tx(x), ty(lo), ty(hi));
            let style = c.stroke_width(1);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    style,
                )))
                .map_err(|e| io_err(path, e))?;
            for end in [lo, hi] {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((x, end)) + PathElement::new(vec![(-4, 0), (4, 0)], style),
                    ))
                    .map_err(|e| io_err(path, e))?;
            }
        }
    }
    // the legend, outside the data, each label wrapped to the legend's width
    let lsize = 13.0;
    let chars = ((LEGEND - 56) as f64 / (CHAR_WIDTH * lsize)) as usize;
    let font = ("sans-serif", lsize).into_font();
    let mut y = 30;
    for (k, s) in fig.series.iter().enumerate() {
        let c = colour(s.colour.unwrap_or(k));
        let style = c.stroke_width(2);
        if s.dashed {
            for x in [10, 24] {
                legend_area
                    .draw(&PathElement::new(vec![(x, y), (x + 9, y)], style))
                    .map_err(|e| io_err(path, e))?;
            }
        } else {
            legend_area
                .draw(&PathElement::new(vec![(10, y), (40, y)], style))
                .map_err(|e| io_err(path, e))?;
        }
        if s.markers {
            legend_area
                .draw(&Circle::new((25, y), 4, c.filled()))
                .map_err(|e| io_err(path, e))?;
        }
        for (i, l) in wrap(&s.name, chars).into_iter().enumerate() {
            legend_area
                .draw(&Text::new(l, (48, y - 7 + 16 * i as i32), font.clone()))
                .map_err(|e| io_err(path, e))?;
            if i > 0 {
                y += 16;
            }
        }
        y += 22;
    }
    root.present().map_err(|e| io_err(path, e))?;
    Ok(())
}

/// A linear plot of curves (no markers): the common case of flows and controls.
pub fn line_plot(
    path: &std::path::Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    draw(
        path,
        &Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: series.to_vec(),
            ..Figure::default()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::{decade_label, log_label, ticks, wrap};

    #[test]
    fn log_ticks_label_every_decade_in_range_and_two_at_least() {
        // 10^-2.3 .. 10^0.7: the decades 10⁻², 10⁻¹, 10⁰ are labelled, nothing outside
        let (b, _) = ticks(-2.3, 0.7, true);
        assert_eq!(b, vec![-2.0, -1.0, 0.0]);
        // 0.03 .. 0.25: no decade inside, so 5·10⁻² and 2·10⁻¹
        let (b, _) = ticks(0.03f64.log10(), 0.25f64.log10(), true);
        let labels: Vec<String> = b.iter().map(|&u| log_label(u)).collect();
        assert!(labels.contains(&"5·10⁻²".to_string()), "{labels:?}");
        assert!(labels.contains(&"2·10⁻¹".to_string()), "{labels:?}");
        assert!(b.len() >= 2);
    }

    #[test]
    fn a_narrow_log_axis_gets_linear_ticks() {
        // 0.111 .. 0.13 holds no decade and no m·10ᵏ of the mantissa lists: the linear ticks
        // 0.115, 0.12, 0.125, 0.13 of the values, labelled with their own mantissas
        let (b, _) = ticks(0.111f64.log10(), 0.13f64.log10(), true);
        let labels: Vec<String> = b.iter().map(|&u| log_label(u)).collect();
        assert!(b.len() >= 2, "{labels:?}");
        assert!(labels.contains(&"1.2·10⁻¹".to_string()), "{labels:?}");
        assert!(labels.contains(&"1.15·10⁻¹".to_string()), "{labels:?}");
        for &u in &b {
            assert!((0.111..=0.13 + 1e-12).contains(&10f64.powf(u)), "{u}");
        }
    }

    #[test]
    fn long_titles_wrap_at_spaces() {
        let l = wrap("aaa bbb ccc ddd", 7);
        assert_eq!(l, vec!["aaa bbb", "ccc ddd"]);
    }

    #[test]
    fn decade_labels_use_superscripts() {
        assert_eq!(decade_label(1e-3), "10⁻³");
        assert_eq!(decade_label(100.0), "10²");
        assert_eq!(decade_label(1.0), "10⁰");
    }
}
