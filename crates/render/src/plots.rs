//! The embedding with its neighbourhood graph and path, and the residual-variance curve, as
//! SVG and PNG (plotters; text in the shipped DejaVu Sans).

use crate::{text::DEJAVU, RenderError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use reseq_artifacts::{Embedding, Graph, Path as ReseqPath};
use std::sync::OnceLock;

const FONT: &str = "sans-serif";

/// One figure as PNG, and as SVG when it draws few enough elements for SVG to stay small.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// None when the figure draws more than [`SVG_MAX_ELEMENTS`] elements.
    pub svg: Option<String>,
    pub png: Vec<u8>,
    /// What the figure draws (points, lines and markers), the measure of its SVG's size.
    pub elements: usize,
}

/// Above this many drawn elements a figure is PNG only: each element is about 100-200 bytes
/// of SVG, and a 6000-frame embedding with its graph drew 23.5 MB for what the PNG shows in
/// a few hundred kB.
pub const SVG_MAX_ELEMENTS: usize = 20_000;

fn register_font() -> Result<(), RenderError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU).is_ok());
    if ok {
        Ok(())
    } else {
        Err(RenderError::Draw("the shipped DejaVu Sans is not a font plotters can read".into()))
    }
}

fn err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

fn png_of_rgb(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, RenderError> {
    let mut rgba = Vec::with_capacity(rgb.len() / 3 * 4);
    for px in rgb.chunks_exact(3) {
        rgba.extend([px[0], px[1], px[2], 255]);
    }
    let size = tiny_skia::IntSize::from_wh(w, h)
        .ok_or_else(|| RenderError::Setting(format!("cannot make a {w}x{h} picture")))?;
    let pm = tiny_skia::Pixmap::from_vec(rgba, size)
        .ok_or_else(|| RenderError::Setting(format!("cannot make a {w}x{h} picture")))?;
    pm.encode_png().map_err(|e| RenderError::Encode { what: "PNG", message: e.to_string() })
}

/// What the embedding figure draws, in embedding coordinates.
struct EmbeddingData {
    title: String,
    /// (x axis, y axis) coordinate indices of each panel; `None` is the motion frame number.
    panels: Vec<(usize, Option<usize>)>,
    /// Per embedding node, its coordinates and motion frame.
    points: Vec<Vec<f64>>,
    frames: Vec<usize>,
    edges: Vec<(usize, usize)>,
    /// The path as embedding nodes (frames outside the embedding are left out).
    path: Vec<usize>,
    /// The nodes the path lands on after a jump (its frame is not the previous one's + 1).
    jumps: Vec<usize>,
}

impl EmbeddingData {
    fn value(&self, node: usize, axis: Option<usize>) -> f64 {
        match axis {
            Some(a) => self.points[node].get(a).copied().unwrap_or(0.0),
            None => self.frames[node] as f64,
        }
    }
}

/// The embedding's first two coordinates (and 1-3, 2-3 when it has three or more), with the
/// graph's edges as thin lines, frames as small circles and the path drawn over them.
pub fn embedding_plot(
    graph: &Graph,
    embedding: &Embedding,
    path: &ReseqPath,
) -> Result<Figure, RenderError> {
    let n = embedding.nodes();
    if n == 0 {
        return Err(RenderError::Empty("the embedding has no nodes".into()));
    }
    // Frame -> embedding node, to carry graph nodes and path frames into the embedding.
    let top = embedding.frames.iter().chain(&graph.frames).chain(&path.frames).max();
    let mut node_of = vec![None; top.map_or(0, |t| t + 1)];
    for (a, &f) in embedding.frames.iter().enumerate() {
        node_of[f] = Some(a);
    }
    let mut edges = Vec::new();
    for a in 0..graph.nodes() {
        for (b, _) in graph.edges(a) {
            // Each undirected edge once.
            if b > a {
                let fa = graph.frames.get(a).and_then(|&f| node_of[f]);
                let fb = graph.frames.get(b).and_then(|&f| node_of[f]);
                if let (Some(x), Some(y)) = (fa, fb) {
                    edges.push((x, y));
                }
            }
        }
    }
    let panels = match embedding.dims {
        1 => vec![(0, None)],
        2 => vec![(0, Some(1))],
        _ => vec![(0, Some(1)), (0, Some(2)), (1, Some(2))],
    };
    let data = EmbeddingData {
        title: format!(
            "Embedding ({} frames, {} dims, k = {}) with the neighbourhood graph and the path",
            n, embedding.dims, graph.k
        ),
        panels,
        points: (0..n).map(|a| embedding.point(a).to_vec()).collect(),
        frames: embedding.frames.clone(),
        edges,
        path: path.frames.iter().filter_map(|&f| node_of.get(f).copied().flatten()).collect(),
        jumps: path
            .frames
            .windows(2)
            .filter(|w| Some(w[1]) != w[0].checked_add(1))
            .filter_map(|w| node_of.get(w[1]).copied().flatten())
            .collect(),
    };
    let size = if data.panels.len() == 1 { (1100, 900) } else { (1950, 720) };
    register_font()?;
    let elements = data.panels.len() * (data.points.len() + data.edges.len() + data.path.len() + 2);
    let svg = if elements <= SVG_MAX_ELEMENTS {
        let mut svg = String::new();
        draw_embedding(SVGBackend::with_string(&mut svg, size).into_drawing_area(), &data)?;
        Some(svg)
    } else {
        None
    };
    let mut rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    draw_embedding(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(), &data)?;
    Ok(Figure { svg, png: png_of_rgb(&rgb, size)?, elements })
}

/// A range holding `lo..hi` with a 6 % margin on each side. Its ends are kept within a
/// quarter of the largest f64, so that its span is finite: on a span that overflows
/// plotters' tick search loops forever (an embedding artifact's coordinates are any finite
/// numbers); points beyond the ends are clipped.
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    const END: f64 = f64::MAX / 4.0;
    let (lo, hi) = (lo.clamp(-END, END), hi.clamp(-END, END));
    let pad = ((hi - lo) * 0.06).max(1e-6);
    lo - pad..hi + pad
}

