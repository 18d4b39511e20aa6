//! The real BILBO demonstration and malformed variants of it (built here from the real file, so
#![allow(clippy::unwrap_used)]
//! the malformations sit in a genuine Motive layout).

use bilbo_mocap::{
    EdgeRule, ErrorKind, GapRule, LengthUnit, Location, MarkerOptions, MocapError,
    RigidBodyOptions, read_motive_csv, read_motive_marker_csv,
};
use std::path::{Path, PathBuf};

const DEMO: &str = "bilbo-demo/10l_bag_flip.csv";

fn demo_lines(test: &str) -> Option<Vec<String>> {
    let path = bilbo_testdata::data_file(test, DEMO)?;
    let text = std::fs::read_to_string(path).expect("the demo file is text");
    Some(text.lines().map(str::to_string).collect())
}

/// Writes `lines` (CRLF, as Motive does) to a temporary file.
fn write_variant(dir: &tempfile::TempDir, name: &str, lines: &[String]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, lines.join("\r\n") + "\r\n").expect("temp file is writable");
    path
}

fn read_two_hands(path: &Path) -> Result<bilbo_mocap::RigidBodyRecording, MocapError> {
    read_motive_csv(path, &RigidBodyOptions::two_hands())
}

/// Replaces cell `column` (1-based) of line `line` (1-based).
fn set_cell(lines: &mut [String], line: usize, column: usize, value: &str) {
    let mut cells: Vec<String> = lines[line - 1].split(',').map(str::to_string).collect();
    cells[column - 1] = value.to_string();
    lines[line - 1] = cells.join(",");
}

#[test]
fn the_real_demonstration_parses() {
    let Some(path) = bilbo_testdata::data_file("the_real_demonstration_parses", DEMO) else {
        return;
    };
    let rec = read_two_hands(&path).unwrap();
    assert_eq!(rec.frame_count(), 601);
    assert_eq!(rec.bodies.len(), 2);
    assert_eq!(rec.rate_hz, 120.0);
    assert_eq!(rec.first_frame_number, 0);
    assert!((rec.duration_s() - 5.0).abs() < 1e-12);
    assert_eq!(rec.provenance.source_length_unit, LengthUnit::Meters);
    assert_eq!(
        rec.provenance.trimmed_leading + rec.provenance.trimmed_trailing,
        0
    );
    assert!(rec.provenance.filled_gaps.is_empty());
    // First data row, line 8: left_hand 0.103528,-0.035929,0.105563,-0.988356, 2.098199,1.186764,2.402652.
    let left = rec.body("left_hand").unwrap().frames[0].unwrap();
    let q = left.rotation.quaternion();
    assert!((q.i - 0.103528).abs() < 1e-6 && (q.w + 0.988356).abs() < 1e-6);
    assert!(
        (left.translation.vector - nalgebra::Vector3::new(2.098199, 1.186764, 2.402652)).norm()
            < 1e-12
    );
    // Last row, right_hand position 2.445005,1.106054,2.438317.
    let right = rec.body("right_hand").unwrap().frames[600].unwrap();
    assert!(
        (right.translation.vector - nalgebra::Vector3::new(2.445005, 1.106054, 2.438317)).norm()
            < 1e-12
    );
    rec.validate().unwrap();
}

#[test]
fn bodies_are_found_by_name_in_any_order_and_alone() {
    let Some(path) = bilbo_testdata::data_file("bodies_are_found_by_name", DEMO) else {
        return;
    };
    let rec = read_motive_csv(
        &path,
        &RigidBodyOptions::bodies(["right_hand", "left_hand"]),
    )
    .unwrap();
    assert_eq!(rec.bodies[0].name, "right_hand");
    let one = read_motive_csv(&path, &RigidBodyOptions::bodies(["right_hand"])).unwrap();
    assert_eq!(one.bodies[0], rec.bodies[0]);
}

