//! A top view of a zones scene, the counterpart of the paper's Figure 4 (left): the tables
//! (zones), the true objects, the robot with its arm and viewing direction, where its
//! visibility and reachability cones meet the tables' object-centre plane, and the agent's
//! particles coloured by object (the colours of [`crate::scene::object_rgb`], so the 3D
//! scene and the picture agree; a particle's opacity follows its weight, so the table parts
//! the sensor saw empty fade). A legend panel on the right names everything.
//!
//! Drawn with plotters' SVG and bitmap backends. Text uses plotters' `ab_glyph` renderer,
//! which needs a font registered at run time: [`register_fonts`] registers the vendored
//! DejaVu Sans (`assets/DejaVuSans.ttf`, license in `assets/LICENSE-DejaVu.txt`) once per
//! process, under the families `sans-serif`, `serif` and `monospace`, for every plot in the
//! crate; other styles (bold, italic) fall back to it.
//!
//! The axes have equal scales (one metre is as long along x as along y), x to the right,
//! y up, as seen from above (z towards the viewer).

use crate::scene::object_rgb;
use anyhow::{Result, anyhow};
use infogive_sim::zones::{Cone, SensorPose, VisualState};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::Once;

/// The vendored font.
const DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Image size of the top view, pixels.
pub const TOP_VIEW_SIZE_PX: (u32, u32) = (1160, 860);

/// Width of the chart; the legend takes the rest, pixels.
const CHART_WIDTH_PX: u32 = 860;

static FONTS: Once = Once::new();

/// Opacity of a particle of average weight (it scales with the weight).
const PARTICLE_ALPHA: f64 = 0.5;

/// Registers the vendored DejaVu Sans with plotters as `sans-serif`, `serif` and
/// `monospace` (normal style; other styles fall back to it). Idempotent and thread-safe;
/// call it before drawing any text with plotters.
pub fn register_fonts() {
    FONTS.call_once(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            // The font is vendored and known to parse (a test draws text with it).
            if plotters::style::register_font(family, FontStyle::Normal, DEJAVU_SANS).is_err() {
                panic!("the vendored DejaVu Sans font failed to parse");
            }
        }
    });
}

/// Draws the top view of `state` to an SVG file and a PNG file.
pub fn draw_top_view(state: &VisualState, svg_path: &Path, png_path: &Path) -> Result<()> {
    register_fonts();
    crate::draw_atomically(svg_path, |tmp| {
        let root = SVGBackend::new(tmp, TOP_VIEW_SIZE_PX).into_drawing_area();
        draw_top_view_on(&root, state)?;
        root.present().map_err(|e| anyhow!("drawing the SVG: {e}"))
    })?;
    crate::draw_atomically(png_path, |tmp| {
        let root = BitMapBackend::new(tmp, TOP_VIEW_SIZE_PX).into_drawing_area();
        draw_top_view_on(&root, state)?;
        root.present().map_err(|e| anyhow!("drawing the PNG: {e}"))
    })
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing the top view: {e}")
}

type Xy = (f64, f64);

const TABLE: RGBColor = RGBColor(222, 196, 160);
const TABLE_EDGE: RGBColor = RGBColor(150, 110, 70);
const VIEW: RGBColor = RGBColor(255, 190, 0);
const REACH: RGBColor = RGBColor(220, 50, 200);
const ROBOT: RGBColor = RGBColor(90, 90, 100);
const ARROW: RGBColor = RGBColor(230, 60, 30);

