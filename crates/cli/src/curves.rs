//! Plots of `infogive learn`: learning curves (the mean over trials with a shaded ±1
//! standard-deviation band and the oracle's mean as a reference line, dotted verticals at
//! preference changes; Figures 3 and 4, middle and right) and the mean score of given
//! information by object type or zone (Figure 3, left). SVG and PNG, with plotters.

use crate::learn_cmd::CurvePoint;
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Image size, pixels.
pub const PLOT_SIZE_PX: (u32, u32) = (960, 600);

const LEARNED: RGBColor = RGBColor(31, 119, 180);
const ORACLE: RGBColor = RGBColor(214, 39, 40);

/// Per episode: the learned score's mean and standard deviation over trials, and the
/// oracle's mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Episode.
    pub episode: usize,
    /// Mean learned score.
    pub mean: f64,
    /// Sample standard deviation (0 for one trial).
    pub std: f64,
    /// Mean oracle score.
    pub oracle: f64,
}

impl Band {
    /// The bands of `points` for episodes `0..episodes`.
    pub fn of(points: &[CurvePoint], episodes: usize) -> Vec<Band> {
        (0..episodes)
            .map(|e| {
                let xs: Vec<f64> = points
                    .iter()
                    .filter(|p| p.episode == e)
                    .map(|p| p.learned_score)
                    .collect();
                let os: Vec<f64> = points
                    .iter()
                    .filter(|p| p.episode == e)
                    .map(|p| p.oracle_score)
                    .collect();
                let n = xs.len().max(1) as f64;
                let mean = xs.iter().sum::<f64>() / n;
                let std = if xs.len() > 1 {
                    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
                } else {
                    0.0
                };
                Band {
                    episode: e,
                    mean,
                    std,
                    oracle: os.iter().sum::<f64>() / os.len().max(1) as f64,
                }
            })
            .collect()
    }
}

/// One group of the by-type plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// E.g. `T1 (w=100)`.
    pub label: String,
    /// Mean score of the learning agent's given information of this group.
    pub learned: f64,
    /// The oracle's.
    pub oracle: f64,
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// Draws the learning curves to an SVG and a PNG file.
pub fn draw_curves(
    bands: &[Band],
    changes: &[usize],
    title: &str,
    svg: &Path,
    png: &Path,
) -> crate::Drawn {
    crate::topview::register_fonts();
    let svg_drawn = crate::draw_atomically(svg, |tmp| {
        let root = SVGBackend::new(tmp, PLOT_SIZE_PX).into_drawing_area();
        curves_on(&root, bands, changes, title)?;
        root.present().map_err(err)
    });
    let png_drawn = crate::draw_atomically(png, |tmp| {
        let root = BitMapBackend::new(tmp, PLOT_SIZE_PX).into_drawing_area();
        curves_on(&root, bands, changes, title)?;
        root.present().map_err(err)
    });
    (svg_drawn, png_drawn)
}

