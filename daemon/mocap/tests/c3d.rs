//! C3D round trips through c3dio, and malformed C3D files.
#![allow(clippy::unwrap_used)]

use bilbo_mocap::{
    ErrorKind, LengthUnit, Location, MarkerFrame, MarkerOptions, MarkerRecording, Pose, Provenance,
    RigidBodyOptions, RigidBodyRecording, RigidBodyTrack, read_c3d_markers, read_c3d_rigid_bodies,
    read_motive_csv, write_c3d_markers, write_c3d_rigid_bodies,
};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn markers(frames: usize) -> MarkerRecording {
    MarkerRecording {
        rate_hz: 120.0,
        labels: vec!["rim_1".into(), "rim_2".into(), "Unlabeled 1001".into()],
        frames: (0..frames)
            .map(|i| {
                let t = i as f64 / 120.0;
                MarkerFrame {
                    frame_number: 1 + i as u64,
                    time_s: t,
                    markers: vec![
                        Some([1.0 + t, 0.5, 2.25]),
                        if i % 7 == 3 {
                            None
                        } else {
                            Some([-0.3, 1.2 * t, 0.8])
                        },
                        Some([0.0, 0.0, 0.0]), // a real point at the origin is not "missing"
                    ],
                }
            })
            .collect(),
        source_length_unit: LengthUnit::Meters,
    }
}

#[test]
fn a_marker_recording_round_trips_with_its_occlusions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.c3d");
    let original = markers(50);
    write_c3d_markers(&path, &original).unwrap();
    let back = read_c3d_markers(&path, &MarkerOptions::default()).unwrap();
    assert_eq!(back.labels, original.labels);
    assert_eq!(back.rate_hz, 120.0);
    assert_eq!(back.source_length_unit, LengthUnit::Millimeters);
    assert_eq!(back.frames.len(), 50);
    for (a, b) in original.frames.iter().zip(&back.frames) {
        assert_eq!(a.frame_number, b.frame_number);
        for (pa, pb) in a.markers.iter().zip(&b.markers) {
            match (pa, pb) {
                (None, None) => {}
                (Some(pa), Some(pb)) => {
                    for k in 0..3 {
                        // f32 millimetres: 1e-7 relative.
                        assert!((pa[k] - pb[k]).abs() < 1e-6, "{pa:?} {pb:?}");
                    }
                }
                _ => panic!("occlusion not preserved: {pa:?} vs {pb:?}"),
            }
        }
    }
}

fn recording_from(poses: Vec<Vec<Option<Pose>>>, names: &[&str]) -> RigidBodyRecording {
    RigidBodyRecording {
        rate_hz: 120.0,
        first_frame_number: 1,
        bodies: names
            .iter()
            .zip(poses)
            .map(|(n, frames)| RigidBodyTrack {
                name: n.to_string(),
                frames,
            })
            .collect(),
        provenance: Provenance::default(),
    }
}

fn assert_same_poses(a: &RigidBodyRecording, b: &RigidBodyRecording, tol_m: f64, tol_rad: f64) {
    assert_eq!(a.frame_count(), b.frame_count());
    for (ta, tb) in a.bodies.iter().zip(&b.bodies) {
        assert_eq!(ta.name, tb.name);
        for (pa, pb) in ta.frames.iter().zip(&tb.frames) {
            let (pa, pb) = (pa.unwrap(), pb.unwrap());
            let dp = (pa.translation.vector - pb.translation.vector).norm();
            let dr = pa.rotation.angle_to(&pb.rotation);
            assert!(dp < tol_m && dr < tol_rad, "{dp} m, {dr} rad");
        }
    }
}

#[test]
fn the_real_demonstration_round_trips_through_c3d_axis_points() {
    let Some(csv) = bilbo_testdata::data_file("c3d_round_trip", "bilbo-demo/10l_bag_flip.csv")
    else {
        return;
    };
    let options = RigidBodyOptions::two_hands();
    let original = read_motive_csv(&csv, &options).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.c3d");
    write_c3d_rigid_bodies(&path, &original).unwrap();
    let back = read_c3d_rigid_bodies(&path, &options).unwrap();
    assert_eq!(back.rate_hz, 120.0);
    // Positions ~2.5 m in f32 mm: ~1e-7 m; rotations from 0.1 m arms: ~1e-5 rad.
    assert_same_poses(&original, &back, 1e-6, 2e-5);
}

