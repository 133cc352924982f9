//! What the figures share: chart frames, legends and meshes, the workspace projections
//! with equal aspect, 1-σ ellipses and the panel that draws scenes, paths and predictions.

use super::*;

/// Pixel sizes of a chart's caption font, margin and axis label areas.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChartLayout {
    pub(super) caption_size: u32,
    pub(super) margin: u32,
    pub(super) x_label_area: u32,
    pub(super) y_label_area: u32,
}

pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart on `area` with `caption` above it and the given axis ranges.
pub(super) fn chart_on<'a, DB: Backend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    layout: ChartLayout,
    x_range: Range<f64>,
    y_range: Range<f64>,
) -> Result<Chart<'a, DB>, DrawError> {
    ChartBuilder::on(area)
        .caption(caption, (FONT, layout.caption_size))
        .margin(layout.margin)
        .x_label_area_size(layout.x_label_area)
        .y_label_area_size(layout.y_label_area)
        .build_cartesian_2d(x_range, y_range)
        .map_err(draw_error)
}

/// The legend of `chart`'s labelled series: a translucent white box at `position`.
pub(super) fn draw_legend<'a, DB: Backend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<(), DrawError> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .draw()
        .map_err(draw_error)
}

/// The corner of a chart over `x` × `y` whose box (35 % of the width, 30 % of the
/// height) holds the fewest of `points`, for a legend that hides no data; ties go to
/// the first of upper left, upper right, lower left, lower right.
pub(super) fn emptiest_corner(
    points: impl Iterator<Item = (f64, f64)> + Clone,
    x: (f64, f64),
    y: (f64, f64),
) -> SeriesLabelPosition {
    let (width, height) = (x.1 - x.0, y.1 - y.0);
    let corners = [
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::LowerLeft, false, false),
        (SeriesLabelPosition::LowerRight, true, false),
    ];
    let inside = |right: bool, upper: bool, (px, py): (f64, f64)| {
        let in_x = if right {
            px >= x.1 - 0.35 * width
        } else {
            px <= x.0 + 0.35 * width
        };
        let in_y = if upper {
            py >= y.1 - 0.3 * height
        } else {
            py <= y.0 + 0.3 * height
        };
        in_x && in_y
    };
    corners
        .into_iter()
        .min_by_key(|&(_, right, upper)| {
            points.clone().filter(|&p| inside(right, upper, p)).count()
        })
        .map(|(corner, _, _)| corner)
        .expect("four corners")
}

/// Axis descriptions, the light grid's style and the text sizes of a chart's mesh.
pub(super) struct MeshLook<'s> {
    pub(super) x_desc: &'s str,
    pub(super) y_desc: &'s str,
    pub(super) grid: ShapeStyle,
    pub(super) label_size: u32,
    pub(super) desc_size: u32,
}

/// The mesh of `chart` styled by `look`; the caller adds what is particular and draws it.
pub(super) fn mesh<'a, 'b, DB: Backend>(
    chart: &'b mut Chart<'a, DB>,
    look: MeshLook<'_>,
) -> MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(look.x_desc)
        .y_desc(look.y_desc)
        .light_line_style(look.grid)
        .label_style((FONT, look.label_size))
        .axis_desc_style((FONT, look.desc_size));
    mesh
}

/// A view of the workspace: which two axes a 3-D point is projected on.
#[derive(Debug, Clone, Copy)]
pub(super) enum Plane {
    Xy,
    Xz,
}

impl Plane {
    pub(super) fn project(self, p: &Point3) -> (f64, f64) {
        match self {
            Plane::Xy => (p[0], p[1]),
            Plane::Xz => (p[0], p[2]),
        }
    }

    pub(super) fn axis_names(self) -> (&'static str, &'static str) {
        match self {
            Plane::Xy => ("x (m)", "y (m)"),
            Plane::Xz => ("x (m)", "z (m)"),
        }
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Plane::Xy => "top view (XY)",
            Plane::Xz => "side view (XZ)",
        }
    }
}

