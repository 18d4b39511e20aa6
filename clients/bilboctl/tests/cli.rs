//! The `bilboctl plan` / `verify` / `config` contract, through the real binary.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Command, Output};

fn bilboctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bilboctl"))
        .args(args)
        .output()
        .expect("run bilboctl")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A fast 2 s, 7-joint rest-to-rest swing at 120 Hz that exceeds the velocity and acceleration
/// limits unconstrained (a stand-in for a human fling).
fn write_demo(path: &Path) {
    let base = [0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.8];
    let amp = [1.0, 0.6, 0.8, 0.7, 1.0, 0.8, 1.2];
    let mut out = String::new();
    for k in 0..=240 {
        let u = k as f64 / 240.0;
        // sin⁴: starts and ends with zero velocity and acceleration, as a human fling does.
        let bump = (std::f64::consts::PI * u).sin().powi(4);
        let row: Vec<String> = (0..7)
            .map(|j| {
                format!(
                    "{:.12}",
                    base[j] + amp[j] * bump * (1.0 + 0.3 * (3.0 * u + j as f64).sin())
                )
            })
            .collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn plan_writes_an_executable_trajectory_for_every_constrained_method() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.csv");
    write_demo(&demo);
    for method in ["tau", "tc", "opt"] {
        let out = dir.path().join(method);
        let o = bilboctl(&[
            "plan",
            "--joint-demo",
            demo.to_str().unwrap(),
            "--rate",
            "120",
            "--method",
            method,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{method}: {}", text(&o));
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert!(csv.starts_with("t,q1,q2,q3,q4,q5,q6,q7,dq1,"), "{method}");
        let svg = std::fs::read_to_string(out.join("plan.svg")).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("joint 7 acceleration"),
            "{method}"
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
        assert_eq!(json["method"], method);
        assert!(json["duration_s"].as_f64().unwrap() >= 2.0 - 1e-9);
        assert!(
            json["envelope"]["passed"].as_bool().unwrap(),
            "{method}: {json}"
        );
        for key in ["velocity", "acceleration", "jerk"] {
            assert_eq!(json["envelope"][key].as_array().unwrap().len(), 7);
        }
        assert!(json["timings"]["total_ms"].as_f64().unwrap() > 0.0);
        for robot in ["fer", "fr3", "strictest"] {
            let o = bilboctl(&[
                "verify",
                out.join("trajectory.csv").to_str().unwrap(),
                "--robot",
                robot,
            ]);
            assert!(o.status.success(), "{method} on {robot}: {}", text(&o));
        }
    }
    // The unconstrained reproduction is written, but it is not executable.
    let out = dir.path().join("none");
    let o = bilboctl(&[
        "plan",
        "--joint-demo",
        demo.to_str().unwrap(),
        "--rate",
        "120",
        "--method",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = bilboctl(&[
        "verify",
        out.join("trajectory.csv").to_str().unwrap(),
        "--robot",
        "fer",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("joint ") && msg.contains("sample ") && msg.contains("exceeds"),
        "{msg}"
    );
}

#[test]
fn bad_input_is_exit_2_with_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("bad.csv");
    std::fs::write(&demo, "0,0,0,-2,0,1.9,0.8\n0,0,0,-2,x,1.9,0.8\n").unwrap();
    let o = bilboctl(&[
        "plan",
        "--joint-demo",
        demo.to_str().unwrap(),
        "--rate",
        "120",
        "--method",
        "opt",
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("bad.csv:2:5"), "{}", text(&o));

    let o = bilboctl(&["verify", demo.to_str().unwrap(), "--robot", "ur5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--robot ur5"), "{}", text(&o));

    let o = bilboctl(&["verify", demo.to_str().unwrap(), "--robot", "fer"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected the header"), "{}", text(&o));
}

#[test]
fn config_check_names_the_bad_key() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "[planner.opt]\nkernels = -3\n").unwrap();
    let o = bilboctl(&["config", "check", "--config", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let msg = text(&o);
    assert!(
        msg.contains("planner.opt.kernels") && msg.contains("c.toml"),
        "{msg}"
    );
    let o = bilboctl(&["config", "check"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = bilboctl(&["config", "show", "--set", "limits.margin=0.9"]);
    assert!(o.status.success());
    assert!(text(&o).contains("margin = 0.9"), "{}", text(&o));
}

#[test]
fn an_infeasible_plan_is_exit_1_with_the_reason() {
    // A joint whose demo starts inside the limits but is pushed beyond joint 4's upper limit.
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo.csv");
    let mut s = String::new();
    for k in 0..=120 {
        let u = k as f64 / 120.0;
        s.push_str(&format!("0,-0.3,0,{:.9},0,1.9,0.8\n", -2.0 + 2.3 * u));
    }
    std::fs::write(&demo, s).unwrap();
    for method in ["tau", "opt"] {
        let o = bilboctl(&[
            "plan",
            "--joint-demo",
            demo.to_str().unwrap(),
            "--rate",
            "120",
            "--method",
            method,
            "--out",
            dir.path().join(method).to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{method}: {}", text(&o));
        assert!(text(&o).contains("joint 4"), "{method}: {}", text(&o));
    }
}

/// `bilboctl metrics` on a golden cloud of the metrics fixtures (values from the authors'
/// Python pipeline), given as the CLI's header-less x,y,z rows.
#[test]
fn metrics_json_matches_the_reference_pipeline() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../daemon/metrics/fixtures");
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("golden.json")).unwrap()).unwrap();
    let case = golden["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "round_rim_hole_filled")
        .unwrap();
    let cloud = std::fs::read_to_string(root.join(case["cloud"].as_str().unwrap())).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("frame.csv");
    std::fs::write(&frame, cloud.lines().skip(1).collect::<Vec<_>>().join("\n")).unwrap();
    let o = bilboctl(&["metrics", "--bag", "A", frame.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let e = &case["expected"];
    for key in [
        "volume_l",
        "area_ch_cm2",
        "alpha",
        "area_alpha_cm2",
        "elongation",
        "delta_elongation",
        "area_ratio",
        "volume_ratio",
    ] {
        let (a, b) = (m[key].as_f64().unwrap(), e[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{key}: {a} vs {b}"
        );
    }
    for key in ["n_filtered", "n_rim", "open"] {
        assert_eq!(m[key], e[key], "{key}");
    }
    assert_eq!(m["status"], serde_json::json!([]));

    let o = bilboctl(&["metrics", "--bag", "A", frame.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(text(&o).contains("area (alpha)"), "{}", text(&o));

    let o = bilboctl(&["metrics", "--bag", "Q", frame.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("A, B, C, D, E"), "{}", text(&o));

    std::fs::write(&frame, "0,1,2\n0,1\n").unwrap();
    let o = bilboctl(&["metrics", "--bag", "A", frame.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("frame.csv:2:0"), "{}", text(&o));
}

/// `plan --demo` on the real two-hand recording writes both arms' trajectories, the report and
/// the figures, and both trajectories pass their own robot's limits.
#[test]
fn plan_from_the_real_recording_writes_both_arms() {
    let Some(recording) =
        bilbo_testdata::data_file("bilboctl plan --demo", "bilbo-demo/10l_bag_flip.csv")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan");
    let o = bilboctl(&[
        "plan",
        "--demo",
        recording.to_str().unwrap(),
        "--method",
        "tc",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "left.csv",
        "right.csv",
        "plan.json",
        "plan.svg",
        "plan_right.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json["demonstration"]["samples"], 601);
    assert_eq!(json["left"]["samples"], json["right"]["samples"]);
    for (arm, robot) in [("left", "fer"), ("right", "fr3")] {
        let o = bilboctl(&[
            "verify",
            out.join(format!("{arm}.csv")).to_str().unwrap(),
            "--robot",
            robot,
        ]);
        assert!(o.status.success(), "{arm}: {}", text(&o));
    }
    // --demo and --rate do not go together; a missing recording is bad input.
    let o = bilboctl(&["plan", "--demo", "x.csv", "--rate", "120", "--out", "o"]);
    assert_eq!(o.status.code(), Some(2));
    let o = bilboctl(&[
        "plan",
        "--demo",
        "/nonexistent.csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}
