//! Running BILBO episodes: the operator's commands, the control's replies, and its event stream.
//!
//! Request-response on `<prefix>/v1/episode`: bilboctl (or the test harness) sends an
//! [`EpisodeCommand`], bilbo-control answers with one [`EpisodeReply`]. What happens during the
//! episode is published as [`EpisodeEvent`]s on `<prefix>/v1/events` (pub/sub with history, so
//! a watcher that attaches late still sees the recent ones).

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::method::MethodCode;
use crate::metrics::BagMetricsMsg;
use crate::text::{Name, Text};
use crate::{WIRE_VERSION, validate};

wire_code! {
    /// What the operator asks for.
    pub enum CommandCode: "episode command" {
        /// Start an episode (needs bag, state, mode and method).
        Start = 1, "start";
        /// Abort the running episode: both arms stop together.
        Abort = 2, "abort";
        /// Report the current (or last) episode.
        Status = 3, "status";
        /// Stream the newest trajectory on the trajectory service (an operator-planned motion,
        /// or a test's); refused while an episode runs. It passes the same acceptance.
        Execute = 4, "execute";
        /// Ask both arm processes for Franka's error recovery (`automaticErrorRecovery`); an
        /// arm that reports no error does nothing. Refused while an episode runs.
        Recover = 5, "recover";
    }
}

wire_code! {
    /// The bag's initial state (paper §V-A).
    pub enum InitialState: "initial state" {
        /// Hanging extended with the rim closed.
        Easy = 1, "easy";
        /// Bottom crumpled, folded inward, rim pressed shut.
        Hard = 2, "hard";
    }
}

wire_code! {
    /// Which of the paper's three experiment schemes to run.
    pub enum EpisodeMode: "episode mode" {
        /// Repeat the dynamic primitive until area and volume reach their targets (§V-B).
        DynamicOnly = 1, "dynamic_only";
        /// Only refinement steps (§V-C).
        RefinementOnly = 2, "refinement_only";
        /// BILBO: dynamic primitive, then refinement (§V-D).
        Bilbo = 3, "bilbo";
    }
}

wire_code! {
    /// Which stage an episode is in (or ended in).
    pub enum EpisodeStage: "episode stage" {
        /// No episode running.
        NotRunning = 1, "not_running";
        /// Dynamic-primitive stage.
        Dynamic = 2, "dynamic";
        /// Refinement stage.
        Refinement = 3, "refinement";
    }
}

wire_code! {
    /// The overall state of the current (or last) episode.
    pub enum EpisodePhase: "episode phase" {
        /// No episode has run since the control started.
        Idle = 1, "idle";
        /// An episode is running.
        Running = 2, "running";
        /// The last episode reached its targets.
        Succeeded = 3, "succeeded";
        /// The last episode used all its actions without reaching the targets.
        Failed = 4, "failed";
        /// The last episode was aborted (operator or fault).
        Aborted = 5, "aborted";
    }
}

wire_code! {
    /// Whether the control took the command.
    pub enum ReplyStatus: "reply status" {
        /// Accepted (for `status`: here is the report).
        Accepted = 1, "accepted";
        /// Rejected; `text` says why (invalid command, an episode already running, ...).
        Rejected = 2, "rejected";
    }
}

wire_code! {
    /// What an [`EpisodeEvent`] reports.
    pub enum EventKind: "event kind" {
        /// An episode started.
        EpisodeStarted = 1, "episode_started";
        /// A motion for the next action was requested from the planner.
        ActionPlanned = 2, "action_planned";
        /// The arms started the action's motion.
        ActionStarted = 3, "action_started";
        /// The action's motion ended (arms at rest).
        ActionFinished = 4, "action_finished";
        /// Bag metrics were measured after an action (`has_metrics` = 1).
        MetricsMeasured = 5, "metrics_measured";
        /// A decision of the episode logic (repeat, proceed to refinement, stop); `text` says which.
        Decision = 6, "decision";
        /// A refinement step was reversed because area or volume fell below target.
        ActionReversed = 7, "action_reversed";
        /// The episode reached its targets.
        EpisodeSucceeded = 8, "episode_succeeded";
        /// The episode used all its actions.
        EpisodeFailed = 9, "episode_failed";
        /// The episode was aborted.
        EpisodeAborted = 10, "episode_aborted";
        /// A fault (arm error, stale peer, rejected trajectory); `text` says what.
        Fault = 11, "fault";
    }
}

/// A command from the operator.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::EpisodeCommand")]
pub struct EpisodeCommand {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`CommandCode`] code.
    pub command: u8,
    /// [`InitialState`] code (start only, else 0).
    pub state: u8,
    /// [`EpisodeMode`] code (start only, else 0).
    pub mode: u8,
    /// [`MethodCode`] of the dynamic primitive (start only, else 0); `Linear` for
    /// refinement-only episodes, which make no dynamic motion.
    pub method: u8,
    /// The client's id for this command (≥ 1), echoed in the reply.
    pub request_id: u64,
    /// The bag (start only, else empty).
    pub bag: Name,
    /// Zero.
    pub reserved: [u8; 4],
}

