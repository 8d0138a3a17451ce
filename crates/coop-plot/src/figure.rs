//! What a figure holds: a title and a column of panels of lines, each with its look; and the
//! preparation of a panel for one time range (decimation, log or clipped y axis). The layout is in
//! `layout.rs`, the drawing in `draw.rs`.

use std::sync::OnceLock;

use plotters::prelude::*;

use crate::PlotError;

/// Font family name under which the embedded font is registered.
pub(crate) const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers the embedded font with plotters (once per process).
pub(crate) fn register_font() -> Result<(), PlotError> {
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Colours for runs / components on screen: distinguishable, print-friendly (Tableau 10).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Colours for the paper style, ordered by lightness (Rec. 601 luma ≈ 40, 97, 140, 183 of 255) so
/// that they stay apart in greyscale print; with [`PAPER_STROKES`] and [`PAPER_MARKERS`].
pub(crate) const PAPER_PALETTE: [RGBColor; 4] = [
    RGBColor(0, 45, 120),
    RGBColor(210, 50, 40),
    RGBColor(60, 180, 140),
    RGBColor(240, 180, 40),
];
/// Line styles of the paper style, by run (or component) index.
pub(crate) const PAPER_STROKES: [Stroke; 4] =
    [Stroke::Solid, Stroke::Dashed, Stroke::Dotted, Stroke::Solid];
/// Markers of the paper style, by run (or component) index.
pub(crate) const PAPER_MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Cross,
];

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stroke {
    /// Solid.
    Solid,
    /// Dashed (references, true values).
    Dashed,
    /// Dotted (short dashes).
    Dotted,
}

/// A marker repeated along a line (paper style: tells lines apart in greyscale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Marker {
    Circle,
    Square,
    Triangle,
    Cross,
}

/// How one line looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Look {
    pub(crate) color: RGBColor,
    pub(crate) stroke: Stroke,
    /// Line width in pixels.
    pub(crate) width: u32,
    pub(crate) marker: Option<Marker>,
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub(crate) struct Line {
    pub(crate) name: String,
    pub(crate) look: Look,
    /// Finite points; for time panels in time order and not decimated (each panel view decimates
    /// its own time range, so that a zoom keeps the detail).
    pub(crate) points: Vec<(f64, f64)>,
}

/// One panel: axes labels and lines.
#[derive(Debug, Clone)]
pub(crate) struct Panel {
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) lines: Vec<Line>,
    /// Same scale on both axes (paths in the plane); other panels are time series.
    pub(crate) equal_aspect: bool,
    /// Clip the y axis to the bulk of the samples when a few extreme ones (start-up peaks) would
    /// flatten everything else; the panel then says so and gives the peak.
    pub(crate) robust: bool,
    /// An error panel: in the paper style, when its values span decades ([`log_decades`]), it
    /// shows |v| on a log axis under this y label.
    pub(crate) magnitude_label: Option<String>,
}

/// A figure: a title above a column of panels.
#[derive(Debug, Clone)]
pub(crate) struct Figure {
    pub(crate) title: String,
    pub(crate) panels: Vec<Panel>,
    /// Width in pixels (screen style).
    pub(crate) width: u32,
    /// Height of one panel in pixels (screen style).
    pub(crate) panel_height: u32,
}

/// One panel over one time range, ready to draw: decimated (and, on a log axis, log10 |v|)
/// points per line, the axis ranges, and the peak beyond a clipped y axis.
#[derive(Debug, Clone)]
pub(crate) struct View {
    pub(crate) x: (f64, f64),
    pub(crate) y: (f64, f64),
    /// The y values are log10 |v|.
    pub(crate) log: bool,
    /// The y axis is clipped to the bulk of the samples: (t, v) of the largest |v|.
    pub(crate) peak: Option<(f64, f64)>,
    pub(crate) lines: Vec<Vec<(f64, f64)>>,
}