/// Axis ranges that contain `points` with a margin and give both axes the same
/// scale on a plot area of `pixels` (width, height).
pub(super) fn equal_aspect_ranges(
    points: impl IntoIterator<Item = (f64, f64)>,
    pixels: (u32, u32),
) -> (Range<f64>, Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (-1.0..1.0, -1.0..1.0);
    }
    let margin = 0.05 * (x1 - x0).max(y1 - y0).max(0.1);
    let (w, h) = (x1 - x0 + 2.0 * margin, y1 - y0 + 2.0 * margin);
    let aspect = f64::from(pixels.0.max(1)) / f64::from(pixels.1.max(1));
    let (w, h) = if w / h > aspect {
        (w, w / aspect)
    } else {
        (h * aspect, h)
    };
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (cx - w / 2.0..cx + w / 2.0, cy - h / 2.0..cy + h / 2.0)
}

/// The projected 1-σ ellipse of a prediction at one time step (axis-aligned: the
/// per-axis GPs are independent, Sec. 3.1).
pub(super) fn ellipse(plane: Plane, mean: &Point3, std: &Point3) -> Vec<(f64, f64)> {
    let (cx, cy) = plane.project(mean);
    let (rx, ry) = plane.project(std);
    (0..=36)
        .map(|k| {
            let angle = f64::from(k) / 36.0 * std::f64::consts::TAU;
            (cx + rx * angle.cos(), cy + ry * angle.sin())
        })
        .collect()
}

/// A tick label with at most two decimals and no "-0".
pub(super) fn tick_label(value: &f64) -> String {
    let rounded = (value * 100.0).round() / 100.0;
    format!("{}", if rounded == 0.0 { 0.0 } else { rounded })
}

pub(super) fn uncertainty_color(uncertainty: f64, u_trig: f64) -> RGBColor {
    if uncertainty < u_trig {
        CONFIDENT
    } else {
        UNCERTAIN
    }
}

/// Plot-area pixels of a chart on `area` with the label areas used below.
pub(super) fn plot_pixels<DB: Backend>(area: &DrawingArea<DB, Shift>) -> (u32, u32) {
    let (w, h) = area.dim_in_pixel();
    (w.saturating_sub(85), h.saturating_sub(95))
}

/// What one workspace panel shows.
pub(super) struct WorkspacePanel<'a> {
    pub(super) title: String,
    pub(super) plane: Plane,
    pub(super) demonstrations: Vec<&'a Vec<Point3>>,
    pub(super) predictions: Vec<&'a Prediction>,
    /// Paths drawn in one colour without ellipses (added demonstrations, executions).
    pub(super) paths: Vec<(&'a Vec<Point3>, RGBColor, &'static str)>,
    pub(super) targets: Vec<(&'a Target, RGBColor)>,
    pub(super) obstacles: &'a [BoxObstacle],
    pub(super) u_trig: f64,
    /// Points that must fit the panel, so that panels of one figure share ranges.
    pub(super) extent: &'a [(f64, f64)],
}

