//! A connection to a running stack: its domain, service names and a node of bilboctl's own,
//! and the few requests every stack command makes.

use std::time::{Duration, Instant};

use bilbo_process::StackArgs;
use bilbo_shm_types::open;
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{ControlStatus, EpisodeCommand, EpisodeReply, ServiceNames};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;

use crate::failure::Failure;

/// bilboctl inside a stack.
pub struct Stack {
    /// The stack's names.
    pub names: ServiceNames,
    /// bilboctl's node.
    pub node: Node<ipc::Service>,
}

impl Stack {
    /// Joins the stack `args` names (no process is started).
    pub fn join(args: &StackArgs) -> Result<Stack, Failure> {
        let names = args.names()?;
        let loaded = bilbo_config::load_with_profile(
            args.config.as_deref(),
            args.profile.as_deref(),
            &args.overrides,
        )?;
        bilbo_process::access::check_configured_user(&loaded.config.access.user)
            .map_err(|e| Failure::Denied(format!("refused: {e}")))?;
        let node = bilbo_process::create_node(args.domain.as_deref(), "bilboctl").map_err(|e| {
            if e.denied() {
                Failure::Denied(format!("refused: {}", e.cause))
            } else {
                Failure::Unavailable(e.to_string())
            }
        })?;
        Ok(Stack { names, node })
    }

    /// The control's newest status; opens, reads and lets go (so bilboctl never keeps a dead
    /// daemon's service alive).
    pub fn status(&self) -> Result<ControlStatus, Failure> {
        let no_control = |why: String| {
            Failure::Unavailable(format!(
                "no bilbo-control on prefix {:?}: {why} (start one with `bilboctl up`)",
                self.names.prefix()
            ))
        };
        let board = open::open_status_blackboard(&self.node, &self.names)
            .map_err(|e| no_control(e.to_string()))?;
        let reader = board
            .reader_builder()
            .create()
            .map_err(|e| no_control(format!("{e:?}")))?;
        let entry = reader
            .entry::<ControlStatus>(&BLACKBOARD_KEY)
            .map_err(|e| no_control(format!("{e:?}")))?;
        let s = *entry.get();
        s.validate()
            .map_err(|e| Failure::Unavailable(format!("the status report is invalid: {e}")))?;
        if s.seq == 0 {
            return Err(no_control("it has not reported yet".into()));
        }
        Ok(s)
    }

    /// Sends an episode command and waits up to `timeout` for the reply.
    pub fn command(
        &self,
        make: impl FnOnce(u64) -> EpisodeCommand,
        timeout: Duration,
    ) -> Result<EpisodeReply, Failure> {
        let service = open::episode(&self.node, &self.names)
            .map_err(|e| Failure::Unavailable(e.to_string()))?;
        let client = service
            .client_builder()
            .create()
            .map_err(|e| Failure::Unavailable(format!("episode client: {e:?}")))?;
        let request_id = u64::from(std::process::id()) << 20 | u64::from(rand_u16());
        let cmd = make(request_id.max(1));
        let pending = client
            .send_copy(cmd)
            .map_err(|e| Failure::Unavailable(format!("episode command not sent: {e:?}")))?;
        let deadline = Instant::now() + timeout;
        loop {
            match pending.receive() {
                Ok(Some(r)) => {
                    let reply = *r.payload();
                    reply.validate().map_err(|e| {
                        Failure::Unavailable(format!("the control's reply is invalid: {e}"))
                    })?;
                    return Ok(reply);
                }
                Ok(None) => {}
                Err(e) => return Err(Failure::Unavailable(format!("episode reply: {e:?}"))),
            }
            if Instant::now() > deadline {
                return Err(Failure::Unavailable(format!(
                    "bilbo-control on prefix {:?} did not answer within {timeout:?}",
                    self.names.prefix()
                )));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// A request-id salt (no RNG crate for 16 bits: the clock's low bits).
fn rand_u16() -> u16 {
    (bilbo_process::monotonic_ns() & 0xffff) as u16
}
