//! Without a robot the franka backend fails fast with an error that names the address. Only
//! 127.0.0.1 is contacted.

use std::net::TcpListener;
use std::sync::mpsc;
use std::time::Duration;

use bilbo_arm::{ArmError, FrankaConfig, FrankaRobot};
use bilbo_config::RobotModel;

/// A local port with nothing listening on it.
fn closed_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind an ephemeral port");
    let port = l.local_addr().expect("local addr").port();
    drop(l);
    port
}

#[test]
fn connecting_to_a_closed_port_fails_fast_naming_the_address() {
    let port = closed_port();
    let address = format!("127.0.0.1:{port}");
    for model in [RobotModel::Fer, RobotModel::Fr3] {
        let mut config = FrankaConfig::new(address.clone(), model);
        config.connect_timeout = Duration::from_millis(500);
        // On its own thread, so that a hang fails the test instead of blocking it forever.
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(FrankaRobot::connect(&config).map(|_| ()));
        });
        let result = rx
            .recv_timeout(Duration::from_secs(20))
            .expect("connect must not hang");
        let e = result.expect_err("nothing listens there");
        assert!(matches!(e, ArmError::Unreachable { .. }), "{e:?}");
        let text = e.to_string();
        assert!(text.contains(&address), "{text}");
        assert!(text.contains("refused"), "{text}");
    }
}

#[test]
fn a_host_name_is_refused_before_any_lookup() {
    let config = FrankaConfig::new("franka-left.invalid", RobotModel::Fr3);
    let e = FrankaRobot::connect(&config).unwrap_err();
    assert!(matches!(e, ArmError::InvalidAddress { .. }), "{e:?}");
    assert!(e.to_string().contains("franka-left.invalid"));
}
