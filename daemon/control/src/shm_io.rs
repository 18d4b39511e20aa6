//! The arm threads' iceoryx2 ends: the setpoint blackboard they write and the arm-state
//! blackboard they read, and how a restarted daemon takes its setpoint blackboards back.

use std::time::Duration;

use bilbo_shm_types::open::{self, Blackboard};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{Arm, ArmState, JointSetpoint, ServiceNames};
use iceoryx2::node::Node;
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::ipc;

use crate::arm_loop::{SetpointSink, StateSource};

/// The setpoint blackboard's writer end.
pub struct BlackboardSink {
    entry: EntryHandleMut<ipc::Service, u32, JointSetpoint>,
    _writer: Writer<ipc::Service, u32>,
    _board: Blackboard<ipc::Service>,
}

impl std::fmt::Debug for BlackboardSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BlackboardSink")
    }
}

impl std::fmt::Debug for BlackboardSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BlackboardSource")
    }
}

impl SetpointSink for BlackboardSink {
    fn write(&mut self, sp: &JointSetpoint) {
        self.entry.update_with_copy(*sp);
    }
}

/// The arm-state blackboard's reader end.
pub struct BlackboardSource {
    entry: EntryHandle<ipc::Service, u32, ArmState>,
    _reader: Reader<ipc::Service, u32>,
    _board: Blackboard<ipc::Service>,
}

impl StateSource for BlackboardSource {
    fn read(&mut self) -> ArmState {
        *self.entry.get()
    }
}

/// Creates `arm`'s setpoint blackboard and becomes its writer, retrying every 10 ms until
/// `give_up()` says stop. After a restart of the daemon the old service lives on while its
/// bilbo-arm still reads it; the arm lets go once the stream has been silent for 100 ms
/// (bilbo-arm's `SETPOINT_SILENCE`), and iceoryx2 removes the dead writer when this process
/// creates its node, so the create then succeeds on a fresh service.
pub fn setpoint_sink(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    arm: Arm,
    mut give_up: impl FnMut() -> bool,
) -> Result<BlackboardSink, String> {
    loop {
        let attempt = open::create_setpoint_blackboard(node, names, arm)
            .map_err(|e| e.to_string())
            .and_then(|board| {
                let writer = board.writer_builder().create().map_err(|e| {
                    format!("writer: {e:?} (is another bilbo-control running on this prefix?)")
                })?;
                let entry = writer
                    .entry::<JointSetpoint>(&BLACKBOARD_KEY)
                    .map_err(|e| format!("entry: {e:?}"))?;
                Ok(BlackboardSink {
                    entry,
                    _writer: writer,
                    _board: board,
                })
            });
        match attempt {
            Ok(sink) => return Ok(sink),
            Err(e) => {
                if give_up() {
                    return Err(format!(
                        "{} setpoint blackboard: {e} (a previous daemon's service is still held \
                         open — is another bilbo-control running on this prefix?)",
                        arm.name()
                    ));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

/// Opens `arm`'s state blackboard (created by its bilbo-arm), retrying every 10 ms until
/// `give_up()` says stop.
pub fn arm_state_source(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    arm: Arm,
    mut give_up: impl FnMut() -> bool,
) -> Result<BlackboardSource, String> {
    loop {
        match open::open_arm_state_blackboard(node, names, arm) {
            Ok(board) => {
                let reader = board
                    .reader_builder()
                    .create()
                    .map_err(|e| format!("{arm:?} state reader: {e:?}"))?;
                let entry = reader
                    .entry::<ArmState>(&BLACKBOARD_KEY)
                    .map_err(|e| format!("{arm:?} state entry: {e:?}"))?;
                return Ok(BlackboardSource {
                    entry,
                    _reader: reader,
                    _board: board,
                });
            }
            Err(e) => {
                if give_up() {
                    return Err(format!(
                        "{arm:?} arm state: {e} (is its bilbo-arm running?)"
                    ));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}
