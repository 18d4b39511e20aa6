//! A real FER or FR3 over FCI, with franka-rs 0.4.0.
//!
//! **Why ActiveControl.** franka-rs offers three ways to stream joint positions (`docs/fci.md`, "What the franka backend asks of FCI"):
//! the callback loop (`control_joint_positions`), which owns the loop and calls us; target
//! control, which runs its own real-time thread and reshapes the motion through its own
//! trajectory generator; and ActiveControl (`start_joint_position_control` + `read_once` /
//! `write_once`), which leaves the loop to us. Only the last lets one [`ArmDriver`] drive either
//! arm from the same loop and the same jitter buffer, with no thread inside the driver. It also
//! applies "neither rate limiting nor low-pass filtering" (franka-rs, `robot::active_control`),
//! which is exactly `limit_rate = false` and the filter off: the rate limiter would silently
//! clip our already verified motions (`docs/fci.md`, "The controller's check").
//!
//! **Pacing.** `read_state` blocks until the robot's next state packet, so the robot's clock
//! paces the arm's loop, as FCI intends. A cycle without a new setpoint sends nothing: the robot
//! then extrapolates and counts the lost packet itself, which is what the simulated arm models.
//!
//! **Threading.** `FrankaArm` holds franka-rs's motion handle, which is `!Send`: create it on
//! the thread that runs the loop (with [`RealtimeConfig::Enforce`] franka-rs raises the thread
//! that connects to SCHED_FIFO, so connect from that thread as well). `Robot::stop` may still
//! be called from elsewhere through [`FrankaRobot::robot`].
//!
//! **Failing fast.** The address must be an IP address (names are not resolved, so DNS cannot
//! stall a start-up). Before franka-rs connects, a plain TCP connect with the configured
//! timeout checks that something listens at the FCI port, so a missing robot (refused, no
//! route, timeout) is reported within the timeout, naming the address. Limitation: a host that
//! accepts the TCP connection but never answers FCI's `Connect` makes franka-rs 0.4.0 wait
//! forever (its handshake has no timeout).

use std::net::{IpAddr, SocketAddr, TcpStream};
use std::time::Duration;

use bilbo_config::{JOINTS, RobotModel};
use bilbo_trajectory::{Joints, Quantity, Violation};
use franka::{
    ActiveMotionGenerator, FrankaError, JointPositions, MoveControllerMode, RealtimeConfig, Robot,
    RobotOptions, VersionPolicy,
};

use crate::driver::{ArmDriver, check_cycle};
use crate::error::ArmError;
use crate::franka_convert::{
    ReportedVelocityLimits, arm_error, arm_state, fault_from_control_exception, fci_version_for,
};
use crate::setpoint::{DriverSetpoint, SeqGate};
use crate::state::{ArmMode, ArmState, ErrorFlags, Fault};

/// FCI's command port (libfranka's `kCommandPort`).
pub const FCI_PORT: u16 = 1337;

/// How to reach and drive one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct FrankaConfig {
    /// The control box: an IP address, optionally with `:port` (default [`FCI_PORT`]).
    pub address: String,
    /// Which robot is expected there; it picks the FCI version (FER v5, FR3 v10), so a wrong
    /// robot at the address is a clear error rather than a surprise.
    pub model: RobotModel,
    /// Real-time policy: `Enforce` (the default; needs PREEMPT_RT and SCHED_FIFO rights) or
    /// `Ignore` (for trials on a stock kernel).
    pub realtime: RealtimeConfig,
    /// How long to wait for the control box to accept the connection.
    pub connect_timeout: Duration,
    /// The robot's internal controller for joint-position motions.
    pub controller: MoveControllerMode,
}

impl FrankaConfig {
    /// Defaults for `address` and `model`: real-time enforced, 2 s connect timeout, joint
    /// impedance control.
    pub fn new(address: impl Into<String>, model: RobotModel) -> FrankaConfig {
        FrankaConfig {
            address: address.into(),
            model,
            realtime: RealtimeConfig::Enforce,
            connect_timeout: Duration::from_secs(2),
            controller: MoveControllerMode::JointImpedance,
        }
    }
}

