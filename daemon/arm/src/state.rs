//! What an arm reports every tick, whichever backend drives it.

use bilbo_trajectory::{Joints, Violation};
use franka::ERROR_NAMES;

/// The error name of the lost-packet rule (`docs/fci.md`, "Timing: the robot's clock").
pub const COMMUNICATION_CONSTRAINTS_VIOLATION: &str = "communication_constraints_violation";

/// What the arm is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmMode {
    /// Holding still, ready for a motion (FCI `Idle`).
    Idle,
    /// A joint-position motion is running: the arm expects a command every tick (FCI `Move`).
    Moving,
    /// A reflex stopped the arm; it holds still until recovered (FCI `Reflex`).
    Error,
    /// The robot cannot take a motion for a reason outside this driver: user stop pressed,
    /// guiding mode, recovery in progress (FCI `UserStopped`, `Guiding`, ...). Never the sim's.
    Unavailable,
}

impl ArmMode {
    /// A stable name for messages and records.
    pub fn name(self) -> &'static str {
        match self {
            ArmMode::Idle => "idle",
            ArmMode::Moving => "moving",
            ArmMode::Error => "error",
            ArmMode::Unavailable => "unavailable",
        }
    }
}

/// The set of Franka error flags, by the names and wire order of libfranka's 41 flags
/// (`franka::ERROR_NAMES`), as one `u64` so that the state stays `Copy`-cheap and allocation
/// free.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ErrorFlags(u64);

impl ErrorFlags {
    /// No flag set.
    pub const NONE: ErrorFlags = ErrorFlags(0);

    /// The raw bits (bit i = `franka::ERROR_NAMES[i]`).
    pub fn bits(self) -> u64 {
        self.0
    }

    /// From raw bits (bit i = `franka::ERROR_NAMES[i]`; bits past the 41 flags are dropped).
    pub fn from_bits(bits: u64) -> ErrorFlags {
        ErrorFlags(bits & ((1u64 << franka::errors::ERROR_COUNT) - 1))
    }

    /// Whether any flag is set.
    pub fn any(self) -> bool {
        self.0 != 0
    }

    /// Sets the flag called `name`; `false` if no libfranka flag has that name.
    pub fn set(&mut self, name: &str) -> bool {
        match ERROR_NAMES.iter().position(|n| *n == name) {
            Some(i) => {
                self.0 |= 1 << i;
                true
            }
            None => false,
        }
    }

    /// Whether the flag called `name` is set (unknown names are not).
    pub fn contains(self, name: &str) -> bool {
        ERROR_NAMES
            .iter()
            .position(|n| *n == name)
            .is_some_and(|i| self.0 & (1 << i) != 0)
    }

    /// The names of the set flags, in wire order (no allocation).
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        ERROR_NAMES
            .iter()
            .enumerate()
            .filter(move |(i, _)| self.0 & (1 << i) != 0)
            .map(|(_, n)| *n)
    }

    /// The first set flag in wire order.
    pub fn first(self) -> Option<&'static str> {
        self.names().next()
    }
}

impl From<&franka::Errors> for ErrorFlags {
    fn from(e: &franka::Errors) -> Self {
        let mut bits = 0u64;
        for (i, set) in e.0.iter().enumerate() {
            if *set {
                bits |= 1 << i;
            }
        }
        ErrorFlags(bits)
    }
}

impl std::fmt::Display for ErrorFlags {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("[")?;
        for (k, n) in self.names().enumerate() {
            if k > 0 {
                f.write_str(", ")?;
            }
            f.write_str(n)?;
        }
        f.write_str("]")
    }
}

/// Why the arm stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// The Franka error name (one of `franka::ERROR_NAMES`, or for a motion aborted without a
    /// flag, the move status, e.g. `"preempted"`).
    pub error: &'static str,
    /// The arm's tick (sim) or the robot's time in ms (franka) at which it happened.
    pub tick: u64,
    /// The offending value, when the simulated checks found it (`sample` is the tick).
    pub violation: Option<Violation>,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at tick {}", self.error, self.tick)?;
        if let Some(v) = &self.violation {
            write!(f, " ({v})")?;
        }
        Ok(())
    }
}

/// The state of an arm at one tick: what the control daemon watches and records.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// The sim's tick, or the robot's time in ms.
    pub tick: u64,
    /// What the arm is doing.
    pub mode: ArmMode,
    /// Measured joint positions (rad).
    pub q: Joints,
    /// Measured joint velocities (rad/s).
    pub dq: Joints,
    /// The commanded position the arm is following (FCI `q_d`): start a motion from this.
    pub q_d: Joints,
    /// Backward-difference velocity of the commands (FCI `dq_d`).
    pub dq_d: Joints,
    /// Backward-difference acceleration of the commands (FCI `ddq_d`).
    pub ddq_d: Joints,
    /// `seq` of the last setpoint the arm consumed.
    pub last_seq: Option<u64>,
    /// Consecutive ticks of the current motion without a new setpoint.
    pub lost_in_row: u32,
    /// Fraction of the last 100 motion ticks that had a new setpoint (FCI
    /// `control_command_success_rate`).
    pub command_success_rate: f64,
    /// Error flags currently raised.
    pub errors: ErrorFlags,
    /// Why the arm is in [`ArmMode::Error`].
    pub fault: Option<Fault>,
}

impl ArmState {
    /// An arm at rest at `q`.
    pub fn at_rest(tick: u64, q: Joints) -> ArmState {
        ArmState {
            tick,
            mode: ArmMode::Idle,
            q,
            dq: [0.0; bilbo_config::JOINTS],
            q_d: q,
            dq_d: [0.0; bilbo_config::JOINTS],
            ddq_d: [0.0; bilbo_config::JOINTS],
            last_seq: None,
            lost_in_row: 0,
            command_success_rate: 1.0,
            errors: ErrorFlags::NONE,
            fault: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_by_name_round_trip_through_franka_errors() {
        let mut f = ErrorFlags::NONE;
        assert!(f.set(COMMUNICATION_CONSTRAINTS_VIOLATION));
        assert!(f.set("joint_motion_generator_velocity_discontinuity"));
        assert!(!f.set("no_such_flag"));
        assert!(f.contains(COMMUNICATION_CONSTRAINTS_VIOLATION));
        assert!(!f.contains("joint_reflex"));
        // Wire order: the discontinuity flag (index 14) comes before the communication one (25).
        assert_eq!(
            f.first(),
            Some("joint_motion_generator_velocity_discontinuity")
        );
        assert_eq!(
            f.to_string(),
            "[joint_motion_generator_velocity_discontinuity, communication_constraints_violation]"
        );

        let mut e = franka::Errors::default();
        e.0[franka::Errors::index_of("joint_motion_generator_velocity_discontinuity").unwrap()] =
            true;
        e.0[franka::Errors::index_of(COMMUNICATION_CONSTRAINTS_VIOLATION).unwrap()] = true;
        assert_eq!(ErrorFlags::from(&e), f);
        assert_eq!(
            f.names().collect::<Vec<_>>(),
            e.names(),
            "same names, same order as franka-rs"
        );
    }

    #[test]
    fn every_trajectory_error_name_is_a_franka_flag() {
        use bilbo_trajectory::Quantity;
        for q in [
            Quantity::NotFinite,
            Quantity::Position,
            Quantity::Velocity,
            Quantity::Acceleration,
            Quantity::Jerk,
            Quantity::StartPose,
            Quantity::EndVelocity,
            Quantity::EndAcceleration,
        ] {
            let mut f = ErrorFlags::NONE;
            assert!(f.set(q.franka_error()), "{}", q.franka_error());
        }
    }
}
