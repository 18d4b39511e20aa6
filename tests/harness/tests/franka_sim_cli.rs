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

/// `q` as a `--set` value.
fn toml_joints(q: &[f64]) -> String {
    let v: Vec<String> = q.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", v.join(", "))
}

/// The `q = [...]` line of `bilboctl arm check`'s output, parsed.
fn reported_q(out: &str) -> Vec<f64> {
    let line = out
        .lines()
        .find(|l| l.starts_with("left: q = ["))
        .unwrap_or_else(|| panic!("no q line in:\n{out}"));
    let inner = &line[line.find('[').unwrap() + 1..line.find(']').unwrap()];
    inner.split(", ").map(|v| v.parse().unwrap()).collect()
}

#[test]
fn bilboctl_arm_moves_a_robot_slowly_to_the_start_pose_only_with_yes() {
    let Some(setup) = franka_sim::setup("franka_sim_bilboctl_arm_move") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sim = FrankaSim::start(&setup, &dir.path().join("franka-sim.log"));
    let before = reported_q(&text(&arm_cmd("check", &sim, "fr3")));
    // The start pose: 0.15 rad from where the simulator stands on every joint.
    let target: Vec<f64> = before
        .iter()
        .enumerate()
        .map(|(j, q)| q + if j % 2 == 0 { 0.15 } else { -0.15 })
        .collect();
    let start_q = format!("arms.left.start_q={}", toml_joints(&target));
    let run = |yes: bool| {
        let address = format!("arms.left.address={}", sim.address());
        let mut c = Command::new(bin_path("bilboctl"));
        c.args(["arm", "move-to-start", "--arm", "left"])
            .args([
                "--set",
                "arms.left.backend=franka",
                "--set",
                "arms.left.robot=fr3",
            ])
            .args(["--set", &address, "--set", "arms.left.realtime=ignore"])
            .args(["--set", &start_q]);
        if yes {
            c.arg("--yes");
        }
        c.output().unwrap()
    };
    // Without --yes: the verified move is described, nothing moves.
    let dry = run(false);
    let out = text(&dry);
    eprintln!("{out}");
    assert!(dry.status.success(), "{out}");
    assert!(out.contains("verified against the fr3 limits"), "{out}");
    assert!(out.contains("not moved (add --yes to move it)"), "{out}");
    let still = reported_q(&text(&arm_cmd("check", &sim, "fr3")));
    for (a, b) in still.iter().zip(&before) {
        assert!(
            (a - b).abs() < 2e-3,
            "moved without --yes: {still:?} vs {before:?}"
        );
    }
    // With --yes: the robot is at the start pose, and the simulator refused nothing.
    let moved = run(true);
    let out = text(&moved);
    eprintln!("{out}");
    assert!(moved.status.success(), "{out}");
    assert!(out.contains("at the start pose"), "{out}");
    let after = reported_q(&text(&arm_cmd("check", &sim, "fr3")));
    for (j, (a, t)) in after.iter().zip(&target).enumerate() {
        assert!(
            (a - t).abs() < 0.02,
            "joint {}: measured {a} rad, start pose {t} rad",
            j + 1
        );
    }
    let log = sim.log_text();
    let complaints: Vec<&str> = log
        .lines()
        .filter(|l| {
            let l = l.to_ascii_lowercase();
            l.contains("violat") || l.contains("reflex")
        })
        .collect();
    assert!(
        complaints.is_empty(),
        "franka-sim:\n{}",
        complaints.join("\n")
    );
}
