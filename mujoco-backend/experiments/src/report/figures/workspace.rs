//! The figures drawn in the workspace: Fig. 7 (the table scene, Sec. 4.2) and Fig. 8
//! (coverage with hull volumes, Sec. 4.3).

use super::plot::*;
use super::*;

/// Fig. 7: demonstrations and generalisations around the table and pole, in a side
/// and a top view, with the executed paths.
pub(super) struct ContextualFigure<'a> {
    pub(super) contextual: &'a ContextualResult,
}

impl Figure for ContextualFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 620)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let c = self.contextual;
        let uncertain = c
            .predictions
            .iter()
            .filter(|p| p.uncertainty >= c.u_trig)
            .count();
        let root = root
            .titled(
                &format!(
                    "Fig. 7 — {} demonstrations (black), generalisations to {} test blocks: {uncertain} uncertain (red)",
                    c.demonstrations.len(),
                    c.tests.len()
                ),
                (FONT, 20),
            )
            .map_err(draw_error)?;
        let panels = root.split_evenly((1, 2));
        for (plane, area) in [Plane::Xz, Plane::Xy].into_iter().zip(&panels) {
            let mut extent = extent_of(plane, &c.demonstrations);
            for prediction in &c.predictions {
                extent.extend(prediction_extent(plane, prediction));
            }
            for obstacle in &c.obstacles {
                for sign in [-1.0, 1.0] {
                    let corner =
                        [0, 1, 2].map(|a| obstacle.center[a] + sign * obstacle.half_size[a]);
                    extent.push(plane.project(&corner));
                }
            }
            let panel = WorkspacePanel {
                title: plane.name().to_owned(),
                plane,
                demonstrations: c.demonstrations.iter().collect(),
                predictions: c.predictions.iter().collect(),
                paths: c
                    .executions
                    .iter()
                    .map(|e| (&e.executed, EXECUTED, "executed in MuJoCo"))
                    .collect(),
                targets: c
                    .training
                    .iter()
                    .map(|t| (t, DEMONSTRATION))
                    .chain(
                        c.tests
                            .iter()
                            .zip(&c.predictions)
                            .map(|(t, p)| (t, uncertainty_color(p.uncertainty, c.u_trig))),
                    )
                    .collect(),
                obstacles: &c.obstacles,
                u_trig: c.u_trig,
                extent: &extent,
            };
            panel.draw(area)?;
        }
        Ok(())
    }
}

/// Fig. 8: initial demonstrations, confident generalisations and added
/// demonstrations, in a top and a side view, with their hull volumes.
pub(super) struct CoverageFigure<'a> {
    pub(super) coverage: &'a CoverageResult,
    pub(super) volumes: CoverageVolumes,
}

impl Figure for CoverageFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1500, 1000)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let c = self.coverage;
        let generalised: Vec<&Vec<Point3>> = c.generalised().map(|g| &g.path).collect();
        let added: Vec<&Vec<Point3>> = c.added().map(|g| &g.path).collect();
        let root = root
            .titled(
                &format!(
                    "Fig. 8 — coverage on demand: {} new goals, {} executed with confidence, {} demonstrations requested",
                    c.goals.len(),
                    generalised.len(),
                    added.len()
                ),
                (FONT, 22),
            )
            .map_err(draw_error)?;
        let areas = root.split_evenly((2, 3));
        let v = self.volumes;
        let columns: [(String, Vec<&Vec<Point3>>, RGBColor, &'static str); 3] = [
            (
                format!(
                    "(a) initial: {} demos, hull {:.3} m³",
                    c.initial.len(),
                    v.initial_m3
                ),
                c.initial.iter().collect(),
                DEMONSTRATION,
                "initial demonstration",
            ),
            (
                format!(
                    "(b) generalised: {}, hull {:.3} m³",
                    generalised.len(),
                    v.generalised_m3
                ),
                generalised,
                CONFIDENT,
                "confident generalisation",
            ),
            (
                format!(
                    "(c) added: {} demos, hull {:.3} m³",
                    added.len(),
                    v.added_m3
                ),
                added,
                UNCERTAIN,
                "requested demonstration",
            ),
        ];
        for (row, plane) in [Plane::Xy, Plane::Xz].into_iter().enumerate() {
            let extent = extent_of(
                plane,
                c.initial.iter().chain(c.goals.iter().map(|g| &g.path)),
            );
            for (column, (title, paths, color, label)) in columns.iter().enumerate() {
                let panel = WorkspacePanel {
                    title: format!("{title} — {}", plane.name()),
                    plane,
                    demonstrations: Vec::new(),
                    predictions: Vec::new(),
                    paths: paths.iter().map(|p| (*p, *color, *label)).collect(),
                    targets: Vec::new(),
                    obstacles: &[],
                    u_trig: c.u_trig,
                    extent: &extent,
                };
                panel.draw(&areas[row * 3 + column])?;
            }
        }
        Ok(())
    }
}