/// Draws the top view of `state` onto `root` (any plotters backend), filling it.
pub fn draw_top_view_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    state: &VisualState,
) -> Result<()> {
    register_fonts();
    root.fill(&WHITE).map_err(err)?;
    let pose = &state.robot_pose;
    let caption = format!(
        "Top view: robot at pose {} (index {}), {} object{} left",
        pose.label,
        state.robot_pose_index,
        state.objects.len(),
        if state.objects.len() == 1 { "" } else { "s" }
    );
    let titled = root
        .titled(&caption, ("sans-serif", 22).into_font())
        .map_err(err)?;
    let (area, legend_area) = titled.split_horizontally(CHART_WIDTH_PX);

    // The object-centre plane, where the cones are cut.
    let plane_z = state.tables.first().map(|t| t.top_z_m()).unwrap_or(0.0)
        + state.objects.first().map(|o| o.half_size_m).unwrap_or(0.0);
    let view_fp = footprint(&state.view, pose, plane_z);
    let reach_fp = footprint(&state.reach, pose, plane_z);

    // Extent: tables (with their labels), robot base, sensor, footprints.
    let mut pts: Vec<Xy> = vec![(-0.15, -0.15), (0.15, 0.15), xy(pose.position_m)];
    for t in &state.tables {
        pts.extend(t.corners_m().iter().map(|&c| xy(c)));
        pts.push(t.to_world(0.0, t.half_depth_m + 0.2));
    }
    pts.extend(view_fp.iter().copied());
    pts.extend(reach_fp.iter().copied());
    let (x_range, y_range) = equal_aspect_ranges(&pts, area.dim_in_pixel(), 0.1);

    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABELS_PX)
        .y_label_area_size(Y_LABELS_PX)
        .build_cartesian_2d(x_range, y_range)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(err)?;

    // Tables.
    for (k, t) in state.tables.iter().enumerate() {
        let corners: Vec<Xy> = t.corners_m().iter().map(|&c| xy(c)).collect();
        let mut ring = corners.clone();
        ring.push(corners[0]);
        chart
            .draw_series([
                Polygon::new(corners, TABLE.filled()).into_dyn(),
                PathElement::new(ring, TABLE_EDGE.stroke_width(2)).into_dyn(),
            ])
            .map_err(err)?;
        let label = t.to_world(0.0, t.half_depth_m + 0.1);
        chart
            .draw_series(std::iter::once(Text::new(
                format!("Z{}", k + 1),
                label,
                centered(("sans-serif", 20).into_font().color(&BLACK)),
            )))
            .map_err(err)?;
    }

    // Cone footprints on the object-centre plane, with the view cone's sides from above.
    let sides = cone_sides(xy(pose.position_m), &view_fp);
    chart
        .draw_series(
            sides
                .iter()
                .map(|&end| PathElement::new(vec![xy(pose.position_m), end], VIEW.stroke_width(1))),
        )
        .map_err(err)?;
    for (fp, color) in [(&view_fp, VIEW), (&reach_fp, REACH)] {
        if fp.len() < 3 {
            continue;
        }
        let mut ring = fp.clone();
        ring.push(fp[0]);
        chart
            .draw_series([
                Polygon::new(fp.clone(), color.mix(0.25)).into_dyn(),
                PathElement::new(ring, color.stroke_width(2)).into_dyn(),
            ])
            .map_err(err)?;
    }

    // Particles (not yet recovered objects), then the true objects on top.
    for cloud in state.particles.iter().filter(|c| !c.recovered) {
        let [r, g, b] = object_rgb(cloud.object);
        let color = RGBColor(r, g, b);
        let n = cloud.xs.len().min(cloud.ys.len()).min(cloud.weights.len());
        // Opacity follows the weight: a particle of average weight is half opaque, one the
        // sensor saw empty fades.
        let alpha = |w: f64| {
            let a = PARTICLE_ALPHA * w * n as f64;
            if a.is_finite() {
                a.clamp(0.06, 0.9)
            } else {
                0.06
            }
        };
        chart
            .draw_series((0..n).map(|i| {
                Circle::new(
                    (cloud.xs[i], cloud.ys[i]),
                    2,
                    color.mix(alpha(cloud.weights[i])).filled(),
                )
            }))
            .map_err(err)?;
    }
    for obj in &state.objects {
        let [r, g, b] = object_rgb(obj.object);
        let color = RGBColor(r, g, b);
        let hull = convex_hull(cube_corners(
            obj.position_m,
            obj.rotation_xyzw,
            obj.half_size_m,
        ));
        let mut ring = hull.clone();
        ring.push(hull[0]);
        let label = format!("O{}", obj.object + 1);
        chart
            .draw_series([
                Polygon::new(hull, color.filled()).into_dyn(),
                PathElement::new(ring, BLACK.stroke_width(1)).into_dyn(),
            ])
            .map_err(err)?;
        let (x, y) = xy(obj.position_m);
        chart
            .draw_series(std::iter::once(Text::new(
                label,
                (x, y + obj.half_size_m + 0.035),
                centered(("sans-serif", 14).into_font().color(&BLACK)),
            )))
            .map_err(err)?;
    }

    // The robot: base at the origin, arm to the sensor, viewing direction.
    let base: Vec<Xy> = (0..32)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 32.0;
            (0.1 * a.cos(), 0.1 * a.sin())
        })
        .collect();
    let (sx, sy) = xy(pose.position_m);
    chart
        .draw_series([
            Polygon::new(base, ROBOT.mix(0.8).filled()).into_dyn(),
            PathElement::new(vec![(0.0, 0.0), (sx, sy)], ROBOT.stroke_width(4)).into_dyn(),
            Circle::new((sx, sy), 6, BLACK.filled()).into_dyn(),
        ])
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(Text::new(
            "robot",
            (0.0, -0.16),
            centered(("sans-serif", 15).into_font().color(&BLACK)),
        )))
        .map_err(err)?;
    let (fx, fy) = (pose.forward[0], pose.forward[1]);
    let horiz = (fx * fx + fy * fy).sqrt();
    if horiz > 1e-6 {
        // Projected length of a 0.25 m arrow along `forward`.
        let len = 0.25;
        let tip = (sx + fx * len, sy + fy * len);
        let (ux, uy) = (fx / horiz, fy / horiz);
        let head = 0.05f64.min(0.5 * horiz * len);
        let left = (
            tip.0 - head * ux - 0.5 * head * uy,
            tip.1 - head * uy + 0.5 * head * ux,
        );
        let right = (
            tip.0 - head * ux + 0.5 * head * uy,
            tip.1 - head * uy - 0.5 * head * ux,
        );
        chart
            .draw_series([
                PathElement::new(vec![(sx, sy), tip], ARROW.stroke_width(3)).into_dyn(),
                Polygon::new(vec![tip, left, right], ARROW.filled()).into_dyn(),
            ])
            .map_err(err)?;
    }

    draw_legend(
        &legend_area,
        state,
        !view_fp.is_empty(),
        !reach_fp.is_empty(),
    )
}

