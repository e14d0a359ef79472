//! Figures 2 and 3 with plotters, text in the DejaVu Sans shipped in paper/fonts/.

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use reseq_artifacts::{Embedding, Graph};
use std::path::Path;
use std::sync::OnceLock;

const FONT: &str = "sans-serif";
static DEJAVU: &[u8] = include_bytes!("../../../paper/fonts/DejaVuSans.ttf");
const SIZE: (u32, u32) = (1200, 900);

/// Registers the shipped font once, so the PNG text never depends on the machine's fonts.
fn register_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU).is_ok());
    if ok {
        Ok(())
    } else {
        Err(anyhow!("paper/fonts/DejaVuSans.ttf is not a font plotters can read"))
    }
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// What Figure 2 shows.
pub struct Fig2<'a> {
    pub title: String,
    pub graph: &'a Graph,
    pub embedding: &'a Embedding,
}

/// What Figure 3 shows: the main curve, its elbow, and the same curve at other k.
pub struct Fig3 {
    pub title: String,
    pub main_label: String,
    pub main: Vec<f64>,
    pub elbow: usize,
    pub main_k: usize,
    pub paper_dim: usize,
    pub others: Vec<(String, Vec<f64>)>,
}

pub fn write_fig2(out_dir: &Path, f: &Fig2) -> Result<()> {
    register_font()?;
    let svg = out_dir.join("fig2.svg");
    let png = out_dir.join("fig2.png");
    draw_fig2(SVGBackend::new(&svg, SIZE).into_drawing_area(), f)?;
    draw_fig2(BitMapBackend::new(&png, SIZE).into_drawing_area(), f)?;
    Ok(())
}

pub fn write_fig3(out_dir: &Path, f: &Fig3) -> Result<()> {
    register_font()?;
    let svg = out_dir.join("fig3.svg");
    let png = out_dir.join("fig3.png");
    draw_fig3(SVGBackend::new(&svg, SIZE).into_drawing_area(), f)?;
    draw_fig3(BitMapBackend::new(&png, SIZE).into_drawing_area(), f)?;
    Ok(())
}

/// A range holding `lo..hi` with a 5 % margin on each side.
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let pad = ((hi - lo) * 0.05).max(1e-9);
    lo - pad..hi + pad
}

fn draw_fig2<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Fig2) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let e = f.embedding;
    let xy: Vec<(f64, f64)> = (0..e.nodes())
        .map(|a| {
            let p = e.point(a);
            (p.first().copied().unwrap_or(0.0), p.get(1).copied().unwrap_or(0.0))
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &xy {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(&f.title, (FONT, 30))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(90)
        .build_cartesian_2d(padded(x0, x1), padded(y0, y1))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("embedding dimension 1")
        .y_desc("embedding dimension 2")
        .axis_desc_style((FONT, 26))
        .label_style((FONT, 20))
        .draw()
        .map_err(err)?;
    let blue = RGBColor(30, 70, 220).mix(0.55).stroke_width(1);
    let g = f.graph;
    let mut edges = Vec::new();
    for a in 0..g.nodes() {
        for (b, _) in g.edges(a) {
            // Each undirected edge once.
            if b > a {
                if let (Some(&p), Some(&q)) = (xy.get(a), xy.get(b)) {
                    edges.push((p, q));
                }
            }
        }
    }
    chart
        .draw_series(edges.into_iter().map(|(p, q)| PathElement::new(vec![p, q], blue)))
        .map_err(err)?
        .label("graph edge")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 34, y)], blue));
    let red = RGBColor(220, 30, 30);
    chart
        .draw_series(xy.iter().map(|&p| Circle::new(p, 4, red.stroke_width(1))))
        .map_err(err)?
        .label("frame")
        .legend(move |(x, y)| Circle::new((x + 17, y), 5, red.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 22))
        .legend_area_size(50)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

fn draw_fig3<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Fig3) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let top = f
        .main
        .iter()
        .chain(f.others.iter().flat_map(|o| o.1.iter()))
        .fold(0.0f64, |m, &v| m.max(v));
    let dims = f.main.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(&f.title, (FONT, 30))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(100)
        .build_cartesian_2d(0.5..dims + 0.5, 0.0..(top * 1.08).max(1e-6))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_labels(f.main.len())
        .x_label_formatter(&|x| format!("{}", x.round() as i64))
        .y_label_formatter(&|y| format!("{y:.2}"))
        .x_desc("embedding dimension d")
        .y_desc("residual variance 1 - \u{3c1}\u{b2}")
        .axis_desc_style((FONT, 26))
        .label_style((FONT, 20))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.12))
        .draw()
        .map_err(err)?;
    // The paper's intrinsic dimension, as a dashed vertical line.
    let grey = RGBColor(110, 110, 110).stroke_width(2);
    let pd = f.paper_dim as f64;
    chart
        .draw_series(DashedLineSeries::new(vec![(pd, 0.0), (pd, top * 1.08)], 10, 8, grey))
        .map_err(err)?
        .label(format!("paper's dimension, d = {}", f.paper_dim))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 34, y)], grey));
    let palette = [RGBColor(0, 150, 60), RGBColor(230, 140, 0), RGBColor(140, 60, 200)];
    for (i, (label, curve)) in f.others.iter().enumerate() {
        let c = palette[i % palette.len()].stroke_width(2);
        let pts: Vec<(f64, f64)> =
            curve.iter().enumerate().map(|(d, &v)| (d as f64 + 1.0, v)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 34, y)], c));
        chart.draw_series(pts.into_iter().map(|p| Cross::new(p, 5, c))).map_err(err)?;
    }
    let red = RGBColor(210, 20, 20).stroke_width(3);
    let main: Vec<(f64, f64)> =
        f.main.iter().enumerate().map(|(d, &v)| (d as f64 + 1.0, v)).collect();
    chart
        .draw_series(LineSeries::new(main.clone(), red))
        .map_err(err)?
        .label(f.main_label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 34, y)], red));
    chart.draw_series(main.iter().map(|&p| Circle::new(p, 5, red.filled()))).map_err(err)?;
    if let Some(&(ex, ey)) = main.get(f.elbow.saturating_sub(1)) {
        let ring = BLACK.stroke_width(3);
        chart
            .draw_series(std::iter::once(Circle::new((ex, ey), 14, ring)))
            .map_err(err)?
            .label(format!("elbow of the k = {} curve, d = {}", f.main_k, f.elbow))
            .legend(move |(x, y)| Circle::new((x + 17, y), 8, ring));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 22))
        .legend_area_size(50)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