#[test]
fn a_truncated_row_names_its_line_and_first_missing_column() {
    let Some(mut lines) = demo_lines("a_truncated_row") else {
        return;
    };
    // Line 108 is frame 100; cut it after the left hand's 7 values (9 cells).
    let cut: Vec<&str> = lines[107].split(',').take(9).collect();
    lines[107] = cut.join(",");
    let dir = tempfile::tempdir().unwrap();
    let err = read_two_hands(&write_variant(&dir, "truncated.csv", &lines)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 108,
            column: 10
        }
    );
    assert!(
        matches!(
            err.kind,
            ErrorKind::TruncatedRow {
                cells: 9,
                expected: 16
            }
        ),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("truncated.csv: line 108, column 10"),
        "{err}"
    );
}

#[test]
fn a_non_numeric_cell_names_its_line_and_column() {
    let Some(mut lines) = demo_lines("a_non_numeric_cell") else {
        return;
    };
    set_cell(&mut lines, 200, 14, "abc");
    let dir = tempfile::tempdir().unwrap();
    let err = read_two_hands(&write_variant(&dir, "abc.csv", &lines)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 200,
            column: 14
        }
    );
    assert!(
        matches!(&err.kind, ErrorKind::NotANumber { cell } if cell == "abc"),
        "{err}"
    );
    // "NaN" parses as a float but is not a measurement.
    set_cell(&mut lines, 200, 14, "NaN");
    let err = read_two_hands(&write_variant(&dir, "nan.csv", &lines)).unwrap_err();
    assert!(matches!(err.kind, ErrorKind::NonFinite { .. }), "{err}");
}

#[test]
fn a_missing_hand_lists_the_bodies_that_are_there() {
    let Some(lines) = demo_lines("a_missing_hand") else {
        return;
    };
    // Drop the right hand's 7 columns (columns 10..=16) from every line.
    let dropped: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.clone();
            }
            l.split(',').take(9).collect::<Vec<_>>().join(",")
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let err = read_two_hands(&write_variant(&dir, "left_only.csv", &dropped)).unwrap_err();
    match &err.kind {
        ErrorKind::MissingBody { name, available } => {
            assert_eq!(name, "right_hand");
            assert_eq!(available, &vec!["left_hand".to_string()]);
        }
        other => panic!("unexpected {other:?}"),
    }
    // The remaining body still reads.
    let left = read_motive_csv(
        write_variant(&dir, "left_only.csv", &dropped),
        &RigidBodyOptions::bodies(["left_hand"]),
    )
    .unwrap();
    assert_eq!(left.frame_count(), 601);
}

#[test]
fn millimetres_are_converted_and_unknown_or_wrong_units_are_rejected() {
    let Some(lines) = demo_lines("units") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let original = read_two_hands(&write_variant(&dir, "m.csv", &lines)).unwrap();

    // A genuine millimetre export: unit in the header and positions x1000.
    let mut mm = lines.clone();
    mm[0] = mm[0].replace("Length Units,Meters", "Length Units,Millimeters");
    for line in mm.iter_mut().skip(7) {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        for c in [6, 7, 8, 13, 14, 15] {
            let v: f64 = cells[c].parse().unwrap();
            cells[c] = format!("{:.3}", v * 1000.0);
        }
        *line = cells.join(",");
    }
    let converted = read_two_hands(&write_variant(&dir, "mm.csv", &mm)).unwrap();
    assert_eq!(
        converted.provenance.source_length_unit,
        LengthUnit::Millimeters
    );
    for (a, b) in original.bodies.iter().zip(&converted.bodies) {
        for (pa, pb) in a.frames.iter().zip(&b.frames) {
            let d = (pa.unwrap().translation.vector - pb.unwrap().translation.vector).norm();
            assert!(d < 1e-9, "{d}");
        }
    }

    // Millimetre values under a "Meters" header: implausible positions, named at the first cell.
    let mut mislabelled = mm.clone();
    mislabelled[0] = lines[0].clone();
    let err = read_two_hands(&write_variant(&dir, "mislabelled.csv", &mislabelled)).unwrap_err();
    assert_eq!(err.location, Location::Cell { line: 8, column: 7 });
    assert!(
        matches!(err.kind, ErrorKind::ImplausiblePosition { .. }),
        "{err}"
    );

    // An unsupported unit: named at the value's cell on line 1.
    let mut inches = lines.clone();
    inches[0] = inches[0].replace("Length Units,Meters", "Length Units,Inches");
    let err = read_two_hands(&write_variant(&dir, "inches.csv", &inches)).unwrap_err();
    assert!(
        matches!(&err.kind, ErrorKind::UnsupportedLengthUnit { unit } if unit == "Inches"),
        "{err}"
    );
    let column = lines[0].split(',').position(|c| c == "Meters").unwrap() + 1;
    assert_eq!(err.location, Location::Cell { line: 1, column });
}

