//! Where everything of a figure goes, in pixels: the title, the legend strip (paper style), and per
//! row of panels the panel's area and its data area (inside the axes), with a zoom panel beside it
//! when there is one. Computed before drawing, so that tests can check it.

use plotters::style::{FontDesc, IntoFont};

use crate::figure::{Figure, Look, FONT};
use crate::Style;

/// Pixels per typographic point at the paper style's 300 dpi.
pub(crate) const PAPER_DPI: f64 = 300.0;
/// The paper style's width: a journal's single column, 3.5 in at [`PAPER_DPI`].
pub(crate) const PAPER_WIDTH: u32 = 1050;

/// Points to pixels at [`PAPER_DPI`].
fn pt(points: f64) -> i32 {
    (points * PAPER_DPI / 72.0).round() as i32
}

/// The sizes of a style, in pixels.
#[derive(Debug, Clone)]
pub(crate) struct Geometry {
    pub(crate) style: Style,
    /// Title band height (0: no title).
    pub(crate) title_h: i32,
    pub(crate) title_font: i32,
    pub(crate) tick_font: i32,
    pub(crate) desc_font: i32,
    pub(crate) legend_font: i32,
    pub(crate) note_font: i32,
    pub(crate) margin: i32,
    pub(crate) margin_right: i32,
    /// Width left of the data area for tick labels and the axis description.
    pub(crate) y_area: i32,
    /// Width left of a zoom panel's data area (its own tick labels, no description).
    pub(crate) zoom_y_area: i32,
    /// Height below the data area for tick labels and the axis description.
    pub(crate) x_area: i32,
    /// The same on rows whose time axis is not labelled (paper style: only the bottom row is).
    pub(crate) x_area_inner: i32,
    /// Space below a row's axis labels.
    pub(crate) row_gap: i32,
    /// Height of the line above a data area holding its note (0: the note goes inside).
    pub(crate) note_row: i32,
    /// Share of the row's data width that the full time range gets when there is a zoom.
    pub(crate) full_share: f64,
    pub(crate) x_labels: usize,
    pub(crate) y_labels: usize,
    pub(crate) zoom_x_labels: usize,
    /// Legends: one strip above the panels (true) or one box in each panel.
    pub(crate) legend_strip: bool,
    /// Length of a legend's line sample.
    pub(crate) legend_sample: i32,
    /// Marker half-size and markers per line across a panel (paper style).
    pub(crate) marker_size: i32,
    pub(crate) markers: usize,
    /// Min/max buckets per line and view.
    pub(crate) buckets: usize,
}

impl Geometry {
    /// The sizes of `style`.
    pub(crate) fn of(style: Style) -> Geometry {
        match style {
            Style::Screen => Geometry {
                style,
                title_h: 48,
                title_font: 24,
                tick_font: 17,
                desc_font: 19,
                legend_font: 16,
                note_font: 15,
                margin: 12,
                margin_right: 24,
                y_area: 100,
                zoom_y_area: 90,
                x_area: 52,
                x_area_inner: 52,
                row_gap: 12,
                note_row: 0,
                full_share: 0.65,
                x_labels: 10,
                y_labels: 7,
                zoom_x_labels: 5,
                legend_strip: false,
                legend_sample: 24,
                marker_size: 0,
                markers: 0,
                buckets: 1500,
            },
            Style::Paper => Geometry {
                style,
                title_h: 0,
                title_font: 0,
                tick_font: pt(8.0),
                desc_font: pt(9.0),
                legend_font: pt(8.0),
                note_font: pt(7.0),
                margin: pt(3.0),
                margin_right: pt(8.0),
                y_area: pt(39.0),
                zoom_y_area: pt(33.0),
                x_area: pt(24.0),
                x_area_inner: pt(6.0),
                row_gap: 0,
                note_row: pt(10.0),
                full_share: 0.62,
                x_labels: 6,
                y_labels: 5,
                zoom_x_labels: 3,
                legend_strip: true,
                legend_sample: pt(22.0),
                marker_size: pt(2.0),
                markers: 5,
                buckets: 600,
            },
        }
    }

    /// Figure width for `fig`.
    pub(crate) fn width(&self, fig: &Figure) -> i32 {
        match self.style {
            Style::Screen => fig.width as i32,
            Style::Paper => PAPER_WIDTH as i32,
        }
    }

    /// Height of a row's data area.
    fn data_height(&self, fig: &Figure, data_w: i32, last: bool) -> i32 {
        let equal = fig.panels.iter().any(|p| p.equal_aspect);
        match self.style {
            Style::Screen => {
                let x_area = if last { self.x_area } else { self.x_area_inner };
                fig.panel_height as i32 - 2 * self.margin - x_area
            }
            // A path in the plane: a square data area; time panels 1.1 in.
            Style::Paper if equal => data_w,
            Style::Paper => pt(79.0),
        }
    }
}

/// A rectangle in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Rect {
    pub(crate) x: i32,
    pub(crate) y: i32,
    pub(crate) w: i32,
    pub(crate) h: i32,
}

impl Rect {
    /// True when the two share any pixel.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }

    /// True when `o` lies inside.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn contains(&self, o: &Rect) -> bool {
        o.x >= self.x
            && o.y >= self.y
            && o.x + o.w <= self.x + self.w
            && o.y + o.h <= self.y + self.h
    }
}

/// One panel's place: the area given to the chart and the data area inside its axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Cell {
    pub(crate) area: Rect,
    pub(crate) data: Rect,
}

/// One row: the panel over the full time range and, beside it, its zoom.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Row {
    pub(crate) full: Cell,
    pub(crate) zoom: Option<Cell>,
    /// The time axis is labelled (ticks and description).
    pub(crate) x_labelled: bool,
}