/// Parses an IP address with an optional port (default [`FCI_PORT`]).
pub fn parse_address(address: &str) -> Result<SocketAddr, ArmError> {
    let a = address.trim();
    if let Ok(s) = a.parse::<SocketAddr>() {
        return Ok(s);
    }
    if let Ok(ip) = a.parse::<IpAddr>() {
        return Ok(SocketAddr::new(ip, FCI_PORT));
    }
    Err(ArmError::InvalidAddress {
        address: address.to_string(),
        reason: "not an IP address with an optional :port (names are not resolved, so that \
                 connecting cannot hang on DNS)",
    })
}

/// Checks that something accepts TCP connections at `addr` within `timeout`.
pub fn probe(addr: SocketAddr, timeout: Duration) -> Result<(), ArmError> {
    if timeout.is_zero() {
        return Err(ArmError::InvalidConfig {
            what: "connect_timeout",
            value: 0.0,
            why: "must be longer than zero",
        });
    }
    match TcpStream::connect_timeout(&addr, timeout) {
        Ok(_) => Ok(()),
        Err(e) => {
            let reason = match e.kind() {
                std::io::ErrorKind::ConnectionRefused => {
                    "connection refused (no FCI server: is this the robot, and is FCI enabled \
                     in Desk?)"
                        .to_string()
                }
                std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock => format!(
                    "no answer within {} ms (robot off, cable, or wrong address?)",
                    timeout.as_millis()
                ),
                _ => e.to_string(),
            };
            Err(ArmError::Unreachable {
                address: addr.to_string(),
                reason,
            })
        }
    }
}

/// A connected robot. Hand out its [`FrankaArm`] driver with [`FrankaRobot::driver`].
#[derive(Debug)]
pub struct FrankaRobot {
    robot: Robot,
    address: String,
    model: RobotModel,
    controller: MoveControllerMode,
    velocity_limits: Option<ReportedVelocityLimits>,
}

impl FrankaRobot {
    /// Connects to the robot `config` names and reads its state once.
    pub fn connect(config: &FrankaConfig) -> Result<FrankaRobot, ArmError> {
        let addr = parse_address(&config.address)?;
        probe(addr, config.connect_timeout)?;
        let address = addr.to_string();
        let options = RobotOptions::new(config.realtime)
            .with_version(VersionPolicy::Exact(fci_version_for(config.model)));
        let robot = Robot::with_options(&address, options)
            .map_err(|e| arm_error(&address, config.model, "connect", e))?;
        let state = robot
            .read_once()
            .map_err(|e| arm_error(&address, config.model, "read state", e))?;
        // Only the FR3 reports position-based limits (read from its URDF); franka-rs returns
        // the FER's rate-limiter constants, which are not what FCI checks.
        let velocity_limits = match config.model {
            RobotModel::Fer => None,
            RobotModel::Fr3 | RobotModel::Fr3_2025 => Some(ReportedVelocityLimits::compare(
                state.q,
                robot.upper_joint_velocity_limits(&state.q),
                robot.lower_joint_velocity_limits(&state.q),
                &config.model.limits(),
            )),
        };
        Ok(FrankaRobot {
            robot,
            address,
            model: config.model,
            controller: config.controller,
            velocity_limits,
        })
    }

    /// The control box's address.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// The configured robot model.
    pub fn model(&self) -> RobotModel {
        self.model
    }

    /// The FR3's position-based velocity limits at the pose at connect time, next to our
    /// profile's (`None` for the FER): log them.
    pub fn reported_velocity_limits(&self) -> Option<&ReportedVelocityLimits> {
        self.velocity_limits.as_ref()
    }

    /// The franka-rs robot, for what the driver does not cover (collision behaviour, load,
    /// a `stop` from another thread).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The arm's driver. One at a time: franka-rs allows one motion per robot.
    pub fn driver(&self) -> FrankaArm<'_> {
        FrankaArm {
            owner: self,
            motion: None,
            gate: SeqGate::new(),
            open: false,
            commanded: false,
            last_tick: 0,
            last_q_d: [0.0; JOINTS],
            lost_in_row: 0,
            fault: None,
        }
    }

    fn err(&self, operation: &'static str, e: FrankaError) -> ArmError {
        arm_error(&self.address, self.model, operation, e)
    }
}