#[test]
fn euler_rotations_are_rejected() {
    let Some(mut lines) = demo_lines("euler") else {
        return;
    };
    lines[0] = lines[0].replace("Rotation Type,Quaternion", "Rotation Type,XYZ");
    let dir = tempfile::tempdir().unwrap();
    let err = read_two_hands(&write_variant(&dir, "euler.csv", &lines)).unwrap_err();
    assert!(
        matches!(&err.kind, ErrorKind::UnsupportedRotationType { rotation_type } if rotation_type == "XYZ"),
        "{err}"
    );
}

/// Empties the right hand's cells (columns 10..=16) in lines `from..=to` (1-based).
fn occlude_right_hand(lines: &mut [String], from: usize, to: usize) {
    for line in from..=to {
        for column in 10..=16 {
            set_cell(lines, line, column, "");
        }
    }
}

#[test]
fn a_short_gap_is_filled_and_a_long_gap_is_an_error_at_its_first_line() {
    let Some(lines) = demo_lines("gaps") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let original = read_two_hands(&write_variant(&dir, "orig.csv", &lines)).unwrap();

    let mut short = lines.clone();
    occlude_right_hand(&mut short, 300, 311); // 12 frames: frames 292..=303
    let filled = read_two_hands(&write_variant(&dir, "short.csv", &short)).unwrap();
    assert_eq!(filled.frame_count(), 601);
    assert_eq!(filled.provenance.filled_gaps.len(), 1);
    assert_eq!(filled.provenance.filled_gaps[0].first_index, 292);
    assert_eq!(filled.provenance.filled_gaps[0].frames, 12);
    // Interpolated, not copied: within the motion's 0.1 s excursion of the real samples.
    let real = &original.bodies[1].frames;
    let interp = &filled.bodies[1].frames;
    for i in 292..304 {
        let d =
            (real[i].unwrap().translation.vector - interp[i].unwrap().translation.vector).norm();
        assert!(d < 0.05, "frame {i}: {d} m");
    }
    assert_eq!(interp[291], real[291]);
    assert_eq!(interp[304], real[304]);

    let mut long = lines.clone();
    occlude_right_hand(&mut long, 300, 312); // 13 frames
    let err = read_two_hands(&write_variant(&dir, "long.csv", &long)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 300,
            column: 10
        }
    );
    assert!(
        matches!(&err.kind, ErrorKind::GapTooLong { body, frames: 13, max_frames: 12 } if body == "right_hand"),
        "{err}"
    );
}

#[test]
fn missing_ends_are_trimmed_by_default_and_rejected_on_request() {
    let Some(mut lines) = demo_lines("edges") else {
        return;
    };
    occlude_right_hand(&mut lines, 8, 12); // frames 0..=4
    let dir = tempfile::tempdir().unwrap();
    let path = write_variant(&dir, "late_start.csv", &lines);
    let rec = read_two_hands(&path).unwrap();
    assert_eq!(rec.frame_count(), 596);
    assert_eq!(rec.first_frame_number, 5);
    assert_eq!(rec.provenance.trimmed_leading, 5);
    let mut options = RigidBodyOptions::two_hands();
    options.gap_rule = GapRule {
        edges: EdgeRule::Reject,
        ..GapRule::default()
    };
    let err = read_motive_csv(&path, &options).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 8,
            column: 10
        }
    );
    assert!(
        matches!(err.kind, ErrorKind::MissingAtEdge { frames: 5, .. }),
        "{err}"
    );
}

