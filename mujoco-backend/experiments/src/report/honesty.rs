//! The headline calibration numbers, built so that they cannot flatter:
//!
//! - only *confident* predictions of targets *never demonstrated* in that run count
//!   (the ones the robot would execute without asking);
//! - one prediction per (seed, run, target): the last confident one, made with the
//!   most demonstrations (in E1 the one the robot executes at the end of the run), so
//!   a target that stays confident for many steps is not counted many times;
//! - per-step coverage: the share of (step, axis) errors within the central intervals
//!   that hold a Gaussian's 1σ and 2σ probability (68.3 %, 95.4 %) under the
//!   predictive distribution actually used (Student-t for the marginalised amplitudes,
//!   `gpdmp_core::gp::PredictiveShape`);
//! - against both truths ([`Truth`]): the noise-free demonstration's recording, which
//!   the learner predicts and the targets are read against, and the intended path,
//!   with the gap between the two beside them;
//! - each experiment on its own, and 95 % intervals from a percentile bootstrap over
//!   seeds (runs of one seed share a teacher and are not independent of each other's
//!   errors; seeds are);
//! - split by part of the path and, where the targets are the scene's, by target, so
//!   that a pooled number cannot hide one part or one target that is off.

use serde::{Deserialize, Serialize};

use super::data::{CalibrationPair, Truth, TruthErrors};
use crate::stats::{Interval, bootstrap, quantile};

/// The headline calibration of one experiment and model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Headline {
    pub experiment: String,
    pub model: String,
    /// Confident, never-demonstrated predictions before keeping one per target.
    pub confident_predictions: usize,
    /// One per (seed, run, target): the trajectories every number below is about.
    pub trajectories: usize,
    /// Distinct seeds, the bootstrap's units.
    pub seeds: usize,
    /// Against the noise-free demonstration's recording, the quantity the learner
    /// predicts: the one the targets are read against.
    pub recorded: TruthHeadline,
    /// Against the teacher's intended path.
    pub intended: TruthHeadline,
    /// The gap between the two truths over these trajectories (the teaching interface's
    /// own error: how the arm follows the teacher): the mean of their mean summed axis
    /// distance per step (m).
    pub recording_gap_mean: f64,
    /// The same gap's largest summed axis distance of any step (m).
    pub recording_gap_max: f64,
    /// Coverage against the recording by part of the path: each quarter of the
    /// steps, then each axis ([`PART_NAMES`]).
    pub parts: Vec<PartCoverage>,
    /// Coverage against the recording by target, in order of name, for the
    /// experiments whose targets are the scene's ([`PER_TARGET_EXPERIMENTS`]); empty
    /// for the others.
    #[serde(default)]
    pub targets: Vec<TargetCoverage>,
}

/// The experiments whose targets are the same places at every seed (E1's objects,
/// E2's test blocks), so that their coverage per target means something. E3 draws
/// its goals anew at every seed: its "goal 3" is another place at every seed.
pub const PER_TARGET_EXPERIMENTS: [&str; 2] = ["E1", "E2"];

/// The coverage of one target's trajectories against the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetCoverage {
    pub target: String,
    /// Its trajectories, one per (seed, run) in which it was confident and never
    /// demonstrated.
    pub trajectories: usize,
    pub coverage_1sigma: Interval,
    pub coverage_2sigma: Interval,
}

/// The parts of [`Headline::parts`], in order.
pub const PART_NAMES: [&str; 7] = [
    "steps, 1st quarter (from the start)",
    "steps, 2nd quarter",
    "steps, 3rd quarter",
    "steps, 4th quarter (onto the goal)",
    "x",
    "y",
    "z",
];

/// The coverage of one part of the path against the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartCoverage {
    pub part: String,
    pub coverage_1sigma: Interval,
    pub coverage_2sigma: Interval,
}

impl Headline {
    /// The numbers against `truth`.
    pub fn against(&self, truth: Truth) -> &TruthHeadline {
        match truth {
            Truth::Recorded => &self.recorded,
            Truth::Intended => &self.intended,
        }
    }
}

