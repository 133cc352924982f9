//! What the learner reports to a master besides the call status: refused commands and
//! rejected demonstrations.
//!
//! A co-simulation master acts on return statuses, and in FMI 2.0 (§2.1.3, §4.2.3)
//! `fmi2Discard` from `fmi2DoStep` means that only part of the step was computed,
//! while `fmi2Warning` is treated as a failure by some engines. A refused command
//! still completes the step (the arm is held), so `fmi2DoStep` answers `fmi2OK` and
//! the learner reports what happened through two Integer outputs: `event`, the code
//! of the latest event (0 before the first), and `event_count`, which rises by one
//! with every event. Each event is also logged (status `fmi2Warning`, category
//! `logStatusWarning`) with the details.
//!
//! This table is the one list of codes: the learner raises them, and the
//! modelDescription.xml, the FMU's documentation and the README are written from it.
//! A new event gets a new variant and a new row in [`Event::ALL`]; codes are never
//! reused.

/// `event` before the first event.
pub const NO_EVENT: i32 = 0;

/// An event a master can read from the `event` output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Rising edge of `execute`: no joint posture reaches the goal pose.
    GoalOutOfReach,
    /// Rising edge of `execute`: the goal quaternion is (nearly) zero.
    InvalidGoalOrientation,
    /// Rising edge of `execute` while `teach` is high.
    ExecuteWhileTeaching,
    /// Rising edge of `execute`: no DMP could be fitted on the GP mean.
    MovementNotGenerated,
    /// Falling edge of `teach`: fewer than two samples were recorded.
    DemonstrationTooShort,
    /// Falling edge of `teach`: the hand did not move far enough.
    DemonstrationNotMoving,
    /// Falling edge of `teach`: a recorded sample is not finite.
    DemonstrationNonFinite,
    /// Falling edge of `teach`: the GPs could not take the demonstration.
    DemonstrationNotAdded,
    /// A demonstration was added in memory but `library_path` could not be written.
    LibrarySaveFailed,
    /// The tracking IK missed the Cartesian reference during a movement.
    IkNotConverged,
    /// `q_meas` is beyond a joint limit by more than the tolerance: not recorded, or
    /// execute refused.
    JointsOutOfLimits,
}

impl Event {
    /// Every event, in code order.
    pub const ALL: [Event; 11] = [
        Event::GoalOutOfReach,
        Event::InvalidGoalOrientation,
        Event::ExecuteWhileTeaching,
        Event::MovementNotGenerated,
        Event::DemonstrationTooShort,
        Event::DemonstrationNotMoving,
        Event::DemonstrationNonFinite,
        Event::DemonstrationNotAdded,
        Event::LibrarySaveFailed,
        Event::IkNotConverged,
        Event::JointsOutOfLimits,
    ];

    /// The value of the `event` output.
    pub fn code(self) -> i32 {
        match self {
            Event::GoalOutOfReach => 1,
            Event::InvalidGoalOrientation => 2,
            Event::ExecuteWhileTeaching => 3,
            Event::MovementNotGenerated => 4,
            Event::DemonstrationTooShort => 5,
            Event::DemonstrationNotMoving => 6,
            Event::DemonstrationNonFinite => 7,
            Event::DemonstrationNotAdded => 8,
            Event::LibrarySaveFailed => 9,
            Event::IkNotConverged => 10,
            Event::JointsOutOfLimits => 11,
        }
    }

    /// A short identifier, used in log lines and the documentation.
    pub fn name(self) -> &'static str {
        match self {
            Event::GoalOutOfReach => "goal_out_of_reach",
            Event::InvalidGoalOrientation => "invalid_goal_orientation",
            Event::ExecuteWhileTeaching => "execute_while_teaching",
            Event::MovementNotGenerated => "movement_not_generated",
            Event::DemonstrationTooShort => "demonstration_too_short",
            Event::DemonstrationNotMoving => "demonstration_not_moving",
            Event::DemonstrationNonFinite => "demonstration_non_finite",
            Event::DemonstrationNotAdded => "demonstration_not_added",
            Event::LibrarySaveFailed => "library_save_failed",
            Event::IkNotConverged => "ik_not_converged",
            Event::JointsOutOfLimits => "joints_out_of_limits",
        }
    }

    /// What happened and what the learner did about it.
    pub fn description(self) -> &'static str {
        match self {
            Event::GoalOutOfReach => {
                "execute refused: no joint posture reaches the goal pose; the arm is held"
            }
            Event::InvalidGoalOrientation => {
                "execute refused: the goal quaternion is not a rotation (norm below 1e-6, or so large it overflows); the arm is held"
            }
            Event::ExecuteWhileTeaching => "execute ignored: teach is high",
            Event::MovementNotGenerated => {
                "execute refused: no DMP could be fitted on the GP mean; the arm is held"
            }
            Event::DemonstrationTooShort => {
                "demonstration rejected: fewer than 2 samples were recorded while teach was high"
            }
            Event::DemonstrationNotMoving => {
                "demonstration rejected: the hand moved less than the minimum path length"
            }
            Event::DemonstrationNonFinite => {
                "demonstration rejected: a recorded hand pose is not finite"
            }
            Event::DemonstrationNotAdded => {
                "demonstration rejected: the recording or the GPs refused it (see the log)"
            }
            Event::LibrarySaveFailed => {
                "the demonstration was added in memory, but library_path could not be written"
            }
            Event::IkNotConverged => {
                "the tracking IK did not reach the Cartesian reference (once per movement)"
            }
            Event::JointsOutOfLimits => {
                "q_meas is beyond a joint limit by more than 0.05 rad: while teaching the demonstration is rejected, on execute the movement is refused; the arm is held"
            }
        }
    }

    /// The event of a code, if it is one.
    pub fn from_code(code: i32) -> Option<Event> {
        Event::ALL.into_iter().find(|e| e.code() == code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn codes_and_names_are_unique_positive_and_in_order() {
        let codes: Vec<i32> = Event::ALL.iter().map(|e| e.code()).collect();
        assert!(codes.windows(2).all(|w| w[0] < w[1]), "{codes:?}");
        assert!(codes.iter().all(|c| *c > NO_EVENT));
        let names: HashSet<_> = Event::ALL.iter().map(|e| e.name()).collect();
        assert_eq!(names.len(), Event::ALL.len());
        for event in Event::ALL {
            assert_eq!(Event::from_code(event.code()), Some(event));
        }
        assert_eq!(Event::from_code(NO_EVENT), None);
    }
}