/// The figure's values span more than 100× (two decades) when the largest |v| over all lines is
/// more than 100 times the median |v| of the quietest line (the median, not the minimum: a signal
/// crossing zero has arbitrarily small samples without spanning decades). Returns the log axis'
/// decades then: from the 1 % quantile of the nonzero |v| (at most 10 decades below the peak) to
/// the peak, rounded out to whole decades.
pub(crate) fn log_decades(lines: &[&[(f64, f64)]]) -> Option<(i32, i32)> {
    let mut all: Vec<f64> = Vec::new();
    let mut quietest = f64::INFINITY;
    for pts in lines {
        let mut a: Vec<f64> = pts
            .iter()
            .map(|p| p.1.abs())
            .filter(|v| *v > 0.0 && v.is_finite())
            .collect();
        if a.is_empty() {
            continue;
        }
        a.sort_by(f64::total_cmp);
        quietest = quietest.min(a[a.len() / 2]);
        all.extend(a);
    }
    if all.len() < 10 {
        return None;
    }
    all.sort_by(f64::total_cmp);
    let peak = all[all.len() - 1];
    if peak <= 100.0 * quietest {
        return None;
    }
    let top = peak.log10().ceil() as i32;
    let low = all[(all.len() - 1) / 100].log10().floor() as i32;
    Some((low.max(top - 10), top))
}

/// The time range of the time panels' points (`None` when there are none).
pub(crate) fn time_range(panels: &[Panel]) -> Option<(f64, f64)> {
    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
    for l in panels
        .iter()
        .filter(|p| !p.equal_aspect)
        .flat_map(|p| &p.lines)
    {
        if let (Some(a), Some(b)) = (l.points.first(), l.points.last()) {
            r = (r.0.min(a.0), r.1.max(b.0));
        }
    }
    r.0.is_finite().then_some(r)
}

/// `panel` over the time range `x` (`None`: the points' own range), decimated to `buckets`
/// min/max pairs per line; `log` (decades) plots log10 |v| clamped to the lower decade (a `zoom`
/// narrows the decades to its own samples', and is never clipped: it is where the start-up peaks
/// are shown).
pub(crate) fn prepare(
    panel: &Panel,
    x: Option<(f64, f64)>,
    log: Option<(i32, i32)>,
    buckets: usize,
    zoom: bool,
) -> View {
    let lines: Vec<Vec<(f64, f64)>> = panel
        .lines
        .iter()
        .map(|l| {
            if panel.equal_aspect {
                return l.points.clone();
            }
            let inside: Vec<(f64, f64)> = match x {
                Some((a, b)) => {
                    let lo = l.points.partition_point(|p| p.0 < a);
                    let hi = l.points.partition_point(|p| p.0 <= b);
                    l.points[lo..hi.max(lo)].to_vec()
                }
                None => l.points.clone(),
            };
            let (t, v): (Vec<f64>, Vec<f64>) = inside.into_iter().unzip();
            let pts = decimate(&t, &v, buckets);
            match log {
                Some((low, _)) => {
                    let floor = 10f64.powi(low);
                    pts.iter()
                        .map(|p| (p.0, p.1.abs().max(floor).log10()))
                        .collect()
                }
                None => pts,
            }
        })
        .collect();
    let ((x0, x1), (y0, y1)) = bounds(&lines);
    let (x0, mut x1) = match x {
        Some(r) if !panel.equal_aspect => r,
        _ if x0.is_finite() => (x0, x1),
        _ => (0.0, 1.0),
    };
    if x1 - x0 <= 0.0 {
        x1 = x0 + 1.0;
    }
    let mut view = View {
        x: (x0, x1),
        y: padded(y0, y1),
        log: log.is_some(),
        peak: None,
        lines,
    };
    if let Some((low, top)) = log {
        view.y = if zoom {
            // The decades of the zoom's own samples (at least one), within the full view's.
            let ((_, _), (lo, hi)) = bounds(&view.lines);
            let hi = if hi.is_finite() {
                hi.ceil().min(top as f64)
            } else {
                top as f64
            };
            let lo = if lo.is_finite() {
                lo.floor().max(low as f64)
            } else {
                low as f64
            };
            (lo.min(hi - 1.0), hi)
        } else {
            (low as f64, top as f64)
        };
    } else if panel.robust && !zoom {
        if let Some((r, peak)) = robust_range(&view.lines, view.y) {
            view.y = r;
            view.peak = Some(peak);
            // Points beyond a clipped axis are drawn on its edge (the backends do not clip).
            for l in &mut view.lines {
                l.iter_mut().for_each(|p| p.1 = p.1.clamp(r.0, r.1));
            }
        }
    }
    view
}

