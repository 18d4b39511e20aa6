//! Reports on synthetic recordings: the files are written, the figures hold the expected
//! series, the summary the expected numbers.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;

use bilbo_recording::report::{ReportError, ReportOptions, render};
use bilbo_recording::{OutcomeResult, Recorder, RecorderOptions};
use bilbo_shm_types::{EpisodeMode, InitialState, MethodCode};
use common::*;

fn obs(v: &[(f64, f64, f64)]) -> Vec<bilbo_recording::Observation> {
    v.iter().map(|&(a, b, e)| observation(a, b, e)).collect()
}

#[test]
fn one_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episode-3.mcap");
    let i = info(
        3,
        EpisodeMode::Bilbo,
        "C",
        InitialState::Hard,
        MethodCode::Opt,
    );
    let o = obs(&[
        (0.2, 0.3, 1.6),
        (0.5, 0.75, 1.4),
        (0.65, 0.8, 1.3),
        (0.66, 0.82, 1.1),
    ]);
    write_episode(&path, &i, 600, &o, OutcomeResult::Succeeded);
    let out = dir.path().join("report");
    let s = render(std::slice::from_ref(&path), &out, &ReportOptions::default()).unwrap();

    for f in [
        "summary.md",
        "metrics.svg",
        "joints_left.svg",
        "joints_right.svg",
        "config.toml",
    ] {
        assert!(out.join(f).is_file(), "{f}");
        assert!(s.files.contains(&out.join(f)), "{f} listed");
    }
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let e = &s.episodes[0];
    assert_eq!(
        (
            e.mode.as_str(),
            e.bag.as_str(),
            e.state.as_str(),
            e.method.as_str()
        ),
        ("bilbo", "C", "hard", "opt")
    );
    assert_eq!(e.actions, 3);
    assert_eq!(e.outcome, "succeeded");
    assert_eq!(e.actions_to_open, Some(2));
    assert!((e.final_delta_elongation().unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(
        e.per_action.area_ratio,
        vec![Some(0.2), Some(0.5), Some(0.65), Some(0.66)]
    );
    assert_eq!(e.faults, vec!["perception: STALE".to_string()]);
    assert!(e.complete);
    for (arm, limits) in [(0, "fer"), (1, "fr3")] {
        let c = e.setpoints[arm].as_ref().unwrap();
        assert_eq!(c.samples, 600);
        assert_eq!(c.missed_ticks, 0);
        assert_eq!(c.limits, limits);
        // The synthetic motion stays within the limits but does not end at rest.
        let v = c.first_violation.as_deref().unwrap_or("");
        assert!(v.is_empty() || v.starts_with("not at rest"), "{v}");
        assert!(c.peak_ratio > 0.0 && c.peak_ratio < 1.0, "{c:?}");
    }

    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for want in [
        "| mode | bilbo |",
        "| bag | C |",
        "| initial state | hard |",
        "| method | opt |",
        "| actions | 3 |",
        "| outcome | succeeded (test) |",
        "| actions to open | 2 |",
        "| final 1 − E (abs) | 0.100 |",
        "| faults | 1: perception: STALE |",
        "| recording state | complete |",
        "| 2 | 0.650 | 0.800 | 0.300 | fling |",
        "| 3 | 0.660 | 0.820 | 0.100 | stop |",
    ] {
        assert!(md.contains(want), "missing `{want}` in\n{md}");
    }

    // metrics.svg: three panels with their targets, one circle per measured point.
    let svg = std::fs::read_to_string(out.join("metrics.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count(), 3 * 4);
    for want in [
        "area ratio (target ≥ 0.6)",
        "volume ratio (target ≥ 0.7)",
        "(target ≤ 0.2)",
    ] {
        assert!(svg.contains(want), "{want}");
    }
    assert!(svg.contains("bilbo / opt / C / hard"));
    let joints = std::fs::read_to_string(out.join("joints_right.svg")).unwrap();
    assert!(joints.contains("joint 7 jerk") && joints.contains("limits of fr3"));
    assert!(joints.contains("600 commanded setpoints"));
}

#[test]
fn several_recordings_are_grouped_with_mean_and_spread() {
    let dir = tempfile::tempdir().unwrap();
    let mut paths: Vec<PathBuf> = Vec::new();
    let runs = [
        (
            MethodCode::Opt,
            obs(&[(0.2, 0.3, 1.6), (0.7, 0.8, 1.3)]),
            OutcomeResult::Succeeded,
        ),
        (
            MethodCode::Opt,
            obs(&[(0.2, 0.3, 1.6), (0.5, 0.6, 1.5), (0.9, 0.9, 1.1)]),
            OutcomeResult::Succeeded,
        ),
        (
            MethodCode::Tau,
            obs(&[(0.1, 0.2, 1.7), (0.2, 0.3, 1.6)]),
            OutcomeResult::Failed,
        ),
    ];
    for (k, (method, o, result)) in runs.iter().enumerate() {
        let p = dir.path().join(format!("run-{k}.mcap"));
        let i = info(
            k as u64 + 1,
            EpisodeMode::DynamicOnly,
            "B",
            InitialState::Hard,
            *method,
        );
        write_episode(&p, &i, 50, o, *result);
        paths.push(p);
    }
    let out = dir.path().join("exp");
    let options = ReportOptions {
        joint_plots: false,
        ..ReportOptions::default()
    };
    let s = render(&paths, &out, &options).unwrap();
    assert_eq!(s.episodes.len(), 3);
    assert!(!out.join("episodes/000-run-0/joints_left.svg").exists());
    assert!(out.join("episodes/000-run-0/config.toml").is_file());

    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    // Opt: opened after 1 and 2 actions → 1.5 ± 0.5; final |1−E| 0.3 and 0.1 → 0.2 ± 0.1.
    let opt = md
        .lines()
        .find(|l| l.starts_with("| dynamic_only / opt / B / hard |"))
        .unwrap_or_else(|| panic!("no opt row in\n{md}"));
    assert!(
        opt.contains("| 2 | 2 | 2 | 1.500 ± 0.500 (n = 2) |"),
        "{opt}"
    );
    assert!(opt.contains("| 0.200 ± 0.100 (n = 2) |"), "{opt}");
    let tau = md
        .lines()
        .find(|l| l.starts_with("| dynamic_only / tau / B / hard |"))
        .unwrap();
    assert!(tau.contains("| 1 | 0 | 0 | – |"), "{tau}");
    assert!(
        md.contains(
            "| run-2.mcap | dynamic_only | B | hard | tau | 1 | failed | – | 0.600 | 1 | yes |"
        ),
        "{md}"
    );

    // metrics.svg: the opt group padded to 3 indices, tau 2: (3 + 2) circles per panel.
    let svg = std::fs::read_to_string(out.join("metrics.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count(), 3 * (3 + 2));
    assert!(svg.contains("dynamic_only / opt / B / hard (n = 2)"));
    assert!(svg.contains("mean ± std"));
}

#[test]
fn a_truncated_recording_is_reported_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mcap");
    let i = info(
        4,
        EpisodeMode::Bilbo,
        "A",
        InitialState::Hard,
        MethodCode::Opt,
    );
    write_episode(
        &path,
        &i,
        300,
        &obs(&[(0.2, 0.3, 1.6)]),
        OutcomeResult::Failed,
    );
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = dir.path().join("r");
    let s = render(&[path], &out, &ReportOptions::default()).unwrap();
    let e = &s.episodes[0];
    assert!(!e.complete);
    assert_eq!(e.outcome, "unfinished");
    assert!(
        s.warnings.iter().any(|w| w.contains("truncated at byte")),
        "{:?}",
        s.warnings
    );
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains("| recording state | incomplete: truncated at byte"),
        "{md}"
    );
    assert!(md.contains("## Warnings"));
}

#[test]
fn an_invalid_stored_config_is_an_error_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad-config.mcap");
    let i = info(
        1,
        EpisodeMode::Bilbo,
        "A",
        InitialState::Hard,
        MethodCode::Opt,
    );
    let mut c = config();
    c.limits.margin = 7.0;
    let r = Recorder::create(&path, &i, &c, RecorderOptions::default(), T0).unwrap();
    r.finish().unwrap();
    let e = render(&[path], &dir.path().join("r"), &ReportOptions::default()).unwrap_err();
    assert!(matches!(e, ReportError::Config { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("limits.margin") && msg.contains("bad-config.mcap"),
        "{msg}"
    );
}

#[test]
fn no_recordings_and_unreadable_ones_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(
        render(&[], dir.path(), &ReportOptions::default()),
        Err(ReportError::NoRecordings)
    ));
    let p = dir.path().join("x.mcap");
    std::fs::write(&p, b"nope").unwrap();
    let e = render(&[p], dir.path(), &ReportOptions::default()).unwrap_err();
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
}

#[test]
fn a_setpoint_jump_is_reported_as_a_limit_violation() {
    let mut rec = bilbo_recording::Recording::default();
    for k in 0..100u64 {
        let mut sp = setpoint(bilbo_shm_types::Arm::Left, k);
        if k >= 50 {
            sp.q[3] += 0.01; // 10 rad/s in one tick
        }
        if k != 70 {
            rec.setpoints[0].push(bilbo_recording::SetpointRecord::from(&sp));
        }
    }
    let limits = bilbo_config::RobotModel::Fer.limits();
    let c = bilbo_recording::report::check_setpoints(&rec, 0, &limits);
    assert_eq!(c.samples, 99);
    assert_eq!(c.missed_ticks, 1);
    let v = c.first_violation.unwrap();
    assert!(
        v.contains("joint 4") && v.contains("sample 50") && v.contains("velocity"),
        "{v}"
    );
    assert!(c.peak_ratio > 1.0, "{}", c.peak_ratio);
}