#[test]
fn fewer_frames_than_needed_is_an_error() {
    let Some(lines) = demo_lines("few_frames") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_variant(&dir, "short_take.csv", &lines[..10]);
    let mut options = RigidBodyOptions::two_hands();
    options.min_frames = 120;
    let err = read_motive_csv(&path, &options).unwrap_err();
    assert!(
        matches!(
            err.kind,
            ErrorKind::TooFewFrames {
                found: 3,
                needed: 120
            }
        ),
        "{err}"
    );
    // A header with no data rows at all.
    let err = read_two_hands(&write_variant(&dir, "no_rows.csv", &lines[..7])).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::TooFewFrames { found: 0, .. }),
        "{err}"
    );
}

#[test]
fn header_problems_name_the_row() {
    let Some(lines) = demo_lines("header") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // No "Frame" row: an export without header information, or a cut file.
    let no_names: Vec<String> = lines
        .iter()
        .filter(|l| !l.starts_with("Frame,"))
        .cloned()
        .collect();
    let err = read_two_hands(&write_variant(&dir, "no_frame_row.csv", &no_names)).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::MissingHeaderRow { .. }),
        "{err}"
    );
    // Not a Motive file at all.
    let mut other = lines.clone();
    other[0] = "time,x,y,z".into();
    let err = read_two_hands(&write_variant(&dir, "other.csv", &other)).unwrap_err();
    assert_eq!(err.location, Location::Cell { line: 1, column: 1 });
    assert!(matches!(err.kind, ErrorKind::NotMotiveCsv { .. }), "{err}");
    // A skipped frame number.
    let mut skipped = lines.clone();
    skipped.remove(50);
    let err = read_two_hands(&write_variant(&dir, "skipped.csv", &skipped)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 51,
            column: 1
        }
    );
    assert!(
        matches!(
            err.kind,
            ErrorKind::FrameNumberNotConsecutive {
                previous: 42,
                found: 44
            }
        ),
        "{err}"
    );
    // A time that disagrees with the frame rate.
    let mut late = lines.clone();
    set_cell(&mut late, 60, 2, "0.6");
    let err = read_two_hands(&write_variant(&dir, "late.csv", &late)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 60,
            column: 2
        }
    );
    assert!(matches!(err.kind, ErrorKind::TimeMismatch { .. }), "{err}");
}

#[test]
fn extra_header_lines_and_statistics_columns_are_tolerated() {
    let Some(lines) = demo_lines("layout") else {
        return;
    };
    // Blank lines inside the header and a "Mean Marker Error" column after each rigid body, as
    // Motive writes with quality statistics enabled.
    let mut with_stats: Vec<String> = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        if i == 0 {
            with_stats.push(line.clone());
            with_stats.push(String::new());
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() < 16 {
            with_stats.push(line.clone());
            continue;
        }
        let extra = match i {
            2 => "Rigid Body",
            3 => "stat",
            4 => "\"1\"",
            5 => "Mean Marker Error",
            6 => "",
            _ => "0.000412",
        };
        let name = |s: &str| {
            if i == 3 {
                s.replace("stat", "")
            } else {
                s.to_string()
            }
        };
        let mut out: Vec<String> = cells[..9].iter().map(|s| s.to_string()).collect();
        out.push(name(if i == 3 { cells[2] } else { extra }));
        out.extend(cells[9..16].iter().map(|s| s.to_string()));
        out.push(name(if i == 3 { cells[9] } else { extra }));
        with_stats.push(out.join(","));
    }
    let dir = tempfile::tempdir().unwrap();
    let base = read_two_hands(&write_variant(&dir, "base.csv", &lines)).unwrap();
    let stats = read_two_hands(&write_variant(&dir, "stats.csv", &with_stats)).unwrap();
    assert_eq!(base.bodies, stats.bodies);
}