const _: () = assert!(size_of::<EpisodeCommand>() == 4 + 4 + 8 + 36 + 4);

impl EpisodeCommand {
    /// A start command.
    pub fn start(
        request_id: u64,
        bag: Name,
        state: InitialState,
        mode: EpisodeMode,
        method: MethodCode,
    ) -> Self {
        EpisodeCommand {
            version: WIRE_VERSION,
            command: CommandCode::Start.code(),
            state: state.code(),
            mode: mode.code(),
            method: method.code(),
            request_id,
            bag,
            reserved: [0; 4],
        }
    }

    /// An abort, status, execute or recover command (no parameters).
    pub fn simple(request_id: u64, command: CommandCode) -> Self {
        EpisodeCommand {
            version: WIRE_VERSION,
            command: command.code(),
            request_id,
            ..EpisodeCommand::default()
        }
    }

    /// The command, checked.
    pub fn command(&self) -> Result<CommandCode, WireError> {
        CommandCode::decode(self.command, Field::new("EpisodeCommand", "command"))
    }

    /// Checks version, codes, the parameters a start needs and that other commands carry none.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "EpisodeCommand";
        validate::version(TY, self.version)?;
        let command = self.command()?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        match command {
            CommandCode::Start => {
                InitialState::decode(self.state, Field::new(TY, "state"))?;
                let mode = EpisodeMode::decode(self.mode, Field::new(TY, "mode"))?;
                let method = MethodCode::decode(self.method, Field::new(TY, "method"))?;
                let linear = method == MethodCode::Linear;
                if linear != (mode == EpisodeMode::RefinementOnly) {
                    return Err(WireError::Inconsistent {
                        at: Field::new(TY, "method"),
                        reason: "refinement-only episodes use the linear method, the others a DMP method",
                    });
                }
                self.bag.validate_name(Field::new(TY, "bag"))?;
            }
            CommandCode::Abort
            | CommandCode::Status
            | CommandCode::Execute
            | CommandCode::Recover => {
                let reason = "abort, status, execute and recover commands take no parameters";
                for (name, v) in [
                    ("state", self.state),
                    ("mode", self.mode),
                    ("method", self.method),
                ] {
                    if v != 0 {
                        return Err(WireError::Inconsistent {
                            at: Field::new(TY, name),
                            reason,
                        });
                    }
                }
                self.bag.validate(Field::new(TY, "bag"))?;
                if !self.bag.is_empty() {
                    return Err(WireError::Inconsistent {
                        at: Field::new(TY, "bag"),
                        reason,
                    });
                }
            }
        }
        Ok(())
    }
}

/// The control's answer to one [`EpisodeCommand`]; also the status report.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::EpisodeReply")]
pub struct EpisodeReply {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`ReplyStatus`] code.
    pub status: u8,
    /// [`EpisodePhase`] code of the current (or last) episode.
    pub phase: u8,
    /// [`EpisodeStage`] code it is in (or ended in).
    pub stage: u8,
    /// Zero.
    pub reserved: u8,
    /// The command answered.
    pub request_id: u64,
    /// The current (or last) episode (≥ 1), 0 if none has run.
    pub episode_id: u64,
    /// Actions done so far in that episode.
    pub actions_done: u32,
    /// Why a command was rejected, or a short human-readable status.
    pub text: Text,
}

const _: () = assert!(size_of::<EpisodeReply>() == 4 + 4 + 8 + 8 + 4 + 260);

impl EpisodeReply {
    /// Checks version, codes and that phase, stage and episode id agree.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "EpisodeReply";
        validate::version(TY, self.version)?;
        let status = ReplyStatus::decode(self.status, Field::new(TY, "status"))?;
        let phase = EpisodePhase::decode(self.phase, Field::new(TY, "phase"))?;
        let stage = EpisodeStage::decode(self.stage, Field::new(TY, "stage"))?;
        validate::reserved(Field::new(TY, "reserved"), &[self.reserved])?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        self.text.validate(Field::new(TY, "text"))?;
        phase_rules(TY, phase, stage, self.episode_id, self.actions_done)?;
        if status == ReplyStatus::Rejected && self.text.is_empty() {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "text"),
                reason: "a rejection must say why",
            });
        }
        Ok(())
    }
}