/// The headline numbers against one truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthHeadline {
    /// Raw true error / u (time base of the learner).
    pub ratio_median: Interval,
    pub ratio_p90: Interval,
    /// Time-aligned (arc-length) true error / u.
    pub aligned_ratio_median: Interval,
    /// Share of (step, axis) errors within the predictive 1σ- and 2σ-probability
    /// intervals (calibrated: 0.683 and 0.954).
    pub coverage_1sigma: Interval,
    pub coverage_2sigma: Interval,
    /// Trajectories whose raw true error exceeds u_trig.
    pub beyond_threshold: usize,
    /// The largest raw true error (m) and its u.
    pub largest_error: f64,
    pub largest_error_u: f64,
}

/// The pairs a headline is about: confident, one per (seed, run, target), the one
/// with the most demonstrations.
pub fn one_per_target<'a>(
    pairs: impl IntoIterator<Item = &'a CalibrationPair>,
) -> Vec<&'a CalibrationPair> {
    let mut kept: Vec<&CalibrationPair> = Vec::new();
    for pair in pairs.into_iter().filter(|p| p.confident) {
        let same = |k: &&CalibrationPair| {
            k.experiment == pair.experiment
                && k.model == pair.model
                && k.seed == pair.seed
                && k.run == pair.run
                && k.target == pair.target
        };
        match kept.iter_mut().find(|k| same(k)) {
            Some(slot) if slot.demonstrations <= pair.demonstrations => *slot = pair,
            Some(_) => {}
            None => kept.push(pair),
        }
    }
    kept
}

/// One headline per (experiment, model) with confident predictions, in order of
/// appearance; `None` for the experiments where nothing was confident.
pub fn headlines(pairs: &[CalibrationPair], u_trig: f64) -> Vec<Headline> {
    let mut groups: Vec<(&str, &str)> = Vec::new();
    for p in pairs {
        if !groups.contains(&(p.experiment.as_str(), p.model.as_str())) {
            groups.push((&p.experiment, &p.model));
        }
    }
    groups
        .into_iter()
        .filter_map(|(experiment, model)| {
            let group: Vec<&CalibrationPair> = pairs
                .iter()
                .filter(|p| p.experiment == experiment && p.model == model)
                .collect();
            headline(experiment, model, &group, u_trig)
        })
        .collect()
}