/// Widens the tighter axis of an equal-aspect view so that a metre is as long on both axes in a
/// data area of `w` × `h` pixels.
pub(crate) fn equal_aspect(view: &mut View, w: f64, h: f64) {
    let (x0, x1) = padded(view.x.0, view.x.1);
    let (y0, y1) = view.y;
    let (w, h) = (w.max(1.0), h.max(1.0));
    let mx = (x1 - x0) / w;
    let my = (y1 - y0) / h;
    if mx > my {
        let (c, half) = (0.5 * (y0 + y1), 0.5 * mx * h);
        view.x = (x0, x1);
        view.y = (c - half, c + half);
    } else {
        let (c, half) = (0.5 * (x0 + x1), 0.5 * my * w);
        view.x = (c - half, c + half);
        view.y = (y0, y1);
    }
}

/// The y range that holds the bulk of the values (0.5–99.5 % quantiles, widened by half their span
/// each way), and the peak (t, v), when the full range is more than 3× wider; else `None`.
fn robust_range(lines: &[Vec<(f64, f64)>], full: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let mut vals: Vec<f64> = lines.iter().flat_map(|l| l.iter().map(|p| p.1)).collect();
    if vals.len() < 50 {
        return None;
    }
    vals.sort_by(f64::total_cmp);
    let q = |f: f64| vals[((vals.len() - 1) as f64 * f).round() as usize];
    let (lo, hi) = (q(0.005), q(0.995));
    let span = (hi - lo).max(1e-12 * lo.abs().max(hi.abs())).max(1e-300);
    let (a, b) = (lo - 0.5 * span, hi + 0.5 * span);
    if full.1 - full.0 <= 3.0 * (b - a) {
        return None;
    }
    let mut peak = (0.0f64, 0.0f64);
    for &(t, v) in lines.iter().flatten() {
        if v.abs() > peak.1.abs() {
            peak = (t, v);
        }
    }
    Some(((a, b), peak))
}

/// Keeps at most about `2 * buckets` points: per bucket of consecutive samples, the minimum and the
/// maximum in time order, so that spikes and chattering envelopes survive. Non-finite values are
/// dropped.
pub(crate) fn decimate(t: &[f64], v: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(v)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() <= 2 * buckets || buckets == 0 {
        return pts;
    }
    let per = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in pts.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

/// True when more than 5 % of the interior points reverse the direction of the line by steps of
/// more than 0.2 % of the panel's y span `span` (chattering, noise, min/max decimation of an
/// oscillating signal; not the rounding noise of a flat line).
pub(crate) fn zigzag(pts: &[(f64, f64)], span: f64) -> bool {
    if pts.len() < 50 {
        return false;
    }
    let step = 2e-3 * span;
    let reversals = pts
        .windows(3)
        .filter(|w| {
            let (a, b) = (w[1].1 - w[0].1, w[2].1 - w[1].1);
            a * b < 0.0 && a.abs() > step && b.abs() > step
        })
        .count();
    reversals * 20 > pts.len()
}

/// Range of the values with a 5 % margin; a constant series gets a unit-free ±(|v|·0.1 + 1e-9) band.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * (lo.abs().max(hi.abs())).max(1e-300) {
        let pad = lo.abs() * 0.1 + 1e-9;
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn bounds(lines: &[Vec<(f64, f64)>]) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for l in lines {
        for &(a, b) in l {
            x = (x.0.min(a), x.1.max(a));
            y = (y.0.min(b), y.1.max(b));
        }
    }
    (x, y)
}

