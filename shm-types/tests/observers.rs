//! The marker service admits perception, the control's recorder and three observers at once
//! (the live view, a recorder, a lab's script), and refuses a sixth reader with iceoryx2's own
//! error, so a tool that finds every slot taken is told why.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_shm_types::{MarkerFrame, MarkerSource, open, qos};
use common::TestDomain;
use iceoryx2::port::subscriber::SubscriberCreateError;

#[test]
fn the_marker_service_has_room_for_three_observers_beside_perception_and_the_control() {
    let d = TestDomain::new();
    let mocap = open::markers(d.node(), &d.names).unwrap();
    let publisher = open::publisher(&mocap, &qos::MARKERS).unwrap();
    // Every reader in its own node, as in its own process.
    let readers = [
        "perception",
        "control",
        "live view",
        "recorder",
        "python script",
    ];
    let nodes: Vec<_> = readers.iter().map(|_| d.second_node()).collect();
    let subscribers: Vec<_> = nodes
        .iter()
        .zip(readers)
        .map(|(node, who)| {
            open::markers(node, &d.names)
                .unwrap()
                .subscriber_builder()
                .create()
                .unwrap_or_else(|e| panic!("{who}: {e:?}"))
        })
        .collect();
    assert_eq!(qos::MARKERS.max_subscribers, readers.len());

    let frame =
        MarkerFrame::from_points(7, 1_000, MarkerSource::NatNet, &[[0.1, 0.2, 0.3]]).unwrap();
    publisher.send_copy(frame).unwrap();
    for (s, who) in subscribers.iter().zip(readers) {
        let got = s
            .receive()
            .unwrap()
            .unwrap_or_else(|| panic!("{who} got nothing"));
        assert_eq!(got.payload().frame_number, 7, "{who}");
    }

    let sixth = d.second_node();
    let e = open::markers(&sixth, &d.names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap_err();
    assert_eq!(e, SubscriberCreateError::ExceedsMaxSupportedSubscribers);
}