#[test]
fn a_short_c3d_gap_is_filled_and_a_missing_body_is_named() {
    let pose = |i: usize| {
        Pose::from_parts(
            Translation3::new(0.01 * i as f64, 1.0, 2.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05 * i as f64),
        )
    };
    let mut frames: Vec<Option<Pose>> = (0..30).map(|i| Some(pose(i))).collect();
    for f in &mut frames[10..15] {
        *f = None;
    }
    let rec = recording_from(vec![frames], &["wand"]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wand.c3d");
    write_c3d_rigid_bodies(&path, &rec).unwrap();
    let back = read_c3d_rigid_bodies(&path, &RigidBodyOptions::bodies(["wand"])).unwrap();
    assert_eq!(back.provenance.filled_gaps.len(), 1);
    let full = recording_from(vec![(0..30).map(|i| Some(pose(i))).collect()], &["wand"]);
    // Linear/slerp interpolation of a uniform motion is exact.
    assert_same_poses(&full, &back, 1e-6, 2e-5);

    let err = read_c3d_rigid_bodies(&path, &RigidBodyOptions::bodies(["left_hand"])).unwrap_err();
    assert!(
        matches!(&err.kind, ErrorKind::MissingPoint { label, .. } if label == "left_hand_O"),
        "{err}"
    );

    let mut strict = RigidBodyOptions::bodies(["wand"]);
    strict.gap_rule.max_gap_frames = 4;
    let err = read_c3d_rigid_bodies(&path, &strict).unwrap_err();
    assert_eq!(
        err.location,
        Location::Frame {
            index: 10,
            label: Some("wand_O".into())
        }
    );
    assert!(
        matches!(err.kind, ErrorKind::GapTooLong { frames: 5, .. }),
        "{err}"
    );
}

#[test]
fn points_that_are_not_an_axis_triad_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bent.c3d");
    let mut rec = MarkerRecording {
        rate_hz: 100.0,
        labels: ["b_O", "b_X", "b_Y", "b_Z"].map(String::from).to_vec(),
        frames: Vec::new(),
        source_length_unit: LengthUnit::Meters,
    };
    for i in 0..3 {
        rec.frames.push(MarkerFrame {
            frame_number: 1 + i,
            time_s: i as f64 / 100.0,
            markers: vec![
                Some([0.0, 0.0, 0.0]),
                Some([0.1, 0.0, 0.0]),
                Some([0.05, 0.1, 0.0]), // not orthogonal to x
                Some([0.0, 0.0, 0.1]),
            ],
        });
    }
    write_c3d_markers(&path, &rec).unwrap();
    let err = read_c3d_rigid_bodies(&path, &RigidBodyOptions::bodies(["b"])).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::NotAnAxisTriad { .. }),
        "{err}"
    );
    assert_eq!(
        err.location,
        Location::Frame {
            index: 0,
            label: Some("b_O".into())
        }
    );
}

#[test]
fn malformed_c3d_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.c3d");
    write_c3d_markers(&good, &markers(20)).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    for cut in [0, 10, 511, 512, 700, 1024, 1500] {
        let path = dir.path().join(format!("cut{cut}.c3d"));
        std::fs::write(&path, &bytes[..cut.min(bytes.len())]).unwrap();
        // Either an error or (if the cut only loses whole frames) fewer frames; never a panic.
        if let Ok(rec) = read_c3d_markers(&path, &MarkerOptions::default()) {
            assert!(rec.frames.len() < 20, "cut at {cut}");
        }
    }
    let text = dir.path().join("text.c3d");
    std::fs::write(&text, "Format Version,1.22\n".repeat(100)).unwrap();
    let err = read_c3d_markers(&text, &MarkerOptions::default()).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::C3dParse(_) | ErrorKind::C3dPanicked),
        "{err}"
    );
}

#[test]
fn writing_checks_the_file_name_and_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let err = write_c3d_markers(dir.path().join("bag.csv"), &markers(3)).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::InvalidRecording { .. }),
        "{err}"
    );
    let mut bad = markers(3);
    bad.frames[1].markers.pop();
    let err = write_c3d_markers(dir.path().join("bad.c3d"), &bad).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::InvalidRecording { .. }),
        "{err}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Any pose (positions within a room, any rotation) survives the axis-point encoding.
    #[test]
    fn any_pose_round_trips(
        x in -5.0..5.0f64, y in -5.0..5.0f64, z in 0.0..3.0f64,
        ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64, angle in -3.1..3.1f64,
    ) {
        let axis = Vector3::new(ax, ay, az);
        prop_assume!(axis.norm() > 1e-3);
        let pose = Pose::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle),
        );
        let rec = recording_from(vec![vec![Some(pose); 3]], &["body"]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.c3d");
        write_c3d_rigid_bodies(&path, &rec).unwrap();
        let back = read_c3d_rigid_bodies(&path, &RigidBodyOptions::bodies(["body"])).unwrap();
        assert_same_poses(&rec, &back, 2e-6, 3e-5);
    }
}
