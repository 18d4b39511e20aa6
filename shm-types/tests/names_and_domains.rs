//! Service names under a prefix, and iceoryx2 domains that keep stacks and tests apart.
// Helpers outside #[test] fns unwrap too: a failed set-up is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::domain::{
    domain_config, domain_config_with_root, remove_global_mgmt_files, unique_test_prefix,
};
use bilbo_shm_types::services::PrefixError;
use bilbo_shm_types::*;
use common::TestDomain;
use iceoryx2::prelude::*;

#[test]
fn names_are_built_from_the_prefix() {
    let n = ServiceNames::new("bilbo").unwrap();
    assert_eq!(n.prefix(), "bilbo");
    assert_eq!(n.trajectory().as_str(), "bilbo/v1/trajectory");
    assert_eq!(n.setpoint(Arm::Left).as_str(), "bilbo/v1/arm/left/setpoint");
    assert_eq!(
        n.setpoint(Arm::Right).as_str(),
        "bilbo/v1/arm/right/setpoint"
    );
    assert_eq!(n.arm_state(Arm::Left).as_str(), "bilbo/v1/arm/left/state");
    assert_eq!(n.arm_state(Arm::Right).as_str(), "bilbo/v1/arm/right/state");
    assert_eq!(n.plan().as_str(), "bilbo/v1/plan");
    assert_eq!(n.episode().as_str(), "bilbo/v1/episode");
    assert_eq!(n.bag_metrics().as_str(), "bilbo/v1/bag_metrics");
    assert_eq!(n.markers().as_str(), "bilbo/v1/markers");
    assert_eq!(n.events().as_str(), "bilbo/v1/events");
    assert_eq!(n.settled().as_str(), "bilbo/v1/settled");
    assert_eq!(n.status().as_str(), "bilbo/v1/status");
    assert_eq!(
        n.heartbeat(ProcessKind::Control).as_str(),
        "bilbo/v1/heartbeat/control"
    );
    assert_eq!(
        n.heartbeat(ProcessKind::ArmRight).as_str(),
        "bilbo/v1/heartbeat/arm_right"
    );
    assert_eq!(
        n.heartbeat(ProcessKind::Cli).as_str(),
        "bilbo/v1/heartbeat/bilboctl"
    );

    // Every process has its own heartbeat name, and no two services share a name and pattern.
    let all = n.all();
    assert_eq!(all.len(), 12 + ProcessKind::ALL.len());
    let mut seen: Vec<_> = all
        .iter()
        .map(|(p, s)| (*p, s.as_str().to_owned()))
        .collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), all.len());

    let lab = ServiceNames::new("lab-2/cell.a").unwrap();
    assert_eq!(lab.plan().as_str(), "lab-2/cell.a/v1/plan");
    assert!(
        lab.all()
            .iter()
            .all(|(_, s)| !n.all().iter().any(|(_, t)| t == s))
    );
}

#[test]
fn process_codes_are_contiguous_so_every_heartbeat_name_exists() {
    for (i, p) in ProcessKind::ALL.iter().enumerate() {
        assert_eq!(p.code() as usize, i + 1);
        assert_eq!(ProcessKind::try_from(p.code()), Ok(*p));
    }
    assert!(ProcessKind::try_from(0).is_err());
    assert_eq!(
        ProcessKind::try_from(8).unwrap_err().to_string(),
        "8 is not a known process kind code"
    );
}

#[test]
fn bad_prefixes_are_refused_with_the_reason() {
    assert_eq!(ServiceNames::new("").unwrap_err(), PrefixError::Empty);
    assert!(matches!(
        ServiceNames::new(&"x".repeat(65)),
        Err(PrefixError::TooLong { len: 65, .. })
    ));
    assert!(matches!(
        ServiceNames::new("bil bo"),
        Err(PrefixError::BadCharacter { found: ' ', .. })
    ));
    assert!(matches!(
        ServiceNames::new("bilbo/"),
        Err(PrefixError::EmptySegment { .. })
    ));
    assert!(matches!(
        ServiceNames::new("/bilbo"),
        Err(PrefixError::EmptySegment { .. })
    ));
    assert!(matches!(
        ServiceNames::new("a//b"),
        Err(PrefixError::EmptySegment { .. })
    ));
    assert!(matches!(
        ServiceNames::new("a/../b"),
        Err(PrefixError::EmptySegment { .. })
    ));
    let e = ServiceNames::new("bilbö").unwrap_err();
    assert!(e.to_string().contains("'ö'"), "{e}");

    assert!(domain_config("with/slash").is_err());
    assert!(domain_config("").is_err());
    assert!(domain_config_with_root("bilbo_", "relative/path").is_err());
    assert!(
        remove_global_mgmt_files("iox2_").is_err(),
        "never the default domain"
    );
    assert!(remove_global_mgmt_files("").is_err());
}

#[test]
fn domain_configs_set_prefix_and_root() {
    let c = domain_config("bilbo_x_").unwrap();
    assert_eq!(c.global.prefix.as_str(), "bilbo_x_");
    let default = iceoryx2::config::Config::default();
    assert_eq!(c.global.root_path(), default.global.root_path());

    let c = domain_config_with_root("bilbo_x_", "/run/bilbo/").unwrap();
    assert_eq!(c.global.prefix.as_str(), "bilbo_x_");
    assert_eq!(c.global.root_path().as_string().to_string(), "/run/bilbo/");

    let a = unique_test_prefix();
    let b = unique_test_prefix();
    assert_ne!(a, b);
    assert!(a.starts_with(&format!("bilbo_t{}_", std::process::id())));
    domain_config(&a).unwrap();
}

#[test]
fn a_node_with_a_root_path_keeps_its_files_there() {
    let root = tempfile::tempdir().unwrap();
    let root_str = format!("{}/", root.path().display());
    let prefix = unique_test_prefix();
    let config = domain_config_with_root(&prefix, &root_str).unwrap();
    {
        let node = NodeBuilder::new()
            .config(&config)
            .create::<ipc::Service>()
            .unwrap();
        let names = ServiceNames::new("bilbo").unwrap();
        let _svc = open::heartbeat(&node, &names, ProcessKind::Planner).unwrap();
        let nodes = std::fs::read_dir(root.path().join("nodes"))
            .unwrap()
            .count();
        let services = std::fs::read_dir(root.path().join("services"))
            .unwrap()
            .count();
        assert!(
            nodes >= 1 && services >= 1,
            "nodes {nodes}, services {services}"
        );
    }
    remove_global_mgmt_files(&prefix).unwrap();
    assert!(
        bilbo_shm_types::domain::shm_files(&prefix)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn two_domains_with_the_same_names_do_not_collide() {
    // Same service name, different payload types: fine in two domains, refused in one.
    let a = TestDomain::new();
    let b = TestDomain::new();
    let _in_a = open::bag_metrics(a.node(), &a.names).unwrap();
    let in_b = open::pub_sub::<_, Heartbeat>(b.node(), b.names.bag_metrics(), &qos::HEARTBEAT);
    assert!(in_b.is_ok(), "{in_b:?}");
    let mut in_a = 0;
    ipc::Service::list(&a.config, |_| {
        in_a += 1;
        CallbackProgression::Continue
    })
    .unwrap();
    assert_eq!(in_a, 1, "domain a sees only its own service");
}