/// The [`ArmDriver`] of a real robot (see the module docs).
pub struct FrankaArm<'r> {
    owner: &'r FrankaRobot,
    motion: Option<ActiveMotionGenerator<'r, JointPositions>>,
    gate: SeqGate,
    open: bool,
    commanded: bool,
    /// Robot time (ms) of the last state.
    last_tick: u64,
    /// The robot's commanded position in the last state.
    last_q_d: Joints,
    lost_in_row: u32,
    /// The fault that aborted our motion, until `recover`.
    fault: Option<(Fault, ErrorFlags)>,
}

impl std::fmt::Debug for FrankaArm<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrankaArm")
            .field("address", &self.owner.address)
            .field("moving", &self.motion.is_some())
            .field("last_seq", &self.gate.last())
            .field("lost_in_row", &self.lost_in_row)
            .field("fault", &self.fault)
            .finish()
    }
}

impl FrankaArm<'_> {
    /// Records an aborted motion: the handle is dropped (franka-rs then cancels what is left).
    fn aborted(&mut self, fault: Fault, flags: ErrorFlags) {
        self.motion = None;
        self.fault = Some((fault, flags));
    }
}

/// A non-finite command never reaches the robot (franka-rs rejects it before sending); the
/// driver stops the motion and reports it under the sim's name for it.
fn non_finite(q: &Joints, tick: u64) -> Option<Violation> {
    (0..JOINTS).find(|&j| !q[j].is_finite()).map(|j| Violation {
        joint: j + 1,
        sample: tick as usize,
        quantity: Quantity::NotFinite,
        value: q[j],
        limit: 0.0,
    })
}

