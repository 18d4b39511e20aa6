//! The arm threads' iceoryx2 ends: the setpoint blackboard they write (with its second entry,
//! the daemon's requests to the arm) and the arm-state blackboard they read, and how a restarted daemon takes its setpoint blackboards back.

use std::time::Duration;

use bilbo_shm_types::arm_request::ARM_REQUEST_KEY;
use bilbo_shm_types::open::{self, Blackboard};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{Arm, ArmRequest, ArmState, JointSetpoint, ServiceNames};
use iceoryx2::node::Node;
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::{ZeroCopySend, ipc};

use crate::arm_loop::{SetpointSink, StateSource};
use crate::error::{ArmThreadError, BoardError};

/// The single writer of a blackboard's one entry (key [`BLACKBOARD_KEY`]), kept together
/// with its port and service: the entry lives only as long as both, and the fields drop in
/// that order.
pub struct BoardWriter<V: Copy + ZeroCopySend + 'static> {
    entry: EntryHandleMut<ipc::Service, u32, V>,
    _writer: Writer<ipc::Service, u32>,
    _board: Blackboard<ipc::Service>,
}

impl<V: Copy + ZeroCopySend + 'static> std::fmt::Debug for BoardWriter<V> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BoardWriter")
    }
}

impl<V: Copy + ZeroCopySend + 'static> BoardWriter<V> {
    /// Becomes the writer of `board` (`name` says which, for the error).
    pub fn attach(
        board: Blackboard<ipc::Service>,
        name: &'static str,
    ) -> Result<BoardWriter<V>, BoardError> {
        let writer = board
            .writer_builder()
            .create()
            .map_err(|source| BoardError::Writer {
                board: name,
                source,
            })?;
        let entry =
            writer
                .entry::<V>(&BLACKBOARD_KEY)
                .map_err(|source| BoardError::WriterEntry {
                    board: name,
                    source,
                })?;
        Ok(BoardWriter {
            entry,
            _writer: writer,
            _board: board,
        })
    }

    /// Writes `value` (readers see it at their next read).
    pub fn write(&mut self, value: V) {
        self.entry.update_with_copy(value);
    }

    /// This writer's handle of another entry of the board, `key` of type `W` (`name` says
    /// which board, for the error). Keep it in a field declared before this one: an entry must
    /// not outlive its port.
    pub fn other_entry<W: Copy + ZeroCopySend + 'static>(
        &self,
        key: u32,
        name: &'static str,
    ) -> Result<EntryHandleMut<ipc::Service, u32, W>, BoardError> {
        self._writer
            .entry::<W>(&key)
            .map_err(|source| BoardError::WriterEntry {
                board: name,
                source,
            })
    }
}

/// The setpoint blackboard's writer end, with its request entry (dropped before the writer).
pub struct BlackboardSink {
    request: EntryHandleMut<ipc::Service, u32, ArmRequest>,
    setpoint: BoardWriter<JointSetpoint>,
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
        self.setpoint.write(*sp);
    }

    fn request(&mut self, request: &ArmRequest) {
        self.request.update_with_copy(*request);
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
) -> Result<BlackboardSink, ArmThreadError> {
    let attempt = || -> Result<BlackboardSink, BoardError> {
        const BOARD: &str = "setpoint blackboard";
        let board = open::create_setpoint_blackboard(node, names, arm)?;
        let setpoint = BoardWriter::attach(board, BOARD)?;
        let request = setpoint.other_entry::<ArmRequest>(ARM_REQUEST_KEY, BOARD)?;
        Ok(BlackboardSink { request, setpoint })
    };
    loop {
        match attempt() {
            Ok(sink) => return Ok(sink),
            Err(source) if give_up() => {
                return Err(ArmThreadError::SetpointBoard {
                    arm: arm.name(),
                    source,
                });
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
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
) -> Result<BlackboardSource, ArmThreadError> {
    const BOARD: &str = "arm state blackboard";
    let state_error = |source| ArmThreadError::StateBoard {
        arm: arm.name(),
        source,
    };
    loop {
        match open::open_arm_state_blackboard(node, names, arm) {
            Ok(board) => {
                let reader = board.reader_builder().create().map_err(|source| {
                    state_error(BoardError::Reader {
                        board: BOARD,
                        source,
                    })
                })?;
                let entry = reader
                    .entry::<ArmState>(&BLACKBOARD_KEY)
                    .map_err(|source| {
                        state_error(BoardError::ReaderEntry {
                            board: BOARD,
                            source,
                        })
                    })?;
                return Ok(BlackboardSource {
                    entry,
                    _reader: reader,
                    _board: board,
                });
            }
            Err(e) if give_up() => return Err(state_error(BoardError::Open(e))),
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
}