/// Idle ⇔ no episode (id 0, not running, no actions); running ⇒ a stage; ended ⇒ an id.
fn phase_rules(
    ty: &'static str,
    phase: EpisodePhase,
    stage: EpisodeStage,
    episode_id: u64,
    actions_done: u32,
) -> Result<(), WireError> {
    let bad = |name, reason| {
        Err(WireError::Inconsistent {
            at: Field::new(ty, name),
            reason,
        })
    };
    match phase {
        EpisodePhase::Idle => {
            if episode_id != 0 {
                return bad("episode_id", "phase idle means no episode has run (id 0)");
            }
            if stage != EpisodeStage::NotRunning {
                return bad("stage", "phase idle requires stage not_running");
            }
            if actions_done != 0 {
                return bad("actions_done", "phase idle means no actions were done");
            }
        }
        EpisodePhase::Running => {
            if episode_id == 0 {
                return bad("episode_id", "a running episode has an id ≥ 1");
            }
            if stage == EpisodeStage::NotRunning {
                return bad(
                    "stage",
                    "a running episode is in the dynamic or refinement stage",
                );
            }
        }
        EpisodePhase::Succeeded | EpisodePhase::Failed | EpisodePhase::Aborted => {
            if episode_id == 0 {
                return bad("episode_id", "an ended episode has an id ≥ 1");
            }
        }
    }
    Ok(())
}

/// One thing that happened in an episode.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::EpisodeEvent")]
pub struct EpisodeEvent {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`EventKind`] code.
    pub kind: u8,
    /// [`EpisodeStage`] code at the time of the event.
    pub stage: u8,
    /// 1 if `metrics` holds a measurement, 0 if it is the empty [`BagMetricsMsg::default`].
    pub has_metrics: u8,
    /// Zero.
    pub reserved: u8,
    /// The publisher's event counter, +1 per event (≥ 1): gaps mean lost events.
    pub seq: u64,
    /// When it happened (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The episode (≥ 1).
    pub episode_id: u64,
    /// The action the event belongs to (0-based count of actions started before it).
    pub action_index: u32,
    /// Zero.
    pub reserved2: [u8; 4],
    /// The metrics snapshot (after an action), or empty.
    pub metrics: BagMetricsMsg,
    /// Human-readable detail (decision, fault reason).
    pub text: Text,
    /// Zero.
    pub reserved3: [u8; 4],
}

const _: () = assert!(size_of::<EpisodeEvent>() == 4 + 4 + 3 * 8 + 4 + 4 + 144 + 260 + 4);

impl EpisodeEvent {
    /// Where the event belongs, for people: `[ep 3 · refinement · 1 action]` — the episode,
    /// its stage and the actions decided so far (the one in progress included). The one
    /// wording every display of events uses.
    pub fn context_label(&self) -> String {
        let stage = EpisodeStage::from_code(self.stage).map_or("?", EpisodeStage::name);
        let n = self.action_index;
        let noun = if n == 1 { "action" } else { "actions" };
        format!("[ep {} · {stage} · {n} {noun}]", self.episode_id)
    }

    /// The kind, checked.
    pub fn kind(&self) -> Result<EventKind, WireError> {
        EventKind::decode(self.kind, Field::new("EpisodeEvent", "kind"))
    }

    /// The metrics snapshot if there is one (call after [`EpisodeEvent::validate`]).
    pub fn metrics(&self) -> Option<&BagMetricsMsg> {
        (self.has_metrics == 1).then_some(&self.metrics)
    }

    /// Checks version, codes, ids, the embedded metrics and the text.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "EpisodeEvent";
        validate::version(TY, self.version)?;
        let kind = self.kind()?;
        EpisodeStage::decode(self.stage, Field::new(TY, "stage"))?;
        let has_metrics = validate::boolean(Field::new(TY, "has_metrics"), self.has_metrics)?;
        validate::reserved(Field::new(TY, "reserved"), &[self.reserved])?;
        validate::reserved(Field::new(TY, "reserved2"), &self.reserved2)?;
        validate::reserved(Field::new(TY, "reserved3"), &self.reserved3)?;
        validate::int(Field::new(TY, "seq"), self.seq, 1, u64::MAX)?;
        // A fault can happen outside any episode (episode id 0); everything else belongs to one.
        let min_id = u64::from(kind != EventKind::Fault);
        validate::int(
            Field::new(TY, "episode_id"),
            self.episode_id,
            min_id,
            u64::MAX,
        )?;
        self.text.validate(Field::new(TY, "text"))?;
        if has_metrics {
            self.metrics
                .validate()
                .map_err(|e| e.within(TY, "metrics"))?;
        } else if !self.metrics.is_empty() {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "metrics"),
                reason: "without has_metrics the snapshot must be the empty BagMetricsMsg",
            });
        }
        if kind == EventKind::MetricsMeasured && !has_metrics {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "has_metrics"),
                reason: "a metrics_measured event carries metrics",
            });
        }
        Ok(())
    }
}