impl ArmDriver for FrankaArm<'_> {
    fn name(&self) -> &'static str {
        "franka"
    }

    fn read_state(&mut self) -> Result<ArmState, ArmError> {
        if self.open && !self.commanded && self.motion.is_some() {
            self.lost_in_row += 1;
        }
        self.open = true;
        self.commanded = false;
        let owner = self.owner;
        let rs = match self.motion.as_mut() {
            Some(m) => match m.read_once() {
                Ok((rs, period)) => {
                    // State packets we were too late to see had no command from us either.
                    let missed = period.as_millis().saturating_sub(1);
                    self.lost_in_row = self
                        .lost_in_row
                        .saturating_add(u32::try_from(missed).unwrap_or(u32::MAX));
                    rs
                }
                Err(FrankaError::Control(ce)) => {
                    let rs = owner
                        .robot
                        .read_once()
                        .map_err(|e| owner.err("read state", e))?;
                    let (fault, flags) = fault_from_control_exception(&ce, rs.time.as_millis());
                    self.aborted(fault, flags);
                    rs
                }
                Err(e) => return Err(owner.err("read state", e)),
            },
            None => owner
                .robot
                .read_once()
                .map_err(|e| owner.err("read state", e))?,
        };
        let mut s = arm_state(&rs);
        self.last_tick = s.tick;
        self.last_q_d = s.q_d;
        s.last_seq = self.gate.last();
        s.lost_in_row = if self.motion.is_some() {
            self.lost_in_row
        } else {
            0
        };
        if let Some((fault, flags)) = &self.fault {
            s.mode = ArmMode::Error;
            s.errors = ErrorFlags::from_bits(s.errors.bits() | flags.bits());
            s.fault = Some(fault.clone());
        }
        Ok(s)
    }

    fn command(&mut self, setpoint: Option<&DriverSetpoint>) -> Result<(), ArmError> {
        check_cycle(self.open, self.commanded)?;
        self.commanded = true;
        if self.fault.is_some() {
            // Like the robot in a reflex: nothing moves until recovered.
            return Ok(());
        }
        let Some(sp) = self.gate.admit(setpoint).copied() else {
            if self.motion.is_some() {
                // Nothing sent: the robot extrapolates and counts it.
                self.lost_in_row += 1;
            }
            return Ok(());
        };
        if let Some(v) = non_finite(&sp.q, self.last_tick) {
            let mut flags = ErrorFlags::NONE;
            flags.set(v.quantity.franka_error());
            let fault = Fault {
                error: v.quantity.franka_error(),
                tick: self.last_tick,
                violation: Some(v),
            };
            self.aborted(fault, flags);
            return Ok(());
        }
        let owner = self.owner;
        if self.motion.is_none() {
            match owner.robot.start_joint_position_control(owner.controller) {
                Ok(m) => {
                    self.motion = Some(m);
                    self.lost_in_row = 0;
                }
                Err(FrankaError::Control(ce)) => {
                    let (fault, flags) = fault_from_control_exception(&ce, self.last_tick);
                    self.aborted(fault, flags);
                    return Ok(());
                }
                Err(e) => return Err(owner.err("start motion", e)),
            }
        }
        let Some(m) = self.motion.as_mut() else {
            return Ok(());
        };
        match m.write_once(&JointPositions::new(sp.q), None) {
            Ok(()) => {
                self.lost_in_row = 0;
                Ok(())
            }
            Err(FrankaError::Control(ce)) => {
                let (fault, flags) = fault_from_control_exception(&ce, self.last_tick);
                self.aborted(fault, flags);
                Ok(())
            }
            Err(e) => Err(owner.err("send command", e)),
        }
    }

    fn finish_motion(&mut self) -> Result<(), ArmError> {
        if self.motion.is_none() {
            return Ok(());
        }
        if !self.open || self.commanded {
            // The final command is a cycle's command: wait for the next one.
            self.read_state()?;
            if self.motion.is_none() {
                return Ok(());
            }
        }
        self.commanded = true;
        let q = self.last_q_d;
        let tick = self.last_tick;
        let owner = self.owner;
        let Some(mut m) = self.motion.take() else {
            return Ok(());
        };
        match m.write_once(&franka::motion_finished(JointPositions::new(q)), None) {
            Ok(()) => Ok(()),
            Err(FrankaError::Control(ce)) => {
                let (fault, flags) = fault_from_control_exception(&ce, tick);
                self.aborted(fault, flags);
                Ok(())
            }
            Err(e) => Err(owner.err("finish motion", e)),
        }
    }

    fn stop(&mut self) -> Result<(), ArmError> {
        if self.motion.is_none() {
            return Ok(());
        }
        let result = self
            .owner
            .robot
            .stop()
            .map_err(|e| self.owner.err("stop", e));
        // Dropping the handle cancels whatever is left of the motion.
        self.motion = None;
        result
    }

    fn recover(&mut self) -> Result<(), ArmError> {
        self.owner
            .robot
            .automatic_error_recovery()
            .map_err(|e| self.owner.err("recover", e))?;
        self.fault = None;
        self.lost_in_row = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_ip_literals_with_the_fci_port_by_default() {
        assert_eq!(
            parse_address("172.16.0.2").unwrap(),
            "172.16.0.2:1337".parse().unwrap()
        );
        assert_eq!(
            parse_address(" 10.0.0.3:2000 ").unwrap(),
            "10.0.0.3:2000".parse().unwrap()
        );
        assert_eq!(
            parse_address("[::1]:1337").unwrap(),
            "[::1]:1337".parse().unwrap()
        );
        let e = parse_address("robot-left.local").unwrap_err();
        assert!(matches!(e, ArmError::InvalidAddress { .. }));
        assert!(e.to_string().contains("robot-left.local"), "{e}");
    }

    #[test]
    fn zero_timeout_is_a_config_error() {
        let e = probe("127.0.0.1:1".parse().unwrap(), Duration::ZERO).unwrap_err();
        assert!(matches!(
            e,
            ArmError::InvalidConfig {
                what: "connect_timeout",
                ..
            }
        ));
    }

    #[test]
    fn non_finite_commands_are_named() {
        let mut q = [0.0; 7];
        assert_eq!(non_finite(&q, 3), None);
        q[4] = f64::NAN;
        let v = non_finite(&q, 3).unwrap();
        assert_eq!((v.joint, v.sample, v.quantity), (5, 3, Quantity::NotFinite));
    }
}