/// The legend panel, in pixel coordinates of `area`.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    state: &VisualState,
    view_drawn: bool,
    reach_drawn: bool,
) -> Result<()> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    let left = |style: TextStyle<'static>| style.pos(Pos::new(HPos::Left, VPos::Center));
    let (x0, mut y) = (10, 40);
    let row = 24;
    let entry = |y: &mut i32,
                 swatch: &dyn Fn(i32, i32) -> Vec<DynElement<'static, DB, (i32, i32)>>,
                 text: String|
     -> Result<()> {
        for e in swatch(x0, *y) {
            area.draw(&e).map_err(err)?;
        }
        area.draw(&Text::new(text, (x0 + 34, *y), left(font.clone())))
            .map_err(err)?;
        *y += row;
        Ok(())
    };
    let rect = |x: i32, y: i32, style: ShapeStyle| {
        Rectangle::new([(x, y - 7), (x + 24, y + 7)], style).into_dyn()
    };
    entry(
        &mut y,
        &|x, y| {
            vec![
                rect(x, y, TABLE.filled()),
                rect(x, y, TABLE_EDGE.stroke_width(2)),
            ]
        },
        "table (zone)".into(),
    )?;
    let cone_note = |drawn: bool| if drawn { "" } else { " (misses the tables)" };
    entry(
        &mut y,
        &|x, y| {
            vec![
                rect(x, y, VIEW.mix(0.25).filled()),
                rect(x, y, VIEW.stroke_width(2)),
            ]
        },
        format!("visibility cone{}", cone_note(view_drawn)),
    )?;
    entry(
        &mut y,
        &|x, y| {
            vec![
                rect(x, y, REACH.mix(0.25).filled()),
                rect(x, y, REACH.stroke_width(2)),
            ]
        },
        format!("reachability cone{}", cone_note(reach_drawn)),
    )?;
    entry(
        &mut y,
        &|x, y| {
            vec![
                PathElement::new(vec![(x, y), (x + 18, y)], ARROW.stroke_width(3)).into_dyn(),
                Polygon::new(
                    vec![(x + 24, y), (x + 16, y - 5), (x + 16, y + 5)],
                    ARROW.filled(),
                )
                .into_dyn(),
            ]
        },
        "sensor viewing direction".into(),
    )?;
    entry(
        &mut y,
        &|x, y| {
            vec![
                Circle::new((x + 6, y), 6, ROBOT.mix(0.8).filled()).into_dyn(),
                PathElement::new(vec![(x + 6, y), (x + 24, y)], ROBOT.stroke_width(4)).into_dyn(),
            ]
        },
        "robot base and arm".into(),
    )?;
    y += row / 2;
    area.draw(&Text::new(
        "cones cut at object-centre height",
        (x0, y),
        left(("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90))),
    ))
    .map_err(err)?;
    y += row;
    area.draw(&Text::new(
        "objects (true pose, particles)",
        (x0, y),
        left(font.clone()),
    ))
    .map_err(err)?;
    y += row;
    for cloud in &state.particles {
        let [r, g, b] = object_rgb(cloud.object);
        let color = RGBColor(r, g, b);
        let status = if cloud.recovered {
            ", recovered"
        } else if state.objects.iter().all(|o| o.object != cloud.object) {
            ", not in the world"
        } else {
            ""
        };
        entry(
            &mut y,
            &|x, y| {
                vec![
                    Rectangle::new([(x, y - 6), (x + 12, y + 6)], color.filled()).into_dyn(),
                    Rectangle::new([(x, y - 6), (x + 12, y + 6)], BLACK.stroke_width(1)).into_dyn(),
                    Circle::new((x + 20, y), 3, color.mix(0.6).filled()).into_dyn(),
                ]
            },
            format!(
                "O{}: {} particles{status}",
                cloud.object + 1,
                cloud.xs.len()
            ),
        )?;
    }
    Ok(())
}

/// The two sides of a cone seen from above, from `apex` to the footprint: the footprint
/// points next to the apex on the hull of both (none when the apex is inside it).
fn cone_sides(apex: Xy, fp: &[Xy]) -> Vec<Xy> {
    if fp.len() < 3 {
        return Vec::new();
    }
    let mut pts = fp.to_vec();
    pts.push(apex);
    let hull = convex_hull(pts);
    match hull.iter().position(|&p| p == apex) {
        Some(i) => {
            let n = hull.len();
            vec![hull[(i + n - 1) % n], hull[(i + 1) % n]]
        }
        None => Vec::new(),
    }
}

const MARGIN_PX: u32 = 12;
const X_LABELS_PX: u32 = 45;
const Y_LABELS_PX: u32 = 60;

fn centered<'a>(style: TextStyle<'a>) -> TextStyle<'a> {
    style.pos(Pos::new(HPos::Center, VPos::Center))
}