/// One legend entry, placed.
#[derive(Debug, Clone)]
pub(crate) struct Entry {
    pub(crate) name: String,
    pub(crate) look: Look,
    /// The entry's box (line sample, then the name).
    pub(crate) rect: Rect,
}

/// Where everything goes.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub(crate) width: i32,
    pub(crate) height: i32,
    pub(crate) title: Option<Rect>,
    /// The legend strip (paper style, when any line is named) and its entries.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) legend: Option<Rect>,
    pub(crate) entries: Vec<Entry>,
    pub(crate) rows: Vec<Row>,
}

/// Width of `text` in the embedded font at `size` px (an estimate of 0.6 em per character if the
/// font cannot measure it).
pub(crate) fn text_width(text: &str, size: i32) -> i32 {
    let font: FontDesc = (FONT, size as f64).into_font();
    font.box_size(text)
        .map(|(w, _)| w as i32)
        .unwrap_or((0.6 * size as f64 * text.chars().count() as f64) as i32)
}

/// The named lines of a figure, each (name, look) once, in order of appearance.
pub(crate) fn legend_entries(fig: &Figure) -> Vec<(String, Look)> {
    let mut out: Vec<(String, Look)> = Vec::new();
    for l in fig.panels.iter().flat_map(|p| &p.lines) {
        if !l.name.is_empty() && !out.iter().any(|(n, k)| *n == l.name && *k == l.look) {
            out.push((l.name.clone(), l.look));
        }
    }
    out
}

/// Places the legend entries in a grid of equal columns across `width`, from `top`.
fn legend_grid(
    g: &Geometry,
    entries: &[(String, Look)],
    width: i32,
    top: i32,
) -> (Rect, Vec<Entry>) {
    let row_h = (g.legend_font as f64 * 1.45).round() as i32;
    let gap = g.legend_font / 2;
    let cell_w = entries
        .iter()
        .map(|(n, _)| g.legend_sample + gap + text_width(n, g.legend_font))
        .max()
        .unwrap_or(0)
        + 2 * gap;
    let avail = width - 2 * g.margin;
    let cols = ((avail / cell_w.max(1)) as usize).clamp(1, entries.len().max(1));
    let rows = entries.len().div_ceil(cols) as i32;
    let x0 = (width - cols as i32 * cell_w) / 2;
    let strip = Rect {
        x: x0.max(0),
        y: top,
        w: (cols as i32 * cell_w).min(width),
        h: rows * row_h + 2 * gap,
    };
    let placed = entries
        .iter()
        .enumerate()
        .map(|(i, (name, look))| Entry {
            name: name.clone(),
            look: *look,
            rect: Rect {
                x: strip.x + (i % cols) as i32 * cell_w + gap,
                y: strip.y + gap + (i / cols) as i32 * row_h,
                w: cell_w - 2 * gap,
                h: row_h,
            },
        })
        .collect();
    (strip, placed)
}

/// The layout of `fig` in geometry `g`; `zoom`: a zoom panel beside each time panel; `notes[k]`:
/// row k has a clipping note (placed above its data area when the geometry has a note row).
pub(crate) fn layout(fig: &Figure, g: &Geometry, zoom: bool, notes: &[bool]) -> Layout {
    let width = g.width(fig);
    let mut y = 0;
    let title = (g.title_h > 0).then(|| {
        y = g.title_h;
        Rect {
            x: 0,
            y: 0,
            w: width,
            h: g.title_h,
        }
    });
    let entries = legend_entries(fig);
    let (legend, placed) = if g.legend_strip && !entries.is_empty() {
        let (r, e) = legend_grid(g, &entries, width, y + g.margin);
        y = r.y + r.h;
        (Some(r), e)
    } else {
        (None, Vec::new())
    };
    let n = fig.panels.len();
    let mut rows = Vec::with_capacity(n);
    for (k, p) in fig.panels.iter().enumerate() {
        let last = k + 1 == n;
        let x_labelled = last || g.style == Style::Screen;
        let x_area = if x_labelled { g.x_area } else { g.x_area_inner };
        let top = g.margin
            + if notes.get(k).copied().unwrap_or(false) {
                g.note_row
            } else {
                0
            };
        let with_zoom = zoom && !p.equal_aspect;
        let data_total = width - g.margin - g.y_area - g.margin_right;
        let (full_w, zoom_w) = if with_zoom {
            let avail = data_total - g.zoom_y_area;
            let f = (avail as f64 * g.full_share).round() as i32;
            (f, avail - f)
        } else {
            (data_total, 0)
        };
        let data_h = g.data_height(fig, full_w, last);
        let row_h = top + data_h + x_area + g.row_gap;
        let cell = |x: i32, left: i32, w: i32, right: i32| Cell {
            area: Rect {
                x,
                y,
                w: left + w + right,
                h: row_h,
            },
            data: Rect {
                x: x + left,
                y: y + top,
                w,
                h: data_h,
            },
        };
        let full = cell(
            g.margin,
            g.y_area,
            full_w,
            if with_zoom { 0 } else { g.margin_right },
        );
        let zoom = with_zoom.then(|| {
            cell(
                full.area.x + full.area.w,
                g.zoom_y_area,
                zoom_w,
                g.margin_right,
            )
        });
        rows.push(Row {
            full,
            zoom,
            x_labelled,
        });
        y += row_h;
    }
    Layout {
        width,
        height: y + if g.style == Style::Paper { g.margin } else { 0 },
        title,
        legend,
        entries: placed,
        rows,
    }
}
