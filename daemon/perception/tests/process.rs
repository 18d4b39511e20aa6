//! The process end to end: `bilbo-perception` as a child process in a test-only iceoryx2
//! domain, marker frames published by the test, bag metrics received by the test.

mod common;

use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use bilbo_perception::to_wire;
use bilbo_shm_types::domain::{domain_config, remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::{BagMetricsMsg, MarkerFrame, MarkerSource, ServiceNames, open, qos};
use common::round_rim;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{NodeBuilder, PortFactory, ipc};

/// Long enough for a loaded CI machine to start the process and open its services.
const TIMEOUT: Duration = Duration::from_secs(30);

/// The child process; dropping it (also when a test assertion fails) kills and reaps it.
struct ChildGuard(Option<Child>);

impl ChildGuard {
    fn pid(&self) -> u32 {
        self.0.as_ref().expect("child until terminate").id()
    }

    fn still_running(&mut self) -> bool {
        let child = self.0.as_mut().expect("child until terminate");
        child.try_wait().expect("query child").is_none()
    }

    /// SIGTERM, then reap with a deadline (SIGKILL after it).
    fn terminate(mut self) -> Option<ExitStatus> {
        let mut child = self.0.take().expect("child until terminate");
        let sent = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .expect("run kill");
        assert!(sent.success(), "kill -TERM failed");
        let deadline = Instant::now() + TIMEOUT;
        while Instant::now() < deadline {
            if let Some(status) = child.try_wait().expect("query child") {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
        let _ = child.wait();
        None
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Removes the domain's global_mgmt file at the end, also when the test fails.
struct DomainCleanup(String);

impl Drop for DomainCleanup {
    fn drop(&mut self) {
        let _ = remove_global_mgmt_files(&self.0);
    }
}

fn receive_one(subscriber: &Subscriber<ipc::Service, BagMetricsMsg, ()>) -> BagMetricsMsg {
    let deadline = Instant::now() + TIMEOUT;
    while Instant::now() < deadline {
        if let Some(sample) = subscriber.receive().expect("receive bag metrics") {
            return *sample;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no BagMetricsMsg within {TIMEOUT:?}");
}

fn frame(n: u64, points: &[[f64; 3]]) -> MarkerFrame {
    MarkerFrame::from_points(n, 1_000_000 * n, MarkerSource::Sim, points).expect("fits")
}

#[test]
fn marker_frames_in_bag_metrics_out_bad_frames_dropped() {
    let prefix = unique_test_prefix();
    let _cleanup = DomainCleanup(prefix.clone());
    let config = domain_config(&prefix).unwrap();
    let names = ServiceNames::new("bilbo").unwrap();

    // Declared before the node and ports so that it is dropped (killed and reaped) after them
    // only on the failure path; the success path terminates it explicitly below.
    let mut child = ChildGuard(Some(
        Command::new(env!("CARGO_BIN_EXE_bilbo-perception"))
            .args(["--domain", &prefix, "--prefix", "bilbo", "--bag", "B"])
            .stdin(Stdio::null())
            .spawn()
            .unwrap(),
    ));

    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .unwrap();
    let metrics_service = open::bag_metrics(&node, &names).unwrap();
    let subscriber = metrics_service.subscriber_builder().create().unwrap();
    let marker_service = open::markers(&node, &names).unwrap();
    let publisher = open::publisher(&marker_service, &qos::MARKERS).unwrap();

    let deadline = Instant::now() + TIMEOUT;
    while marker_service.dynamic_config().number_of_subscribers() == 0 {
        assert!(child.still_running(), "bilbo-perception exited early");
        assert!(
            Instant::now() < deadline,
            "bilbo-perception did not subscribe within {TIMEOUT:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }

    let bag = BagProfile::builtin("B").unwrap();
    let cfg = MetricsConfig::default(); // = the embedded defaults' [perception.metrics]
    let check = |n: u64, points: &[[f64; 3]], got: &BagMetricsMsg| {
        let expected = compute_metrics(points, bag, &cfg).unwrap();
        assert_eq!(got.frame_number, n);
        assert_eq!(*got, to_wire(&expected, n, 1_000_000 * n));
        assert!(got.get(bilbo_shm_types::Metric::VolumeL).is_some());
    };

    for (n, scale) in [(100, 1.0), (101, 1.2), (102, 0.8)] {
        let points = round_rim(scale);
        assert_eq!(publisher.send_copy(frame(n, &points)).unwrap(), 1);
        check(n, &points, &receive_one(&subscriber));
    }

    // A NaN frame and an out-of-order frame: dropped, the process keeps running, the next
    // good frame is the next message.
    let mut nan = round_rim(1.0);
    nan[5][0] = f64::NAN;
    publisher.send_copy(frame(103, &nan)).unwrap();
    publisher.send_copy(frame(50, &round_rim(1.0))).unwrap();
    let points = round_rim(1.1);
    publisher.send_copy(frame(104, &points)).unwrap();
    check(104, &points, &receive_one(&subscriber));
    assert!(subscriber.receive().unwrap().is_none());
    assert!(child.still_running());

    let pid = child.pid();
    let status = child.terminate();
    assert!(
        status.is_some_and(|s| s.success()),
        "bilbo-perception (pid {pid}) did not exit 0 on SIGTERM: {status:?}"
    );
}
