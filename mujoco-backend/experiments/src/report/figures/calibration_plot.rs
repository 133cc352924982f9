//! The calibration plot the paper does not have: true error against u for every
//! generalised trajectory, per model variant, the truth being the noise-free
//! demonstration's recording (what the learner predicts).

use super::plot::*;
use super::*;

/// True error against u for every generalised trajectory, per model variant.
pub(super) struct CalibrationFigure<'a> {
    pub(super) pairs: &'a [CalibrationPair],
    pub(super) u_trig: f64,
}

impl Figure for CalibrationFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (820, 760)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let limit = self
            .pairs
            .iter()
            .flat_map(|p| [p.uncertainty, p.recorded_error])
            .fold(self.u_trig, f64::max)
            * 1.08;
        let layout = ChartLayout {
            caption_size: 20,
            margin: 15,
            x_label_area: 50,
            y_label_area: 65,
        };
        let mut chart = chart_on(
            root,
            "Calibration — true error against predicted uncertainty",
            layout,
            0.0..limit,
            0.0..limit,
        )?;
        let look = MeshLook {
            x_desc: "uncertainty u, Eq. 5 (m)",
            y_desc: "true error vs. noise-free recording (m)",
            grid: LIGHT_GRID.into(),
            label_size: 13,
            desc_size: 15,
        };
        mesh(&mut chart, look).draw().map_err(draw_error)?;
        let grey = RGBColor(110, 110, 110);
        chart
            .draw_series(LineSeries::new(
                [(0.0, 0.0), (limit, limit)],
                grey.stroke_width(1),
            ))
            .map_err(draw_error)?
            .label("error = u")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(1)));
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, 0.0), (limit, limit * CALIBRATED_RATIO)],
                3,
                3,
                grey.stroke_width(2),
            ))
            .map_err(draw_error)?
            .label(format!(
                "calibrated Gaussian: error = {CALIBRATED_RATIO:.2}·u"
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(2)));
        for line in [
            [(self.u_trig, 0.0), (self.u_trig, limit)],
            [(0.0, self.u_trig), (limit, self.u_trig)],
        ] {
            let series = chart
                .draw_series(DashedLineSeries::new(line, 8, 5, BLACK.stroke_width(2)))
                .map_err(draw_error)?;
            if line[0].0 > 0.0 {
                series
                    .label(format!(
                        "u_trig = {:.0} cm (on u and on error)",
                        self.u_trig * 100.0
                    ))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2))
                    });
            }
        }
        let mut models: Vec<&str> = Vec::new();
        for pair in self.pairs {
            if !models.contains(&pair.model.as_str()) {
                models.push(&pair.model);
            }
        }
        for (index, model) in models.iter().enumerate() {
            let color = SERIES[index % SERIES.len()];
            let members: Vec<&CalibrationPair> =
                self.pairs.iter().filter(|p| p.model == *model).collect();
            let beyond = members
                .iter()
                .filter(|p| p.confident && p.recorded_error > self.u_trig)
                .count();
            let confident = members.iter().filter(|p| p.confident).count();
            chart
                .draw_series(members.iter().map(|p| {
                    Circle::new(
                        (p.uncertainty, p.recorded_error),
                        4,
                        color.mix(0.7).filled(),
                    )
                }))
                .map_err(draw_error)?
                .label(format!(
                    "{model}: {} trajectories, {beyond}/{confident} confident ones off by > u_trig",
                    members.len()
                ))
                .legend(move |(x, y)| Circle::new((x + 9, y), 4, color.filled()));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        Ok(())
    }
}
