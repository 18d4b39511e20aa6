//! The shared memory a whole stack's services take with the production QoS, one writer and one
//! reader per service, measured in /dev/shm
//! (`cargo test -p bilbo-shm-types --test shm_budget -- --nocapture`).
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::qos::PubSubQos;
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::*;
use common::TestDomain;

/// Growth of the domain's /dev/shm bytes, step by step.
struct Meter {
    last: u64,
    rows: Vec<(String, u64)>,
}

impl Meter {
    fn step(&mut self, label: &str, d: &TestDomain) {
        let now = d.shm_bytes();
        self.rows.push((label.to_owned(), now - self.last));
        self.last = now;
    }

    fn last_growth(&self) -> u64 {
        self.rows.last().map_or(0, |r| r.1)
    }
}

#[test]
fn every_production_service_with_one_writer_and_one_reader() {
    let d = TestDomain::new();
    let reader_node = d.second_node();
    let base = d.shm_bytes();
    let mut meter = Meter {
        last: base,
        rows: Vec::new(),
    };
    // Pub/sub data segments are preallocated: chunks × payload, at least.
    let check = |label: &str, grew: u64, qos: &PubSubQos, payload: usize| {
        let floor = (qos.preallocated_chunks() * payload) as u64;
        assert!(grew >= floor, "{label}: {grew} B < {floor} B of chunks");
    };

    let traj = open::trajectory(d.node(), &d.names).unwrap();
    let _tp = open::trajectory_publisher(&traj).unwrap();
    let _ts = open::trajectory(&reader_node, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    meter.step("trajectory", &d);
    check(
        "trajectory",
        meter.rows[0].1,
        &qos::TRAJECTORY,
        MAX_TRAJECTORY_SAMPLES * size_of::<BimanualSample>(),
    );

    let mut keep_boards = Vec::new();
    for arm in Arm::BOTH {
        let sp = open::create_setpoint_blackboard(d.node(), &d.names, arm).unwrap();
        let w = sp.writer_builder().create().unwrap();
        let r = open::open_setpoint_blackboard(&reader_node, &d.names, arm).unwrap();
        let rr = r.reader_builder().create().unwrap();
        // Touch the entries so their memory is in place.
        w.entry::<JointSetpoint>(&BLACKBOARD_KEY)
            .unwrap()
            .update_with_copy(JointSetpoint::UNSET);
        let _ = rr.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap().get();
        keep_boards.push((sp, w, r, rr));
        meter.step(&format!("arm/{arm}/setpoint"), &d);
        let st = open::create_arm_state_blackboard(d.node(), &d.names, arm).unwrap();
        let w = st.writer_builder().create().unwrap();
        let r = open::open_arm_state_blackboard(&reader_node, &d.names, arm).unwrap();
        let rr = r.reader_builder().create().unwrap();
        keep_boards.push((st, w, r, rr));
        meter.step(&format!("arm/{arm}/state"), &d);
    }

    let plan = open::plan(d.node(), &d.names).unwrap();
    let _ps = plan.server_builder().create().unwrap();
    let _pc = open::plan(&reader_node, &d.names)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    meter.step("plan", &d);
    let episode = open::episode(d.node(), &d.names).unwrap();
    let _es = episode.server_builder().create().unwrap();
    let _ec = open::episode(&reader_node, &d.names)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    meter.step("episode", &d);

    let metrics = open::bag_metrics(d.node(), &d.names).unwrap();
    let _mp = open::publisher(&metrics, &qos::BAG_METRICS).unwrap();
    let _ms = open::bag_metrics(&reader_node, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    meter.step("bag_metrics", &d);
    check(
        "bag_metrics",
        meter.last_growth(),
        &qos::BAG_METRICS,
        size_of::<BagMetricsMsg>(),
    );
    let markers = open::markers(d.node(), &d.names).unwrap();
    let _kp = open::publisher(&markers, &qos::MARKERS).unwrap();
    let _ks = open::markers(&reader_node, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    meter.step("markers", &d);
    check(
        "markers",
        meter.last_growth(),
        &qos::MARKERS,
        size_of::<MarkerFrame>(),
    );
    let events = open::events(d.node(), &d.names).unwrap();
    let _vp = open::publisher(&events, &qos::EVENTS).unwrap();
    let _vs = open::events(&reader_node, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    meter.step("events", &d);
    check(
        "events",
        meter.last_growth(),
        &qos::EVENTS,
        size_of::<EpisodeEvent>(),
    );
    let mut keep_hb = Vec::new();
    for p in ProcessKind::ALL {
        let hb = open::heartbeat(d.node(), &d.names, *p).unwrap();
        let hp = open::publisher(&hb, &qos::HEARTBEAT).unwrap();
        let hs = open::heartbeat(&reader_node, &d.names, *p)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        keep_hb.push((hb, hp, hs));
    }
    meter.step(
        &format!("heartbeat/* ({} processes)", ProcessKind::ALL.len()),
        &d,
    );

    println!("shared memory per service (apparent bytes in /dev/shm, production QoS):");
    for (label, bytes) in &meter.rows {
        println!("  {label:<32} {bytes:>10} B");
    }
    let total = meter.last - base;
    println!(
        "  {:<32} {total:>10} B ({:.2} MB)",
        "total",
        total as f64 / 1e6
    );
    let allocated: u64 = d.shm_report().iter().map(|(_, _, a)| a).sum();
    println!(
        "  allocated (touched) pages: {allocated} B ({:.2} MB)",
        allocated as f64 / 1e6
    );
}