#[test]
fn a_marker_export_is_read_with_occlusions() {
    let dir = tempfile::tempdir().unwrap();
    let lines = [
        "Format Version,1.22,Take Name,bag,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,Total Exported Frames,3,Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global",
        "",
        ",,Marker,Marker,Marker,Marker,Marker,Marker,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker",
        ",,rim_1,rim_1,rim_1,Unlabeled 1001,Unlabeled 1001,Unlabeled 1001,left_hand:Marker1,left_hand:Marker1,left_hand:Marker1",
        ",,\"A1\",\"A1\",\"A1\",\"U1\",\"U1\",\"U1\",\"B1\",\"B1\",\"B1\"",
        ",,Position,Position,Position,Position,Position,Position,Position,Position,Position",
        "Frame,Time (Seconds),X,Y,Z,X,Y,Z,X,Y,Z",
        "0,0.000000,100.0,200.0,300.0,1.0,2.0,3.0,9,9,9",
        "1,0.008333,101.0,201.0,301.0,,,,9,9,9",
        "2,0.016667,,,,4.0,5.0,6.0,9,9,9",
    ]
    .map(str::to_string);
    let path = write_variant(&dir, "markers.csv", &lines);
    let rec = read_motive_marker_csv(&path, &MarkerOptions::default()).unwrap();
    assert_eq!(rec.labels, vec!["rim_1", "Unlabeled 1001"]);
    assert_eq!(rec.rate_hz, 120.0);
    assert_eq!(rec.frames.len(), 3);
    assert_eq!(rec.frames[0].markers[0], Some([0.1, 0.2, 0.3]));
    assert_eq!(rec.frames[1].markers[1], None);
    assert_eq!(
        rec.frames[2].visible().collect::<Vec<_>>(),
        vec![[0.004, 0.005, 0.006]]
    );
    let labelled = read_motive_marker_csv(
        &path,
        &MarkerOptions {
            include_unlabeled: false,
            include_rigid_body_markers: true,
            ..MarkerOptions::default()
        },
    )
    .unwrap();
    assert_eq!(labelled.labels, vec!["rim_1", "left_hand:Marker1"]);
    // A marker with two of three coordinates.
    let mut partial = lines.clone();
    partial[8] = "1,0.008333,101.0,,301.0,,,,9,9,9".into();
    let err = read_motive_marker_csv(
        write_variant(&dir, "partial.csv", &partial),
        &MarkerOptions::default(),
    )
    .unwrap_err();
    assert_eq!(err.location, Location::Cell { line: 9, column: 4 });
    assert!(matches!(err.kind, ErrorKind::PartialMarker { .. }), "{err}");
}

#[test]
fn a_rigid_body_with_half_its_values_is_an_error() {
    let Some(mut lines) = demo_lines("partial") else {
        return;
    };
    set_cell(&mut lines, 400, 5, "");
    let dir = tempfile::tempdir().unwrap();
    let err = read_two_hands(&write_variant(&dir, "partial.csv", &lines)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 400,
            column: 5
        }
    );
    assert!(matches!(err.kind, ErrorKind::PartialSample { .. }), "{err}");
    set_cell(&mut lines, 400, 5, "0.9");
    let err = read_two_hands(&write_variant(&dir, "norm.csv", &lines)).unwrap_err();
    assert_eq!(
        err.location,
        Location::Cell {
            line: 400,
            column: 3
        }
    );
    assert!(
        matches!(err.kind, ErrorKind::NotUnitQuaternion { .. }),
        "{err}"
    );
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let err = read_two_hands(Path::new("/nonexistent/demo.csv")).unwrap_err();
    assert_eq!(err.location, Location::File);
    assert!(matches!(err.kind, ErrorKind::Io(_)));
    assert!(
        err.to_string().starts_with("/nonexistent/demo.csv"),
        "{err}"
    );
}
