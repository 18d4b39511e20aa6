//! bilboctl as a child of a test, in a [`FullStack`]'s domain: started, frozen, killed and
//! reaped by the test (stdout and stderr go to a log in the stack's directory).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::bin_path;
use crate::full::{FullStack, STEP};

/// One bilboctl process.
#[derive(Debug)]
pub struct Cli {
    child: Option<Child>,
    label: String,
}

impl Cli {
    /// Starts `bilboctl <args[0]> --domain <the stack's> --prefix bilbo <args[1..]>`.
    pub fn spawn(f: &FullStack, args: &[&str], label: &str) -> Cli {
        let log = std::fs::File::create(f.stack.path(&format!("bilboctl-{label}.log"))).unwrap();
        let (cmd, rest) = args.split_first().unwrap();
        let child = Command::new(bin_path("bilboctl"))
            .arg(cmd)
            .args(["--domain", &f.stack.domain, "--prefix", "bilbo"])
            .args(rest)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap();
        Cli {
            child: Some(child),
            label: label.to_owned(),
        }
    }

    /// Its pid.
    pub fn pid(&self) -> i32 {
        self.child.as_ref().map_or(0, |c| c.id() as i32)
    }

    /// Still running?
    pub fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    }

    /// What it printed so far.
    pub fn log(&self, f: &FullStack) -> String {
        std::fs::read_to_string(f.stack.path(&format!("bilboctl-{}.log", self.label)))
            .unwrap_or_default()
    }

    /// Sends `signal` (SIGSTOP, SIGCONT, ...).
    pub fn signal(&self, signal: i32) {
        if let Some(c) = &self.child {
            #[allow(unsafe_code)]
            // SAFETY: kill(2) has no memory-safety preconditions; the pid is our own child,
            // not yet reaped (so not reused).
            unsafe {
                libc::kill(c.id() as i32, signal);
            }
        }
    }

    /// `kill -9`, reaped.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Waits for the exit (at most [`STEP`]).
    pub fn wait(&mut self) -> std::process::ExitStatus {
        let mut c = self.child.take().unwrap();
        let deadline = Instant::now() + STEP;
        loop {
            if let Some(s) = c.try_wait().unwrap() {
                return s;
            }
            assert!(Instant::now() < deadline, "bilboctl did not end");
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for Cli {
    fn drop(&mut self) {
        self.kill();
    }
}