fn axis_name(a: Option<usize>) -> String {
    match a {
        Some(a) => format!("embedding coordinate {}", a + 1),
        None => "motion frame".into(),
    }
}

/// A tick label with as many decimals as the axis span needs, and never "-0".
fn tick(v: f64, span: f64) -> String {
    let step = (span / 7.0).abs().max(1e-12);
    let decimals = (-step.log10().floor()).clamp(0.0, 8.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        "0".into()
    } else {
        s
    }
}

/// The legend shared by all panels, in one row under them.
fn legend_strip<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    d: &EmbeddingData,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    let font = (FONT, 18).into_font();
    let y = 24i32;
    let mut x = 40i32;
    let gap = |label: &str, x: &mut i32| {
        *x += 44 + crate::text::width(label, 18.0) as i32 + 22;
    };
    let label_at =
        |label: &str, x: i32| Text::new(label.to_owned(), (x + 44, y - 10), font.clone());
    let edge = EDGE.mix(0.8).stroke_width(2);
    strip.draw(&PathElement::new(vec![(x, y), (x + 34, y)], edge)).map_err(err)?;
    strip.draw(&label_at("graph edge", x)).map_err(err)?;
    gap("graph edge", &mut x);
    strip.draw(&Circle::new((x + 17, y), 3, NODE.filled())).map_err(err)?;
    strip.draw(&label_at("frame", x)).map_err(err)?;
    gap("frame", &mut x);
    let path_label = format!("path ({} frames)", d.path.len());
    strip.draw(&PathElement::new(vec![(x, y), (x + 34, y)], PATH.stroke_width(4))).map_err(err)?;
    strip.draw(&label_at(&path_label, x)).map_err(err)?;
    gap(&path_label, &mut x);
    let jump_label = format!("jump landing ({})", d.jumps.len());
    strip.draw(&Cross::new((x + 17, y), 7, JUMP.stroke_width(3))).map_err(err)?;
    strip.draw(&label_at(&jump_label, x)).map_err(err)?;
    gap(&jump_label, &mut x);
    if let (Some(&s), Some(&e)) = (d.path.first(), d.path.last()) {
        let start = format!("start (frame {})", d.frames[s]);
        strip.draw(&Circle::new((x + 17, y), 8, START.filled())).map_err(err)?;
        strip.draw(&label_at(&start, x)).map_err(err)?;
        gap(&start, &mut x);
        let end = format!("end (frame {})", d.frames[e]);
        strip.draw(&TriangleMarker::new((x + 17, y), 10, END.filled())).map_err(err)?;
        strip.draw(&label_at(&end, x)).map_err(err)?;
    }
    Ok(())
}

