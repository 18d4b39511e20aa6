//! `bilboctl arm check|recover` against franka-sim (an FR3 speaking FCI v10): what an
//! operator sees before the stack drives a real arm. Skipped with `SKIPPED ...` when
//! franka-sim is not installed, a failure under `CI=true`.
#![allow(clippy::unwrap_used)]

use std::process::{Command, Output};

use bilbo_harness::franka_sim::{self, FrankaSim};
use bilbo_harness::stack::bin_path;

/// `bilboctl arm <verb>` for the left arm on `sim`, configured as `robot`.
fn arm_cmd(verb: &str, sim: &FrankaSim, robot: &str) -> Output {
    let address = format!("arms.left.address={}", sim.address());
    let robot = format!("arms.left.robot={robot}");
    Command::new(bin_path("bilboctl"))
        .args(["arm", verb, "--arm", "left"])
        .args(["--set", "arms.left.backend=franka", "--set", &robot])
        .args(["--set", &address, "--set", "arms.left.realtime=ignore"])
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn bilboctl_arm_checks_and_recovers_a_robot_and_names_a_wrong_model() {
    let Some(setup) = franka_sim::setup("franka_sim_bilboctl_arm") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sim = FrankaSim::start(&setup, &dir.path().join("franka-sim.log"));
    // The right robot: connected, FCI v10, idle, no error, inside the FR3 limits.
    let ok = arm_cmd("check", &sim, "fr3");
    let out = text(&ok);
    eprintln!("{out}");
    assert!(ok.status.success(), "{out}");
    for want in [
        "FCI server version 10",
        "mode idle",
        "errors: none",
        "q = [",
    ] {
        assert!(out.contains(want), "{want:?} missing from:\n{out}");
    }
    // Recovery of a robot in no error changes nothing and says so.
    let rec = arm_cmd("recover", &sim, "fr3");
    let out = text(&rec);
    assert!(rec.status.success(), "{out}");
    assert!(!out.contains("automatic_error_recovery done"), "{out}");
    // The wrong model: a FER needs FCI v5, this robot speaks v10. Refused at the handshake,
    // naming the address and the model (exit 3: the robot is not usable as configured).
    let fer = arm_cmd("check", &sim, "fer");
    let out = text(&fer);
    eprintln!("{out}");
    assert_eq!(fer.status.code(), Some(3), "{out}");
    assert!(out.contains("left arm (fer at 127.0.0.1:"), "{out}");
}
