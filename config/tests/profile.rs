#![allow(clippy::unwrap_used)]

use std::io::Write;

use bilbo_config::{ConfigError, PROFILES, load_with_profile};

#[test]
fn dev_host_widens_the_daemon_bounds_and_is_named_as_their_origin() {
    let defaults = bilbo_config::defaults().unwrap();
    let l = load_with_profile(None, Some("dev-host"), &[]).unwrap();
    assert_eq!(l.config.control.max_arm_state_age_ms, 1000);
    assert_eq!(l.config.control.max_index_divergence, 1000);
    assert_eq!(l.config.control.setpoint_lead, 50);
    assert_eq!(l.origin_of("control.setpoint_lead"), "profile dev-host");
    // Only its keys change.
    assert_eq!(
        l.config.control.max_planner_age_ms,
        defaults.control.max_planner_age_ms
    );
    assert_eq!(
        l.origin_of("control.max_planner_age_ms"),
        "embedded defaults"
    );
    assert_ne!(defaults.control.setpoint_lead, 50);
}

#[test]
fn the_profile_lies_over_the_file_and_under_set() {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(b"[control]\nsetpoint_lead = 8\nmax_planner_age_ms = 2000\n")
        .unwrap();
    let l = load_with_profile(
        Some(f.path()),
        Some("dev-host"),
        &["control.max_index_divergence=300".into()],
    )
    .unwrap();
    assert_eq!(l.config.control.setpoint_lead, 50);
    assert_eq!(l.config.control.max_planner_age_ms, 2000);
    assert_eq!(l.config.control.max_index_divergence, 300);
    assert!(
        l.origin_of("control.max_index_divergence")
            .starts_with("--set")
    );
}

#[test]
fn an_unknown_profile_is_refused_with_the_known_names() {
    let e = load_with_profile(None, Some("laptop"), &[]).unwrap_err();
    assert!(matches!(e, ConfigError::UnknownProfile { .. }), "{e}");
    let text = e.to_string();
    assert!(text.contains("`laptop`"), "{text}");
    for p in PROFILES {
        assert!(text.contains(p.name), "{text}");
    }
}

#[test]
fn every_embedded_profile_loads_and_validates() {
    for p in PROFILES {
        load_with_profile(None, Some(p.name), &[])
            .unwrap_or_else(|e| panic!("profile {}: {e}", p.name));
        assert!(!p.summary.is_empty());
    }
}
