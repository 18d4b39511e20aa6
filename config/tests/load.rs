#![allow(clippy::unwrap_used)]

use std::io::Write;

use bilbo_config::{ConfigError, Method, RobotModel, load};

fn file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

#[test]
fn embedded_defaults_load_and_validate() {
    let c = bilbo_config::defaults().unwrap();
    assert_eq!(c.arms.left.robot, RobotModel::Fer);
    assert_eq!(c.arms.right.robot, RobotModel::Fr3);
    assert_eq!(c.limits.margin, 0.98);
    assert_eq!(c.planner.method, Method::Opt);
    assert_eq!(c.planner.opt.kernels, 80);
}

#[test]
fn a_file_changes_only_its_keys_and_overrides_win() {
    let f = file("[planner.opt]\nkernels = 60\n[arms.right]\nrobot = \"fr3-2025\"\n");
    let l = load(
        Some(f.path()),
        &["planner.opt.kernels=70".into(), "planner.method=tau".into()],
    )
    .unwrap();
    assert_eq!(l.config.planner.opt.kernels, 70);
    assert_eq!(l.config.planner.opt.width, 4.0);
    assert_eq!(l.config.arms.right.robot, RobotModel::Fr3_2025);
    assert_eq!(l.config.planner.method, Method::Tau);
    assert_eq!(
        l.origin_of("arms.right.robot"),
        f.path().display().to_string()
    );
    assert!(l.origin_of("planner.opt.kernels").starts_with("--set"));
    assert_eq!(l.origin_of("planner.opt.width"), "embedded defaults");
}

#[test]
fn unknown_key_names_file_and_key() {
    let f = file("[planner.opt]\nkernals = 60\n");
    let err = load(Some(f.path()), &[]).unwrap_err();
    match &err {
        ConfigError::Value {
            origin, key, value, ..
        } => {
            assert_eq!(origin, &f.path().display().to_string());
            assert_eq!(key, "planner.opt.kernals");
            assert_eq!(value, "(unknown key)");
        }
        other => panic!("wrong error {other:?}"),
    }
    let text = err.to_string();
    assert!(text.contains("kernals"), "{text}");
}

#[test]
fn wrong_type_names_file_key_value_and_expectation() {
    let f = file("[limits]\nmargin = \"lots\"\n");
    let err = load(Some(f.path()), &[]).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("limits.margin"), "{text}");
    assert!(text.contains("\"lots\""), "{text}");
    assert!(text.contains(&f.path().display().to_string()), "{text}");
}

#[test]
fn unknown_robot_is_rejected_with_the_choices() {
    let err = load(None, &["arms.left.robot=ur5".into()]).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("arms.left.robot"), "{text}");
    assert!(text.contains("fer"), "{text}");
    assert!(text.contains("--set"), "{text}");
}

#[test]
fn out_of_range_margin_is_rejected() {
    let err = load(None, &["limits.margin=1.5".into()]).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("`limits.margin` = 1.5"), "{text}");
    assert!(text.contains("(0, 1]"), "{text}");
}

#[test]
fn syntax_error_names_line() {
    let f = file("[limits]\nmargin = = 3\n");
    match load(Some(f.path()), &[]).unwrap_err() {
        ConfigError::Syntax { line, .. } => assert_eq!(line, 2),
        other => panic!("wrong error {other:?}"),
    }
}

#[test]
fn malformed_override_is_rejected() {
    assert!(matches!(
        load(None, &["nokey".into()]).unwrap_err(),
        ConfigError::Override { .. }
    ));
    assert!(matches!(
        load(None, &["limits.margin.x=1".into()]).unwrap_err(),
        ConfigError::Override { .. }
    ));
}

#[test]
fn missing_file_is_an_io_error() {
    let err = load(Some(std::path::Path::new("/nonexistent/bilbo.toml")), &[]).unwrap_err();
    assert!(matches!(err, ConfigError::Io { .. }));
}

#[test]
fn user_bags_are_found_and_checked() {
    let f = file(
        "[[bags]]\nname = \"F\"\nwidth_m = 0.45\nalpha_k = -0.03\nalpha_b = 20.0\narea_max_cm2 = 400.0\nvolume_max_l = 10.0\n",
    );
    let l = load(Some(f.path()), &[]).unwrap();
    assert_eq!(l.config.bag("f").unwrap().width_m, 0.45);
    assert_eq!(l.config.bag("A").unwrap().width_m, 0.38);
    assert!(l.config.bag("Z").is_none());
    assert_eq!(l.config.bag_names().len(), 6);

    let dup = file(
        "[[bags]]\nname = \"a\"\nwidth_m = 0.45\nalpha_k = -0.03\nalpha_b = 20.0\narea_max_cm2 = 400.0\nvolume_max_l = 10.0\n",
    );
    let err = load(Some(dup.path()), &[]).unwrap_err().to_string();
    assert!(err.contains("bags[0].name"), "{err}");

    let bad = file(
        "[[bags]]\nname = \"G\"\nwidth_m = -1\nalpha_k = -0.03\nalpha_b = 20.0\narea_max_cm2 = 400.0\nvolume_max_l = 10.0\n",
    );
    let err = load(Some(bad.path()), &[]).unwrap_err().to_string();
    assert!(err.contains("bags[0]") && err.contains("width_m"), "{err}");
}

#[test]
fn arm_realtime_policy_defaults_to_enforce_and_takes_only_its_two_values() {
    let c = load(None, &[]).unwrap().config;
    assert_eq!(c.arms.left.realtime, bilbo_config::RealtimePolicy::Enforce);
    assert_eq!(c.arms.right.realtime, bilbo_config::RealtimePolicy::Enforce);
    let c = load(None, &["arms.right.realtime=\"ignore\"".into()])
        .unwrap()
        .config;
    assert_eq!(c.arms.right.realtime, bilbo_config::RealtimePolicy::Ignore);
    let text = load(None, &["arms.left.realtime=\"sometimes\"".into()])
        .unwrap_err()
        .to_string();
    assert!(text.contains("arms.left.realtime"), "{text}");
    assert!(text.contains("enforce"), "{text}");
}

#[test]
fn sim_clock_rate_outside_its_range_is_rejected() {
    let c = load(None, &["arms.left.sim_clock_rate=0.95".into()])
        .unwrap()
        .config;
    assert_eq!(c.arms.left.sim_clock_rate, 0.95);
    let text = load(None, &["arms.right.sim_clock_rate=0".into()])
        .unwrap_err()
        .to_string();
    assert!(text.contains("arms.right.sim_clock_rate"), "{text}");
    assert!(text.contains("[0.5, 2]"), "{text}");
}
