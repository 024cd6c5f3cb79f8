//! `table.svg` / `table.png`: our Table 1 beside the paper's, as grouped bars
//! (information per timestep, and score as a ratio to the paper's on a log axis).

use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One row to draw: label, our info/step, the paper's, our score / the paper's.
#[derive(Debug, Clone)]
pub struct PlotRow {
    /// e.g. `N=4 M=1 f=id`.
    pub label: String,
    /// Ours.
    pub info_per_step: f64,
    /// The paper's.
    pub paper_info_per_step: f64,
    /// Our score over the paper's.
    pub score_ratio: f64,
}

/// The label of the bar centred at `x` (bars sit at i + 0.5), or nothing between bars.
fn bar_label(labels: &[String], x: f64) -> String {
    let i = (x - 0.5).round();
    if (x - 0.5 - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
        labels[i as usize].clone()
    } else {
        String::new()
    }
}

/// Draws both panels into `svg` and `png`, each tried whatever happened to the other.
pub fn draw_table(rows: &[PlotRow], title: &str, svg: &Path, png: &Path) -> crate::Drawn {
    crate::topview::register_fonts();
    let svg_drawn = crate::draw_atomically(svg, |tmp| {
        let root = SVGBackend::new(tmp, (1100, 520)).into_drawing_area();
        draw_on(&root, rows, title)?;
        root.present().context("drawing the SVG")
    });
    let png_drawn = crate::draw_atomically(png, |tmp| {
        let root = BitMapBackend::new(tmp, (1100, 520)).into_drawing_area();
        draw_on(&root, rows, title)?;
        root.present().context("drawing the PNG")
    });
    (svg_drawn, png_drawn)
}

fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[PlotRow],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let (left, right) = root.split_horizontally(560);
    let n = rows.len().max(1) as f64;
    let max_ips = rows
        .iter()
        .map(|r| r.info_per_step.max(r.paper_info_per_step))
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.35;
    let mut chart = ChartBuilder::on(&left)
        .caption(
            format!("{title}: information per timestep"),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..n, 0.0..max_ips)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let labels: Vec<String> = rows.iter().map(|r| r.label.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .max_light_lines(1)
        .x_labels(rows.len() * 2 + 1)
        .x_label_formatter(&|x| bar_label(&labels, *x))
        .x_label_style(("sans-serif", 12))
        .x_desc("N/M f")
        .y_desc("info / step")
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let ours = RGBColor(31, 119, 180);
    let paper = RGBColor(255, 127, 14);
    chart
        .draw_series(rows.iter().enumerate().map(|(i, r)| {
            Rectangle::new(
                [(i as f64 + 0.1, 0.0), (i as f64 + 0.48, r.info_per_step)],
                ours.filled(),
            )
        }))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?
        .label("ours")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], ours.filled()));
    chart
        .draw_series(rows.iter().enumerate().map(|(i, r)| {
            Rectangle::new(
                [
                    (i as f64 + 0.52, 0.0),
                    (i as f64 + 0.9, r.paper_info_per_step),
                ],
                paper.filled(),
            )
        }))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?
        .label("paper")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], paper.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;

    let mut chart = ChartBuilder::on(&right)
        .caption("score: ours / paper (log scale)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..n, (0.05f64..20.0).log_scale())
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let labels: Vec<String> = rows.iter().map(|r| r.label.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .max_light_lines(1)
        .x_labels(rows.len() * 2 + 1)
        .x_label_formatter(&|x| bar_label(&labels, *x))
        .x_label_style(("sans-serif", 12))
        .x_desc("N/M f")
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    chart
        .draw_series(rows.iter().enumerate().map(|(i, r)| {
            let v = r.score_ratio.clamp(0.05, 20.0);
            Rectangle::new(
                [(i as f64 + 0.25, 0.05), (i as f64 + 0.75, v)],
                ours.filled(),
            )
        }))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, 1.0), (n, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(())
}