/// Tick labels: plain for ordinary magnitudes, scientific for very small or large ones.
pub(crate) fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_extremes_and_bounds_size() {
        let t: Vec<f64> = (0..10_000).map(|k| k as f64 * 1e-3).collect();
        let mut v: Vec<f64> = t.iter().map(|x| x.sin()).collect();
        v[5_000] = 100.0;
        v[7_000] = f64::NAN;
        let d = decimate(&t, &v, 500);
        assert!(d.len() <= 1_002, "{}", d.len());
        assert!(d.iter().any(|p| p.1 == 100.0), "spike kept");
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "time order");
        assert!(d.iter().all(|p| p.1.is_finite()));
        let short = decimate(&t[..10], &v[..10], 500);
        assert_eq!(short.len(), 10);
    }

    #[test]
    fn zigzag_tells_chatter_from_smooth() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-2).collect();
        let smooth: Vec<(f64, f64)> = t.iter().map(|x| (*x, x.sin())).collect();
        let chatter: Vec<(f64, f64)> = t
            .iter()
            .enumerate()
            .map(|(k, x)| (*x, x.sin() + if k % 2 == 0 { 1e-2 } else { -1e-2 }))
            .collect();
        assert!(!zigzag(&smooth, 2.0));
        assert!(zigzag(&chatter, 2.0));
        // The same 1e-2 flicker on a panel 100 times taller is rounding noise, not chatter.
        assert!(!zigzag(&chatter, 200.0));
    }

    #[test]
    fn ticks_are_readable() {
        assert_eq!(fmt_tick(0.0), "0");
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(-2.0), "-2");
        assert_eq!(fmt_tick(2.5e-5), "2.5e-5");
    }

    #[test]
    fn padded_handles_constant_and_nonfinite() {
        assert_eq!(padded(f64::INFINITY, f64::NEG_INFINITY), (-1.0, 1.0));
        let (a, b) = padded(0.0, 0.0);
        assert!(a < 0.0 && b > 0.0);
        let (a, b) = padded(1.0, 2.0);
        assert!((a - 0.95).abs() < 1e-12 && (b - 2.05).abs() < 1e-12);
    }

    /// `n` samples of `f` over [0, t1].
    fn samples(n: usize, t1: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let t = t1 * k as f64 / (n - 1) as f64;
                (t, f(t))
            })
            .collect()
    }

    #[test]
    fn log_scale_when_the_error_spans_decades() {
        // 0.02·e^−t over 10 s: peak 2e-2, median 2e-2·e^−5 = 1.3e-4 (148×): log, decades of the
        // 1 % quantile (≈ 1.1e-6) to the peak.
        let decay = samples(1001, 10.0, |t| -0.02 * (-t).exp());
        assert_eq!(log_decades(&[&decay]), Some((-6, -1)));
        // Over 3 s the median is only 4.5× below the peak: linear.
        let short = samples(301, 3.0, |t| 0.02 * (-t).exp());
        assert_eq!(log_decades(&[&short]), None);
        // A sine crosses zero (arbitrarily small samples) without spanning decades: linear.
        let sine = samples(1001, 60.0, |t| 0.01 * t.sin());
        assert!(
            sine.iter().any(|p| p.1.abs() < 1e-5),
            "it does come close to 0"
        );
        assert_eq!(log_decades(&[&sine]), None);
        // Two runs on one panel, 1e-2 and 1e-7: the quietest run's median decides.
        let loud = samples(1001, 60.0, |t| 0.01 * (1.0 + 0.5 * t.sin()));
        let quiet = samples(1001, 60.0, |t| 1e-7 * (1.0 + 0.5 * t.cos()));
        assert_eq!(log_decades(&[&loud, &quiet]), Some((-8, -1)));
        assert_eq!(log_decades(&[&loud]), None);
        // All zero: nothing to put on a log axis.
        let zero = samples(100, 1.0, |_| 0.0);
        assert_eq!(log_decades(&[&zero]), None);
        // At most 10 decades below the peak.
        let deep = samples(1001, 10.0, |t| 10f64.powf(-3.0 * t));
        assert_eq!(log_decades(&[&deep]), Some((-10, 0)));
    }
}