fn curves_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bands: &[Band],
    changes: &[usize],
    title: &str,
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    // A single episode sits in the middle of the plot, not on its left edge.
    let (first, last) = match bands {
        [_] => (-0.5, 0.5),
        _ => (0.0, bands.len().saturating_sub(1).max(1) as f64),
    };
    let lo = bands
        .iter()
        .map(|b| (b.mean - b.std).min(b.oracle))
        .fold(f64::INFINITY, f64::min);
    let hi = bands
        .iter()
        .map(|b| (b.mean + b.std).max(b.oracle))
        .fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (-1.0, 1.0)
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22).into_font())
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(first..last, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        // At most one label per episode, so a short run's labels do not repeat.
        .x_labels((last as usize + 1).clamp(2, 10))
        // Episodes are whole: a label between two would round to one of them.
        .x_label_formatter(&|x| {
            if x.fract() == 0.0 && *x >= 0.0 {
                format!("{x:.0}")
            } else {
                String::new()
            }
        })
        .y_desc("score from human per episode")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    let mut band: Vec<(f64, f64)> = bands
        .iter()
        .map(|b| (b.episode as f64, b.mean + b.std))
        .collect();
    band.extend(
        bands
            .iter()
            .rev()
            .map(|b| (b.episode as f64, b.mean - b.std)),
    );
    chart
        .draw_series(std::iter::once(Polygon::new(
            band,
            LEARNED.mix(0.2).filled(),
        )))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            bands.iter().map(|b| (b.episode as f64, b.oracle)),
            ORACLE.stroke_width(2),
        ))
        .map_err(err)?
        .label("planner that knows R_H (mean)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], ORACLE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            bands.iter().map(|b| (b.episode as f64, b.mean)),
            LEARNED.stroke_width(2),
        ))
        .map_err(err)?
        .label("learning agent (mean ± 1 std)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LEARNED.stroke_width(2)));
    if let [b] = bands {
        // A line needs two points: one episode is drawn as dots, and its band as a bar.
        let x = b.episode as f64;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, b.mean - b.std), (x, b.mean + b.std)],
                LEARNED.mix(0.4).stroke_width(8),
            )))
            .map_err(err)?;
        chart
            .draw_series([
                Circle::new((x, b.oracle), 6, ORACLE.filled()),
                Circle::new((x, b.mean), 6, LEARNED.filled()),
            ])
            .map_err(err)?;
    }
    // Dotted verticals at preference changes.
    let dots = 60;
    for &c in changes {
        let x = c as f64;
        chart
            .draw_series((0..dots).step_by(2).map(|i| {
                let y0 = lo + (hi - lo) * i as f64 / dots as f64;
                let y1 = lo + (hi - lo) * (i + 1) as f64 / dots as f64;
                PathElement::new(vec![(x, y0), (x, y1)], BLACK.stroke_width(1))
            }))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws the by-type (or by-zone) bars to an SVG and a PNG file.
pub fn draw_by_type(bars: &[Bar], title: &str, svg: &Path, png: &Path) -> crate::Drawn {
    crate::topview::register_fonts();
    let svg_drawn = crate::draw_atomically(svg, |tmp| {
        let root = SVGBackend::new(tmp, PLOT_SIZE_PX).into_drawing_area();
        bars_on(&root, bars, title)?;
        root.present().map_err(err)
    });
    let png_drawn = crate::draw_atomically(png, |tmp| {
        let root = BitMapBackend::new(tmp, PLOT_SIZE_PX).into_drawing_area();
        bars_on(&root, bars, title)?;
        root.present().map_err(err)
    });
    (svg_drawn, png_drawn)
}

fn bars_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bars: &[Bar],
    title: &str,
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let lo = bars
        .iter()
        .flat_map(|b| [b.learned, b.oracle])
        .fold(0.0, f64::min);
    let hi = bars
        .iter()
        .flat_map(|b| [b.learned, b.oracle])
        .fold(0.0, f64::max);
    let (lo, hi) = if hi > lo {
        (lo - 0.05 * (hi - lo), hi + 0.1 * (hi - lo))
    } else {
        (-1.0, 1.0)
    };
    let n = bars.len().max(1);
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20).into_font())
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..n as f64, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 1e-6 && i < labels.len() {
                labels[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc("mean score of given information")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    let rects = |pick: fn(&Bar) -> f64, off: f64, color: RGBColor| {
        bars.iter()
            .enumerate()
            .map(move |(i, b)| {
                let x0 = i as f64 + off;
                Rectangle::new([(x0, 0.0), (x0 + 0.35, pick(b))], color.filled())
            })
            .collect::<Vec<_>>()
    };
    chart
        .draw_series(rects(|b| b.learned, 0.13, LEARNED))
        .map_err(err)?
        .label("learning agent")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], LEARNED.filled()));
    chart
        .draw_series(rects(|b| b.oracle, 0.52, ORACLE))
        .map_err(err)?
        .label("planner that knows R_H")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], ORACLE.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(episode: usize) -> Band {
        Band {
            episode,
            mean: 10.0 + episode as f64,
            std: 2.0,
            oracle: 15.0,
        }
    }

    /// One episode has no line to draw: its two means are dots, so the plot is not empty;
    /// longer runs are lines only.
    #[test]
    fn a_single_episode_is_drawn_as_dots() {
        let tmp = tempfile::tempdir().unwrap();
        for (bands, dots) in [(vec![band(0)], 2), (vec![band(0), band(1)], 0)] {
            let (svg, png) = (tmp.path().join("c.svg"), tmp.path().join("c.png"));
            let (svg_drawn, png_drawn) = draw_curves(&bands, &[], "t", &svg, &png);
            svg_drawn.unwrap();
            png_drawn.unwrap();
            let text = std::fs::read_to_string(&svg).unwrap();
            assert_eq!(
                text.matches("<circle").count(),
                dots,
                "{} episodes",
                bands.len()
            );
        }
    }
}