fn xy(p: [f64; 3]) -> Xy {
    (p[0], p[1])
}

/// x and y ranges covering `pts` plus `pad_m`, with equal metres per pixel in the plotting
/// area a chart with this module's margins and label areas gets from an area of `dim` pixels.
fn equal_aspect_ranges(
    pts: &[Xy],
    dim: (u32, u32),
    pad_m: f64,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let (x0, x1, y0, y1) = (x0 - pad_m, x1 + pad_m, y0 - pad_m, y1 + pad_m);
    let w_px = dim.0.saturating_sub(2 * MARGIN_PX + Y_LABELS_PX).max(1) as f64;
    let h_px = dim.1.saturating_sub(2 * MARGIN_PX + X_LABELS_PX).max(1) as f64;
    let m_per_px = ((x1 - x0) / w_px).max((y1 - y0) / h_px);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hx, hy) = (m_per_px * w_px / 2.0, m_per_px * h_px / 2.0);
    ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
}

/// Where `cone` at `pose` meets the horizontal plane z = `plane_z`, as a convex polygon
/// (empty when it does not). The region (cone ∩ ball of the range ∩ plane) is convex; its
/// boundary is sampled on the cone's surface (rays of the cone's edge that reach the plane
/// within range) and on the circle where the range ball cuts the plane (the points of it
/// inside the cone), and the hull of the samples is returned.
pub fn footprint(cone: &Cone, pose: &SensorPose, plane_z: f64) -> Vec<Xy> {
    let p = pose.position_m;
    let mut pts = Vec::new();
    let k = 72;
    for i in 0..k {
        let phi = std::f64::consts::TAU * i as f64 / k as f64;
        let d = cone.direction(pose, phi.cos(), phi.sin());
        if d[2].abs() < 1e-12 {
            continue;
        }
        let t = (plane_z - p[2]) / d[2];
        if t > 0.0 && t <= cone.range_m {
            pts.push((p[0] + t * d[0], p[1] + t * d[1]));
        }
    }
    let h = p[2] - plane_z;
    if h.abs() < cone.range_m {
        let r = (cone.range_m * cone.range_m - h * h).sqrt() * (1.0 - 1e-9);
        let k = 360;
        for i in 0..k {
            let a = std::f64::consts::TAU * i as f64 / k as f64;
            let q = [p[0] + r * a.cos(), p[1] + r * a.sin(), plane_z];
            if cone.contains(pose, q) {
                pts.push((q[0], q[1]));
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    convex_hull(pts)
}

/// The eight corners of a cube (centre, rotation x y z w, half edge), projected to (x, y).
fn cube_corners(c: [f64; 3], q: [f64; 4], h: f64) -> Vec<Xy> {
    let [qx, qy, qz, qw] = q;
    let rotate = |v: [f64; 3]| -> [f64; 3] {
        // v' = v + 2w (u × v) + 2 u × (u × v), u = (qx, qy, qz).
        let u = [qx, qy, qz];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v);
        let t2 = cross(u, t);
        [
            v[0] + 2.0 * (qw * t[0] + t2[0]),
            v[1] + 2.0 * (qw * t[1] + t2[1]),
            v[2] + 2.0 * (qw * t[2] + t2[2]),
        ]
    };
    let mut out = Vec::with_capacity(8);
    for sx in [-h, h] {
        for sy in [-h, h] {
            for sz in [-h, h] {
                let r = rotate([sx, sy, sz]);
                out.push((c[0] + r[0], c[1] + r[1]));
            }
        }
    }
    out
}

/// Convex hull, counter-clockwise (Andrew's monotone chain); collinear points dropped.
fn convex_hull(mut pts: Vec<Xy>) -> Vec<Xy> {
    pts.retain(|(x, y)| x.is_finite() && y.is_finite());
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Xy, a: Xy, b: Xy| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<Xy> = Vec::with_capacity(pts.len() + 1);
    // Lower hull left to right, then upper hull right to left; the upper pass never pops
    // into the lower one.
    for pass in 0..2 {
        let floor = if pass == 0 { 2 } else { hull.len() + 1 };
        let order: Box<dyn Iterator<Item = &Xy>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev().skip(1))
        };
        for &p in order {
            while hull.len() >= floor && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
    }
    hull.pop();
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let h = convex_hull(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.0, 1.0),
        ]);
        assert_eq!(h, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    }

    #[test]
    fn hull_of_a_circle_with_inner_points() {
        let mut pts: Vec<Xy> = (0..24)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 24.0;
                (a.cos(), a.sin())
            })
            .collect();
        pts.extend([(0.0, 0.0), (0.3, -0.2), (-0.5, 0.5), (0.9, 0.0)]);
        let h = convex_hull(pts);
        assert_eq!(h.len(), 24);
        assert!(h.iter().all(|(x, y)| (x * x + y * y - 1.0).abs() < 1e-12));
    }

    #[test]
    fn footprint_of_a_downward_cone_is_a_disc() {
        let pose = SensorPose::looking_at("p".into(), [0.0, 0.0, 1.0], [0.0, 0.001, 0.0], None);
        let cone = Cone::new(20.0, 2.0);
        let fp = footprint(&cone, &pose, 0.0);
        let r = 20f64.to_radians().tan();
        assert!(fp.len() > 20);
        assert!(
            fp.iter()
                .all(|(x, y)| ((x * x + y * y).sqrt() - r).abs() < 0.01)
        );
        assert!(
            footprint(&Cone::new(20.0, 0.5), &pose, 0.0).is_empty(),
            "out of range"
        );
    }

    #[test]
    fn equal_aspect() {
        let (x, y) = equal_aspect_ranges(&[(0.0, 0.0), (2.0, 1.0)], (400, 300), 0.0);
        let w = 400.0 - (2 * MARGIN_PX + Y_LABELS_PX) as f64;
        let h = 300.0 - (2 * MARGIN_PX + X_LABELS_PX) as f64;
        let (sx, sy) = ((x.end - x.start) / w, (y.end - y.start) / h);
        assert!((sx - sy).abs() < 1e-12);
        assert!(x.start <= 0.0 && x.end >= 2.0 && y.start <= 0.0 && y.end >= 1.0);
    }
}
