//! Whole trajectories as one zero-copy slice sample with a user header: 20 000 samples with
//! tight QoS, and the production service at its 30 000-sample capacity. Both print the shared
//! memory they use (`cargo test -p bilbo-shm-types --test trajectory_slice -- --nocapture`).
// Helpers outside #[test] fns unwrap too: a failed set-up is a failed test.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::trajectory::MIN_TRAJECTORY_SAMPLES;
use bilbo_shm_types::*;
use common::{TestDomain, samples};
use iceoryx2::prelude::*;

const SAMPLE_BYTES: u64 = size_of::<BimanualSample>() as u64;

fn print_report(label: &str, d: &TestDomain) -> (u64, u64) {
    println!("{label}: /dev/shm files of domain {}", d.prefix);
    let (mut len, mut alloc) = (0, 0);
    for (name, l, a) in d.shm_report() {
        println!("  {name}: {l} B apparent, {a} B allocated");
        len += l;
        alloc += a;
    }
    println!(
        "  total: {len} B apparent ({:.2} MB), {alloc} B allocated ({:.2} MB)",
        len as f64 / 1e6,
        alloc as f64 / 1e6
    );
    (len, alloc)
}

/// The largest file of the domain: the publisher's data segment.
fn data_segment_bytes(d: &TestDomain) -> u64 {
    d.shm_report().iter().map(|(_, l, _)| *l).max().unwrap_or(0)
}

#[test]
fn twenty_thousand_samples_with_a_user_header_arrive_intact() {
    const N: usize = 20_000;
    let d = TestDomain::new();
    let control = d.second_node();
    // Tight QoS: one subscriber with one buffered and one borrowed sample, no history, one loan:
    // 1·(1+1)+0+1 = 3 chunks of 20 000 · 224 B.
    let svc = d
        .node()
        .service_builder(d.names.trajectory())
        .publish_subscribe::<[BimanualSample]>()
        .user_header::<TrajectoryHeader>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(true)
        .create()
        .unwrap();
    let publisher = svc
        .publisher_builder()
        .initial_max_slice_len(N)
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(1)
        .create()
        .unwrap();
    let subscriber = control
        .service_builder(d.names.trajectory())
        .publish_subscribe::<[BimanualSample]>()
        .user_header::<TrajectoryHeader>()
        .open()
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();

    let (header, sent) = samples::trajectory(N);
    validate_trajectory(&header, &sent).unwrap();
    let mut loan = publisher.loan_slice_uninit(N).unwrap();
    *loan.user_header_mut() = header;
    let loan = loan.write_from_fn(|i| sent[i]);
    assert_eq!(loan.send().unwrap(), 1);

    let sample = subscriber.receive().unwrap().expect("the trajectory");
    assert_eq!(*sample.user_header(), header);
    assert_eq!(sample.payload().len(), N);
    assert_eq!(sample.header().number_of_elements(), N as u64);
    validate_trajectory(sample.user_header(), sample.payload()).unwrap();
    assert!(
        sample.payload() == &sent[..],
        "every sample arrives bit for bit"
    );

    // More than the publisher was sized for is refused at loan time, not truncated.
    assert!(publisher.loan_slice_uninit(N + 1).is_err());

    let chunks = 3;
    let (_, _) = print_report("tight QoS, 20 000 samples", &d);
    let data = data_segment_bytes(&d);
    let payload = chunks * N as u64 * SAMPLE_BYTES;
    println!(
        "  data segment {data} B = {:.4} × the {chunks} chunks' payload ({payload} B)",
        data as f64 / payload as f64
    );
    assert!(
        data >= payload,
        "the data segment holds {chunks} full chunks"
    );
    assert!(
        data < payload + payload / 50,
        "and little more (headers, alignment)"
    );
}

#[test]
fn the_production_trajectory_service_holds_a_full_plan_while_the_next_arrives() {
    let d = TestDomain::new();
    let control = d.second_node();
    let svc = open::trajectory(d.node(), &d.names).unwrap();
    let publisher = open::trajectory_publisher(&svc).unwrap();
    let subscriber = open::trajectory(&control, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();

    let publish = |plan_id: u64, n: usize| {
        let (mut header, sent) = samples::trajectory(n);
        header.plan_id = plan_id;
        let mut loan = publisher.loan_slice_uninit(n).unwrap();
        *loan.user_header_mut() = header;
        loan.write_from_fn(|i| sent[i]).send().unwrap()
    };

    assert_eq!(publish(1, MAX_TRAJECTORY_SAMPLES), 1);
    let running = subscriber.receive().unwrap().expect("plan 1");
    validate_trajectory(running.user_header(), running.payload()).unwrap();
    assert_eq!(running.payload().len(), MAX_TRAJECTORY_SAMPLES);

    // The control keeps plan 1 borrowed (it is streaming it) and still receives plan 2.
    assert_eq!(publish(2, MIN_TRAJECTORY_SAMPLES), 1);
    let next = subscriber.receive().unwrap().expect("plan 2");
    validate_trajectory(next.user_header(), next.payload()).unwrap();
    assert_eq!(
        (running.user_header().plan_id, next.user_header().plan_id),
        (1, 2)
    );
    let (_, first_again) = samples::trajectory(MAX_TRAJECTORY_SAMPLES);
    assert!(
        running.payload() == &first_again[..],
        "plan 1 unchanged while plan 2 arrived"
    );

    assert!(
        publisher
            .loan_slice_uninit(MAX_TRAJECTORY_SAMPLES + 1)
            .is_err()
    );

    let chunks = qos::TRAJECTORY.preallocated_chunks() as u64;
    print_report(
        "production QoS (qos::TRAJECTORY), 30 000-sample capacity",
        &d,
    );
    let data = data_segment_bytes(&d);
    let payload = chunks * MAX_TRAJECTORY_SAMPLES as u64 * SAMPLE_BYTES;
    println!(
        "  data segment {data} B = {:.4} × the {chunks} chunks' payload ({payload} B)",
        data as f64 / payload as f64
    );
    assert!(data >= payload);
    assert!(data < payload + payload / 50);
}
