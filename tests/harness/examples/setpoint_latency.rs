//! One-way setpoint latency: the control's path (a `JointSetpoint` written to an iceoryx2
//! blackboard, read by a polling reader in another thread) beside a Unix-domain datagram socket
//! carrying the same 2.4 kB setpoint, in the same run, at 1 kHz.
//!
//! The writer stamps each setpoint with CLOCK_MONOTONIC right before it publishes; the reader
//! stamps it when it first sees it. The blackboard reader polls (as bilbo-arm does, once per
//! tick — here continuously, to measure the transport rather than the poll period); the socket
//! reader blocks in `recv`. Prints p50/p99/p99.9/max (µs) of both and the ratio.
//!
//! `cargo run --release -p bilbo-harness --example setpoint_latency -- --seconds 10`
#![allow(clippy::unwrap_used)]

use std::os::unix::net::UnixDatagram;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use bilbo_process::{create_node, monotonic_ns, rt};
use bilbo_shm_types::domain::unique_test_prefix;
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{Arm, JointSetpoint, ServiceNames, open};

fn percentiles(mut v: Vec<u64>) -> [f64; 4] {
    v.sort_unstable();
    let q = |p: f64| v[((p * v.len() as f64) as usize).min(v.len() - 1)] as f64 / 1e3;
    [q(0.5), q(0.99), q(0.999), *v.last().unwrap() as f64 / 1e3]
}

fn setpoint(seq: u64) -> JointSetpoint {
    let mut sp = JointSetpoint::UNSET;
    sp.seq = seq;
    sp.t_ns = monotonic_ns();
    sp
}

fn main() {
    let seconds: u64 = std::env::args()
        .skip_while(|a| a != "--seconds")
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let n = seconds * 1000;
    let domain = unique_test_prefix();
    let names = ServiceNames::new("bilbo").unwrap();

    // --- iceoryx2 blackboard ---------------------------------------------------------------
    let ready = Arc::new(AtomicBool::new(false));
    let reader = {
        let (domain, names, ready) = (domain.clone(), names.clone(), Arc::clone(&ready));
        std::thread::spawn(move || {
            let node = create_node(Some(&domain), "reader").unwrap();
            let board = loop {
                if let Ok(b) = open::open_setpoint_blackboard(&node, &names, Arm::Left) {
                    break b;
                }
                std::thread::sleep(Duration::from_millis(1));
            };
            let r = board.reader_builder().create().unwrap();
            let entry = r.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
            ready.store(true, Ordering::Release);
            let mut last = 0;
            let mut lat = Vec::with_capacity(n as usize);
            while lat.len() < n as usize {
                let sp = *entry.get();
                if sp.seq != last {
                    let now = monotonic_ns();
                    last = sp.seq;
                    lat.push(now.saturating_sub(sp.t_ns));
                }
            }
            lat
        })
    };
    let node = create_node(Some(&domain), "writer").unwrap();
    let board = open::create_setpoint_blackboard(&node, &names, Arm::Left).unwrap();
    let w = board.writer_builder().create().unwrap();
    let entry = w.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
    while !ready.load(Ordering::Acquire) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut next = monotonic_ns() + 1_000_000;
    for seq in 1..=n + 100 {
        rt::sleep_until_ns(next);
        next += 1_000_000;
        entry.update_with_copy(setpoint(seq));
    }
    let bb = percentiles(reader.join().unwrap());
    drop(entry);
    drop(w);
    drop(board);
    drop(node);
    let _ = bilbo_shm_types::domain::remove_global_mgmt_files(&domain);

    // --- Unix datagram socket --------------------------------------------------------------
    let (tx, rx) = UnixDatagram::pair().unwrap();
    let size = std::mem::size_of::<JointSetpoint>();
    let reader = std::thread::spawn(move || {
        let mut buf = vec![0u8; size];
        let mut lat = Vec::with_capacity(n as usize);
        while lat.len() < n as usize {
            let got = rx.recv(&mut buf).unwrap();
            let now = monotonic_ns();
            assert_eq!(got, size);
            let t = u64::from_ne_bytes(buf[16..24].try_into().unwrap());
            lat.push(now.saturating_sub(t));
        }
        lat
    });
    let mut next = monotonic_ns() + 1_000_000;
    let mut buf = vec![0u8; size];
    for seq in 1..=n {
        rt::sleep_until_ns(next);
        next += 1_000_000;
        let sp = setpoint(seq);
        // Same bytes as the blackboard carries: seq at 8..16, t_ns at 16..24 (repr(C)).
        buf[8..16].copy_from_slice(&sp.seq.to_ne_bytes());
        buf[16..24].copy_from_slice(&sp.t_ns.to_ne_bytes());
        tx.send(&buf).unwrap();
    }
    let uds = percentiles(reader.join().unwrap());

    println!("one-way setpoint latency, {n} setpoints of {size} B at 1 kHz (µs):");
    println!(
        "  iceoryx2 blackboard (polling reader)  p50 {:.2} p99 {:.2} p99.9 {:.2} max {:.1}",
        bb[0], bb[1], bb[2], bb[3]
    );
    println!(
        "  Unix datagram socket (blocking recv)  p50 {:.2} p99 {:.2} p99.9 {:.2} max {:.1}",
        uds[0], uds[1], uds[2], uds[3]
    );
    println!(
        "  ratio blackboard/socket: p50 {:.2}, p99 {:.2}",
        bb[0] / uds[0].max(1e-3),
        bb[1] / uds[1].max(1e-3)
    );
}