const EDGE: RGBColor = RGBColor(110, 140, 200);
const NODE: RGBColor = RGBColor(60, 60, 90);
const PATH: RGBColor = RGBColor(230, 90, 0);
const START: RGBColor = RGBColor(0, 150, 60);
const END: RGBColor = RGBColor(200, 0, 40);
const JUMP: RGBColor = RGBColor(120, 0, 160);

fn draw_embedding<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    d: &EmbeddingData,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&d.title, (FONT, 28)).map_err(err)?;
    let (_, h) = root.dim_in_pixel();
    let (plots, strip) = root.split_vertically(h.saturating_sub(56));
    legend_strip(&strip, d)?;
    let areas = plots.split_evenly((1, d.panels.len()));
    for (area, &(ax, ay)) in areas.iter().zip(&d.panels) {
        let n = d.points.len();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for a in 0..n {
            let (x, y) = (d.value(a, Some(ax)), d.value(a, ay));
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let subtitle = match ay {
            Some(ay) => format!("coordinates {} and {}", ax + 1, ay + 1),
            None => "coordinate 1 against the frame number".into(),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(subtitle, (FONT, 22))
            .margin(18)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(padded(x0, x1), padded(y0, y1))
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(axis_name(Some(ax)))
            .y_desc(axis_name(ay))
            .axis_desc_style((FONT, 20))
            .label_style((FONT, 16))
            .x_labels(7)
            .y_labels(7)
            .x_label_formatter(&|v| tick(*v, x1 - x0))
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .draw()
            .map_err(err)?;
        let at = |a: usize| (d.value(a, Some(ax)), d.value(a, ay));
        let edge = EDGE.mix(0.45).stroke_width(1);
        chart
            .draw_series(d.edges.iter().map(|&(a, b)| PathElement::new(vec![at(a), at(b)], edge)))
            .map_err(err)?;
        let node = NODE.mix(0.8).filled();
        chart.draw_series((0..n).map(|a| Circle::new(at(a), 2, node))).map_err(err)?;
        // Start and end markers go under the path, lightly filled, and their outlines over
        // it: in a library the path starts and ends inside dense clusters of frames, and
        // solid markers on top hid its first and last steps.
        let ends = d.path.first().zip(d.path.last());
        if let Some((&s, &e)) = ends {
            let (start, end) = (START.mix(0.35).filled(), END.mix(0.35).filled());
            chart.draw_series(std::iter::once(Circle::new(at(s), 9, start))).map_err(err)?;
            chart.draw_series(std::iter::once(TriangleMarker::new(at(e), 12, end))).map_err(err)?;
        }
        let path = PATH.stroke_width(4);
        chart
            .draw_series(std::iter::once(PathElement::new(
                d.path.iter().map(|&a| at(a)).collect::<Vec<_>>(),
                path,
            )))
            .map_err(err)?;
        let jump = JUMP.stroke_width(3);
        chart.draw_series(d.jumps.iter().map(|&a| Cross::new(at(a), 7, jump))).map_err(err)?;
        if let Some((&s, &e)) = ends {
            let (start, end) = (START.stroke_width(3), END.stroke_width(3));
            chart.draw_series(std::iter::once(Circle::new(at(s), 9, start))).map_err(err)?;
            chart.draw_series(std::iter::once(TriangleMarker::new(at(e), 12, end))).map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Residual variance R(d) against d, the elbow marked.
pub fn residual_variance_plot(embedding: &Embedding) -> Result<Figure, RenderError> {
    if embedding.residual_variance.is_empty() {
        return Err(RenderError::Empty("the embedding has no residual-variance curve".into()));
    }
    let size = (1000, 700);
    register_font()?;
    let mut svg = String::new();
    draw_rv(SVGBackend::with_string(&mut svg, size).into_drawing_area(), embedding)?;
    let mut rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    draw_rv(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(), embedding)?;
    // A curve of at most a few dozen points: always small enough for SVG.
    let elements = embedding.residual_variance.len() + 2;
    Ok(Figure { svg: Some(svg), png: png_of_rgb(&rgb, size)?, elements })
}

fn draw_rv<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    e: &Embedding,
) -> Result<(), RenderError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let rv = &e.residual_variance;
    let len = rv.len();
    let curve: Vec<(f64, f64)> = rv.iter().enumerate().map(|(i, &r)| ((i + 1) as f64, r)).collect();
    let top = rv.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max).max(1e-6);
    // A range with an infinite end makes plotters' tick search loop forever (an artifact's
    // residual variances are any finite numbers): the 10% headroom stops at the largest f64.
    let y_top = (top * 1.1).min(f64::MAX);
    let mut chart = ChartBuilder::on(&root)
        .caption("Residual variance of the embedding", (FONT, 28))
        .margin(24)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(0.5..len as f64 + 0.5, 0.0..y_top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .x_desc("embedding dimension d")
        .y_desc("residual variance R(d)")
        .axis_desc_style((FONT, 22))
        .label_style((FONT, 18))
        .x_labels(len + 1)
        .x_label_formatter(&|x| {
            if (x - x.round()).abs() < 1e-9 && *x >= 1.0 {
                format!("{x:.0}")
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|y| format!("{y:.2}"))
        .draw()
        .map_err(err)?;
    let blue = RGBColor(30, 70, 200);
    chart
        .draw_series(LineSeries::new(curve.clone(), blue.stroke_width(3)))
        .map_err(err)?
        .label("R(d)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], blue.stroke_width(3)));
    chart.draw_series(curve.iter().map(|&p| Circle::new(p, 5, blue.filled()))).map_err(err)?;
    if let Some(&(x, y)) = curve.get(e.elbow.wrapping_sub(1)) {
        let red = RGBColor(210, 20, 20);
        chart
            .draw_series(std::iter::once(Circle::new((x, y), 12, red.stroke_width(3))))
            .map_err(err)?
            .label(format!("elbow: d = {}", e.elbow))
            .legend(move |(lx, ly)| Circle::new((lx + 15, ly), 8, red.stroke_width(3)));
        let label = format!("elbow: d = {}, R(d) = {y:.3}", e.elbow);
        let style = TextStyle::from((FONT, 20).into_font()).color(&red);
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((x, y)) + Text::new(label, (18, -44), style),
            ))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font((FONT, 18))
        .legend_area_size(40)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use reseq_artifacts::Method;

    /// A chain graph over `n` frames (each frame joined to the next) embedded on a circle.
    fn chain(n: usize) -> (Graph, Embedding) {
        let mut row_offsets = vec![0];
        let mut neighbours = Vec::new();
        for a in 0..n {
            if a > 0 {
                neighbours.push(a as u32 - 1);
            }
            if a + 1 < n {
                neighbours.push(a as u32 + 1);
            }
            row_offsets.push(neighbours.len());
        }
        let weights = vec![1.0; neighbours.len()];
        let graph = Graph {
            frames: (0..n).collect(),
            row_offsets,
            neighbours,
            weights,
            method: Method::Isomap,
            variant: None,
            k: 2,
            min_k: 1,
            components: 1,
            total_frames: n,
            tvwin: 1,
            frame_time: 1.0 / 30.0,
            clip_starts: vec![0],
        };
        let angle = |a: usize| a as f64 / n as f64 * std::f64::consts::TAU;
        let embedding = Embedding {
            frames: (0..n).collect(),
            dims: 2,
            coords: (0..n).flat_map(|a| [angle(a).cos(), angle(a).sin()]).collect(),
            eigenvalues: vec![2.0, 1.0],
            residual_variance: vec![0.5, 0.1],
            elbow: 2,
        };
        (graph, embedding)
    }

    fn path(frames: Vec<usize>, total: usize) -> ReseqPath {
        ReseqPath {
            waypoints: vec![frames[0], frames[frames.len() - 1]],
            jumps: 0,
            cost: 0.0,
            total_frames: total,
            notes: Vec::new(),
            frames,
        }
    }

    #[test]
    fn jumps_are_marked_and_small_figures_have_an_svg() {
        let (g, e) = chain(40);
        let f = embedding_plot(&g, &e, &path((0..10).chain(20..30).collect(), 40)).unwrap();
        let svg = f.svg.unwrap();
        assert!(svg.contains("jump landing (1)"), "one jump, 9 -> 20, in the legend");
        assert!(png_size_ok(&f.png));
        // Without a jump the legend says 0.
        let f = embedding_plot(&g, &e, &path((0..10).collect(), 40)).unwrap();
        assert!(f.svg.unwrap().contains("jump landing (0)"));
    }

    #[test]
    fn large_figures_are_png_only() {
        // 12000 points and 11999 edges in one 2-D panel: over the SVG limit.
        let (g, e) = chain(12_000);
        let f = embedding_plot(&g, &e, &path((0..100).collect(), 12_000)).unwrap();
        assert!(f.elements > SVG_MAX_ELEMENTS, "{}", f.elements);
        assert_eq!(f.svg, None);
        assert!(png_size_ok(&f.png));
        let (g, e) = chain(3000);
        let f = embedding_plot(&g, &e, &path((0..100).collect(), 3000)).unwrap();
        assert!(f.elements <= SVG_MAX_ELEMENTS && f.svg.is_some(), "{}", f.elements);
    }

    /// What cannot be plotted says so (issue 13: every message read by a test).
    #[test]
    fn an_empty_embedding_is_nothing_to_draw() {
        let (g, mut e) = chain(4);
        e.residual_variance.clear();
        assert_eq!(
            residual_variance_plot(&e).unwrap_err().to_string(),
            "nothing to draw: the embedding has no residual-variance curve"
        );
        let none = Embedding { frames: vec![], coords: vec![], ..e };
        assert_eq!(
            embedding_plot(&g, &none, &path(vec![0], 4)).unwrap_err().to_string(),
            "nothing to draw: the embedding has no nodes"
        );
    }

    /// Extreme but finite values still draw: coordinates at the ends of f64 (whose padded
    /// span once overflowed, and plotters looped forever on it), and residual variances up
    /// to the largest f64 (whose 10% headroom once made an infinite axis).
    #[test]
    fn extreme_values_still_draw() {
        let (g, mut e) = chain(6);
        for (i, c) in e.coords.iter_mut().enumerate() {
            *c = if i % 2 == 0 { f64::MAX } else { -f64::MAX };
        }
        for spread in [false, true] {
            if spread {
                e.coords[3] = 1e-300; // the second coordinate then spans about f64::MAX
            }
            let f = embedding_plot(&g, &e, &path(vec![0, 1, 4], 6)).unwrap();
            assert!(png_size_ok(&f.png));
        }
        for rv in [f64::MAX, 1.7e308, 1e-300] {
            e.residual_variance = vec![rv, 1e-300];
            let f = residual_variance_plot(&e).unwrap();
            assert!(png_size_ok(&f.png), "{rv}");
        }
    }

    fn png_size_ok(png: &[u8]) -> bool {
        crate::png_size(png).is_ok_and(|(w, h)| w >= 1000 && h >= 700)
    }
}