fn headline(
    experiment: &str,
    model: &str,
    group: &[&CalibrationPair],
    u_trig: f64,
) -> Option<Headline> {
    let confident_predictions = group.iter().filter(|p| p.confident).count();
    let kept = one_per_target(group.iter().copied());
    if kept.is_empty() {
        return None;
    }
    let mut seeds: Vec<u64> = kept.iter().map(|p| p.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let clusters: Vec<Vec<&CalibrationPair>> = seeds
        .iter()
        .map(|s| kept.iter().copied().filter(|p| p.seed == *s).collect())
        .collect();
    let against = |truth: Truth| {
        let errors = |p: &CalibrationPair| p.against(truth);
        let largest = kept
            .iter()
            .max_by(|a, b| errors(a).error.total_cmp(&errors(b).error))
            .expect("kept is not empty");
        let ratios = |p: &&CalibrationPair| errors(p).error / p.uncertainty;
        let aligned = |p: &&CalibrationPair| errors(p).aligned_error / p.uncertainty;
        TruthHeadline {
            ratio_median: bootstrap(&clusters, |s| quantile_of(s, ratios, 0.5)),
            ratio_p90: bootstrap(&clusters, |s| quantile_of(s, ratios, 0.9)),
            aligned_ratio_median: bootstrap(&clusters, |s| quantile_of(s, aligned, 0.5)),
            coverage_1sigma: coverage(&clusters, truth, |e| e.within_1sigma),
            coverage_2sigma: coverage(&clusters, truth, |e| e.within_2sigma),
            beyond_threshold: kept.iter().filter(|p| errors(p).error > u_trig).count(),
            largest_error: errors(largest).error,
            largest_error_u: largest.uncertainty,
        }
    };
    Some(Headline {
        experiment: experiment.to_owned(),
        model: model.to_owned(),
        confident_predictions,
        trajectories: kept.len(),
        seeds: seeds.len(),
        recorded: against(Truth::Recorded),
        intended: against(Truth::Intended),
        recording_gap_mean: kept.iter().map(|p| p.recording_gap_mean).sum::<f64>()
            / kept.len() as f64,
        recording_gap_max: kept.iter().map(|p| p.recording_gap_max).fold(0.0, f64::max),
        parts: part_coverages(&clusters),
        targets: if PER_TARGET_EXPERIMENTS.contains(&experiment) {
            target_coverages(&clusters)
        } else {
            Vec::new()
        },
    })
}

/// [`Headline::targets`]: each target's coverage, bootstrapped over the seeds at which
/// it has a trajectory.
fn target_coverages(clusters: &[Vec<&CalibrationPair>]) -> Vec<TargetCoverage> {
    let mut names: Vec<&str> = clusters
        .iter()
        .flatten()
        .map(|p| p.target.as_str())
        .collect();
    names.sort_unstable();
    names.dedup();
    names
        .into_iter()
        .map(|target| {
            let own: Vec<Vec<&CalibrationPair>> = clusters
                .iter()
                .map(|c| c.iter().copied().filter(|p| p.target == target).collect())
                .filter(|c: &Vec<&CalibrationPair>| !c.is_empty())
                .collect();
            TargetCoverage {
                target: target.to_owned(),
                trajectories: own.iter().map(Vec::len).sum(),
                coverage_1sigma: coverage(&own, Truth::Recorded, |e| e.within_1sigma),
                coverage_2sigma: coverage(&own, Truth::Recorded, |e| e.within_2sigma),
            }
        })
        .collect()
}

/// The share of the (step, axis) errors against `truth` that `within` counts inside a
/// predictive interval, bootstrapped over the clusters (seeds).
fn coverage(
    clusters: &[Vec<&CalibrationPair>],
    truth: Truth,
    within: fn(&TruthErrors) -> usize,
) -> Interval {
    bootstrap(clusters, |s| {
        share(s, |p| within(&p.against(truth)), |p| p.components)
    })
}

/// [`Headline::parts`]: per quarter of the path and per axis, bootstrapped over seeds.
fn part_coverages(clusters: &[Vec<&CalibrationPair>]) -> Vec<PartCoverage> {
    // Each pair's hits and totals per part once, not again in every resample:
    // [hits at 1σ, hits at 2σ, total] for each part.
    let counts: Vec<Vec<[[usize; 3]; 7]>> = clusters
        .iter()
        .map(|cluster| {
            cluster
                .iter()
                .map(|p| {
                    let (hits, totals) = (p.recorded_hits().parts(), p.part_components());
                    std::array::from_fn(|k| [hits[k][0], hits[k][1], totals[k]])
                })
                .collect()
        })
        .collect();
    PART_NAMES
        .iter()
        .enumerate()
        .map(|(part, name)| {
            let at =
                |level: usize| bootstrap(&counts, |s| share(s, |c| c[part][level], |c| c[part][2]));
            PartCoverage {
                part: (*name).to_owned(),
                coverage_1sigma: at(0),
                coverage_2sigma: at(1),
            }
        })
        .collect()
}

fn quantile_of(
    pairs: &[&CalibrationPair],
    value: impl Fn(&&CalibrationPair) -> f64,
    q: f64,
) -> f64 {
    let mut values: Vec<f64> = pairs.iter().map(value).collect();
    values.sort_by(f64::total_cmp);
    quantile(&values, q)
}

/// Share of the (step, axis) errors of `items` that `total` counts within the interval
/// that `hits` counts.
fn share<T>(items: &[T], hits: impl Fn(&T) -> usize, total: impl Fn(&T) -> usize) -> f64 {
    let hits: usize = items.iter().map(&hits).sum();
    let total: usize = items.iter().map(&total).sum();
    if total == 0 {
        return f64::NAN;
    }
    hits as f64 / total as f64
}

/// How a coverage compares with its calibrated value, within `tolerance` (the
/// issue's target: ±5 points).
pub fn coverage_reading(coverage: f64, calibrated: f64, tolerance: f64) -> &'static str {
    if coverage < calibrated - tolerance {
        "overconfident"
    } else if coverage > calibrated + tolerance {
        "underconfident"
    } else {
        "calibrated"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(seed: u64, target: &str, demos: usize, u: f64, error: f64) -> CalibrationPair {
        CalibrationPair {
            experiment: "E1".into(),
            model: "m".into(),
            seed,
            target: target.into(),
            demonstrations: demos,
            uncertainty: u,
            recorded_error: error,
            recorded_aligned_error: error / 2.0,
            recorded_within_1sigma: 68,
            recorded_within_2sigma: 95,
            intended_error: error + 0.01,
            intended_aligned_error: error / 2.0 + 0.01,
            intended_within_1sigma: 50,
            intended_within_2sigma: 80,
            confident: u < 0.09,
            components: 100,
            recording_gap_mean: 0.01,
            recording_gap_max: 0.002 * demos as f64,
            ..CalibrationPair::default()
        }
    }

    #[test]
    fn only_the_last_confident_prediction_of_each_target_counts() {
        let pairs = [
            pair(1, "a", 1, 0.05, 0.01),
            pair(1, "a", 3, 0.04, 0.03),
            pair(1, "a", 2, 0.04, 0.02),
            pair(1, "b", 1, 0.20, 0.30), // not confident
            pair(2, "a", 1, 0.05, 0.05),
        ];
        let kept = one_per_target(&pairs);
        assert_eq!(kept.len(), 2);
        assert_eq!(kept[0].demonstrations, 3);
        let h = &headlines(&pairs, 0.09)[0];
        assert_eq!(
            (h.confident_predictions, h.trajectories, h.seeds),
            (4, 2, 2)
        );
        // Ratios 0.75 and 1.0: median 0.875.
        let r = &h.recorded;
        assert!((r.ratio_median.estimate - 0.875).abs() < 1e-12);
        assert!((r.aligned_ratio_median.estimate - 0.4375).abs() < 1e-12);
        assert!((r.coverage_1sigma.estimate - 0.68).abs() < 1e-12);
        assert_eq!(r.beyond_threshold, 0);
        assert_eq!(r.largest_error, 0.05);
        // Against the intended path: errors 0.04 and 0.06 at u 0.04 and 0.05.
        let i = &h.intended;
        assert!((i.ratio_median.estimate - 1.1).abs() < 1e-12);
        assert!((i.coverage_1sigma.estimate - 0.50).abs() < 1e-12);
        assert!((i.coverage_2sigma.estimate - 0.80).abs() < 1e-12);
        assert!((i.largest_error - 0.06).abs() < 1e-12);
        // The gap over the kept trajectories (3 and 1 demonstrations).
        assert!((h.recording_gap_mean - 0.01).abs() < 1e-12);
        assert!((h.recording_gap_max - 0.006).abs() < 1e-12);
    }

    #[test]
    fn parts_split_the_coverage_by_quarter_of_the_path_and_by_axis() {
        // N = 100 steps: 75 (step, axis) errors per quarter, 100 per axis.
        let hits = super::super::calibration::IntervalHits {
            total: [150, 240],
            quarters: [[0, 30], [15, 60], [60, 75], [75, 75]],
            axes: [[20, 60], [100, 100], [30, 80]],
        };
        let mut pairs = [pair(1, "a", 2, 0.05, 0.01), pair(2, "a", 2, 0.05, 0.01)];
        for p in &mut pairs {
            p.components = 300;
            p.set_recorded_hits(&hits);
            assert_eq!(p.recorded_hits(), hits);
            assert_eq!(p.part_components(), [75, 75, 75, 75, 100, 100, 100]);
        }
        let h = &headlines(&pairs, 0.09)[0];
        let names: Vec<&str> = h.parts.iter().map(|p| p.part.as_str()).collect();
        assert_eq!(names, PART_NAMES);
        let estimates: Vec<[f64; 2]> = h
            .parts
            .iter()
            .map(|p| [p.coverage_1sigma.estimate, p.coverage_2sigma.estimate])
            .collect();
        let expected = [
            [0.0, 0.4],
            [0.2, 0.8],
            [0.8, 1.0],
            [1.0, 1.0],
            [0.2, 0.6],
            [1.0, 1.0],
            [0.3, 0.8],
        ];
        for (got, want) in estimates.iter().zip(expected) {
            assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
        }
        // The parts add up to the total.
        assert!((h.recorded.coverage_1sigma.estimate - 0.5).abs() < 1e-12);
    }

    #[test]
    fn targets_split_the_coverage_where_they_are_the_scenes() {
        let mut off = pair(1, "b", 2, 0.05, 0.02);
        (off.recorded_within_1sigma, off.recorded_within_2sigma) = (30, 60);
        let pairs = [
            pair(2, "a", 1, 0.05, 0.01),
            pair(1, "a", 1, 0.05, 0.01),
            off.clone(),
        ];
        let h = &headlines(&pairs, 0.09)[0];
        let rows: Vec<(&str, usize, f64, f64)> = h
            .targets
            .iter()
            .map(|t| {
                let (c1, c2) = (t.coverage_1sigma, t.coverage_2sigma);
                (t.target.as_str(), t.trajectories, c1.estimate, c2.estimate)
            })
            .collect();
        assert_eq!(rows, [("a", 2, 0.68, 0.95), ("b", 1, 0.30, 0.60)]);
        // "b" has one seed: its interval is that seed's share.
        assert_eq!(h.targets[1].coverage_2sigma.low, 0.60);
        // The pooled coverage is the targets' together.
        assert!((h.recorded.coverage_1sigma.estimate - (68.0 * 2.0 + 30.0) / 300.0).abs() < 1e-12);
        // E3's goals are other places at every seed: no rows.
        let e3: Vec<_> = pairs
            .iter()
            .cloned()
            .map(|p| CalibrationPair {
                experiment: "E3".into(),
                ..p
            })
            .collect();
        assert!(headlines(&e3, 0.09)[0].targets.is_empty());
    }

    #[test]
    fn intervals_contain_the_estimate_and_widen_with_spread_between_seeds() {
        let even: Vec<_> = (0..10).map(|s| pair(s, "a", 1, 0.05, 0.04)).collect();
        let h = &headlines(&even, 0.09)[0].recorded;
        assert_eq!(h.ratio_median.low, h.ratio_median.high);
        let spread: Vec<_> = (0..10)
            .map(|s| pair(s, "a", 1, 0.05, 0.005 * (s + 1) as f64))
            .collect();
        let h = &headlines(&spread, 0.09)[0].recorded;
        let r = h.ratio_median;
        assert!(r.low < r.estimate && r.estimate < r.high, "{r:?}");
        assert_eq!(h.beyond_threshold, 0);
    }

    #[test]
    fn nothing_confident_gives_no_headline() {
        assert!(headlines(&[pair(1, "a", 1, 0.2, 0.1)], 0.09).is_empty());
    }

    #[test]
    fn readings_follow_the_stated_tolerance() {
        assert_eq!(coverage_reading(0.61, 0.683, 0.05), "overconfident");
        assert_eq!(coverage_reading(0.70, 0.683, 0.05), "calibrated");
        assert_eq!(coverage_reading(0.80, 0.683, 0.05), "underconfident");
    }
}