impl WorkspacePanel<'_> {
    pub(super) fn draw<DB: Backend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let (x_range, y_range) =
            equal_aspect_ranges(self.extent.iter().copied(), plot_pixels(area));
        let layout = ChartLayout {
            caption_size: 18,
            margin: 10,
            x_label_area: 40,
            y_label_area: 55,
        };
        let mut chart = chart_on(area, &self.title, layout, x_range, y_range)?;
        let (x_desc, y_desc) = self.plane.axis_names();
        let look = MeshLook {
            x_desc,
            y_desc,
            grid: WHITE.mix(0.0).into(),
            label_size: 13,
            desc_size: 14,
        };
        mesh(&mut chart, look)
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(draw_error)?;
        let plane = self.plane;
        for obstacle in self.obstacles {
            let lo = [0, 1, 2].map(|a| obstacle.center[a] - obstacle.half_size[a]);
            let hi = [0, 1, 2].map(|a| obstacle.center[a] + obstacle.half_size[a]);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [plane.project(&lo), plane.project(&hi)],
                    OBSTACLE.mix(0.5).filled(),
                )))
                .map_err(draw_error)?;
        }
        // Demonstrations first, so that the predictions along them stay visible.
        for (index, demonstration) in self.demonstrations.iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(
                    demonstration.iter().map(|p| plane.project(p)),
                    DEMONSTRATION.stroke_width(2),
                ))
                .map_err(draw_error)?;
            if index == 0 {
                series.label("demonstration").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], DEMONSTRATION.stroke_width(2))
                });
            }
        }
        let mut legend_confident = true;
        let mut legend_uncertain = true;
        for prediction in &self.predictions {
            let color = uncertainty_color(prediction.uncertainty, self.u_trig);
            for (mean, std) in prediction
                .mean
                .iter()
                .zip(&prediction.std)
                .step_by(ELLIPSE_STRIDE)
            {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ellipse(plane, mean, std),
                        color.mix(0.35),
                    )))
                    .map_err(draw_error)?;
            }
            let series = chart
                .draw_series(LineSeries::new(
                    prediction.mean.iter().map(|p| plane.project(p)),
                    color.stroke_width(2),
                ))
                .map_err(draw_error)?;
            let confident = prediction.uncertainty < self.u_trig;
            let (unlabelled, relation) = if confident {
                (&mut legend_confident, "<")
            } else {
                (&mut legend_uncertain, "≥")
            };
            if *unlabelled {
                *unlabelled = false;
                series
                    .label(format!(
                        "prediction, u {relation} {:.0} cm (±1σ)",
                        self.u_trig * 100.0
                    ))
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
        }
        let mut labelled: Vec<&str> = Vec::new();
        for (path, color, label) in &self.paths {
            let series = chart
                .draw_series(LineSeries::new(
                    path.iter().map(|p| plane.project(p)),
                    color.stroke_width(2),
                ))
                .map_err(draw_error)?;
            if !labelled.contains(label) {
                labelled.push(label);
                let color = *color;
                series.label(*label).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                });
            }
        }
        for (target, color) in &self.targets {
            let at = plane.project(&target.position);
            chart
                .draw_series(std::iter::once(Cross::new(at, 5, color.stroke_width(2))))
                .map_err(draw_error)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        Ok(())
    }
}

pub(super) fn extent_of<'a>(
    plane: Plane,
    paths: impl IntoIterator<Item = &'a Vec<Point3>>,
) -> Vec<(f64, f64)> {
    paths
        .into_iter()
        .flatten()
        .map(|p| plane.project(p))
        .collect()
}

pub(super) fn prediction_extent(plane: Plane, prediction: &Prediction) -> Vec<(f64, f64)> {
    prediction
        .mean
        .iter()
        .zip(&prediction.std)
        .flat_map(|(m, s)| {
            let (cx, cy) = plane.project(m);
            let (rx, ry) = plane.project(s);
            [(cx - rx, cy - ry), (cx + rx, cy + ry)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_goes_to_the_corner_without_data() {
        let corner =
            |points: &[(f64, f64)]| emptiest_corner(points.iter().copied(), (0.0, 1.0), (0.0, 1.0));
        // A line rising from the lower left: the upper left is free.
        let rising: Vec<(f64, f64)> = (0..=10).map(|k| (0.1 * k as f64, 0.1 * k as f64)).collect();
        assert!(matches!(corner(&rising), SeriesLabelPosition::UpperLeft));
        // A line starting high on the left and falling: the upper left is taken.
        let falling: Vec<(f64, f64)> = rising.iter().map(|&(x, y)| (x, 1.0 - y)).collect();
        assert!(matches!(corner(&falling), SeriesLabelPosition::UpperRight));
        // Flat along the top: a lower corner.
        let top: Vec<(f64, f64)> = (0..=10).map(|k| (0.1 * k as f64, 0.95)).collect();
        assert!(matches!(corner(&top), SeriesLabelPosition::LowerLeft));
    }

    #[test]
    fn equal_aspect_ranges_contain_the_points_at_one_scale() {
        let points = [(0.0, 0.0), (1.0, 0.2)];
        let (x, y) = equal_aspect_ranges(points, (400, 200));
        assert!(x.start < 0.0 && x.end > 1.0);
        assert!(y.start < 0.0 && y.end > 0.2);
        let x_scale = (x.end - x.start) / 400.0;
        let y_scale = (y.end - y.start) / 200.0;
        assert!((x_scale - y_scale).abs() < 1e-12);
    }

    #[test]
    fn ellipse_has_the_projected_radii() {
        let points = ellipse(Plane::Xz, &[1.0, 2.0, 3.0], &[0.1, 0.5, 0.2]);
        let x_max = points.iter().map(|p| p.0).fold(f64::MIN, f64::max);
        let y_min = points.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert!((x_max - 1.1).abs() < 1e-12);
        assert!((y_min - 2.8).abs() < 1e-9);
    }
}
