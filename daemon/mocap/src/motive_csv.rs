//! Readers for OptiTrack Motive CSV exports: rigid bodies ([`read_motive_csv`]) and marker clouds
//! ([`read_motive_marker_csv`]). The layout rules are in [`crate::motive_table`]; missing frames
//! follow the [`crate::GapRule`].

use crate::error::{ErrorKind, Location, MocapError};
use crate::gaps::{GapFailure, apply_gap_rule};
use crate::motive_table::MotiveTable;
use crate::options::{MarkerOptions, RigidBodyOptions};
use crate::recording::{
    MarkerFrame, MarkerRecording, Pose, Provenance, RigidBodyRecording, RigidBodyTrack,
    quaternion_xyzw,
};
use nalgebra::Translation3;
use std::path::Path;

const RIGID_BODY: &str = "Rigid Body";
/// Rotation X, Y, Z, W then Position X, Y, Z: the seven values of a rigid-body sample.
const COMPONENTS: [(&str, &str, &str); 7] = [
    ("Rotation", "X", "Rotation X"),
    ("Rotation", "Y", "Rotation Y"),
    ("Rotation", "Z", "Rotation Z"),
    ("Rotation", "W", "Rotation W"),
    ("Position", "X", "Position X"),
    ("Position", "Y", "Position Y"),
    ("Position", "Z", "Position Z"),
];

/// Reads the named rigid bodies of a Motive CSV export (rotation type Quaternion; metres,
/// centimetres or millimetres, converted to metres), applies the gap rule and checks the frame
/// count. Every error names the file, line and column.
pub fn read_motive_csv(
    path: impl AsRef<Path>,
    options: &RigidBodyOptions,
) -> Result<RigidBodyRecording, MocapError> {
    let path = path.as_ref();
    let table = MotiveTable::read(path)?;
    let first_line = 1;
    match table.entry("Rotation Type") {
        None => {
            return Err(MocapError::new(
                path,
                Location::Line { line: first_line },
                ErrorKind::MissingHeaderKey {
                    key: "Rotation Type",
                },
            ));
        }
        Some((value, column)) if value != "Quaternion" => {
            return Err(MocapError::cell(
                path,
                first_line,
                column,
                ErrorKind::UnsupportedRotationType {
                    rotation_type: value.to_string(),
                },
            ));
        }
        Some(_) => {}
    }

    // Locate the seven columns of each requested body.
    let mut body_columns: Vec<[usize; 7]> = Vec::new();
    for name in &options.body_names {
        let mut columns = [0usize; 7];
        for (slot, (property, axis, component)) in COMPONENTS.iter().enumerate() {
            let found = table.find(RIGID_BODY, name, property, axis);
            match found.as_slice() {
                [one] => columns[slot] = *one,
                [] if table.find_any(RIGID_BODY, name) => {
                    return Err(MocapError::new(
                        path,
                        Location::File,
                        ErrorKind::MissingComponent {
                            body: name.clone(),
                            component,
                        },
                    ));
                }
                [] => {
                    return Err(MocapError::new(
                        path,
                        Location::File,
                        ErrorKind::MissingBody {
                            name: name.clone(),
                            available: table.names_of_kind(RIGID_BODY),
                        },
                    ));
                }
                _ => {
                    return Err(MocapError::new(
                        path,
                        Location::File,
                        ErrorKind::DuplicateBody { name: name.clone() },
                    ));
                }
            }
        }
        body_columns.push(columns);
    }

    let scale = table.length_unit.to_meters();
    let mut tracks: Vec<Vec<Option<Pose>>> =
        vec![Vec::with_capacity(table.rows.len()); body_columns.len()];
    let mut lines = Vec::with_capacity(table.rows.len());
    let mut first: Option<(u64, f64)> = None;
    let mut previous = None;
    for (line, row) in &table.rows {
        let (frame, time) = table.frame_and_time(*line, row, previous, first)?;
        first.get_or_insert((frame, time));
        previous = Some(frame);
        lines.push(*line);
        for (b, columns) in body_columns.iter().enumerate() {
            let mut values = [None; 7];
            for (slot, &column) in columns.iter().enumerate() {
                values[slot] = table.number(*line, row, column)?;
            }
            let present = values.iter().filter(|v| v.is_some()).count();
            if present == 0 {
                tracks[b].push(None);
                continue;
            }
            if present < 7 {
                let slot = values.iter().position(Option::is_none).unwrap_or(0);
                return Err(MocapError::cell(
                    path,
                    *line,
                    columns[slot] + 1,
                    ErrorKind::PartialSample {
                        body: options.body_names[b].clone(),
                    },
                ));
            }
            let v = values.map(|v| v.unwrap_or(0.0));
            let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]).sqrt();
            if (norm - 1.0).abs() > options.quaternion_norm_tolerance {
                return Err(MocapError::cell(
                    path,
                    *line,
                    columns[0] + 1,
                    ErrorKind::NotUnitQuaternion {
                        norm,
                        tolerance: options.quaternion_norm_tolerance,
                    },
                ));
            }
            let mut position = [0.0; 3];
            for k in 0..3 {
                position[k] = v[4 + k] * scale;
                if position[k].abs() > options.max_abs_position_m {
                    return Err(MocapError::cell(
                        path,
                        *line,
                        columns[4 + k] + 1,
                        ErrorKind::ImplausiblePosition {
                            value_m: position[k],
                            limit_m: options.max_abs_position_m,
                        },
                    ));
                }
            }
            tracks[b].push(Some(Pose::from_parts(
                Translation3::new(position[0], position[1], position[2]),
                quaternion_xyzw(v[0], v[1], v[2], v[3]),
            )));
        }
    }

    let mut recording = RigidBodyRecording {
        rate_hz: table.rate_hz,
        first_frame_number: first.map_or(0, |(f, _)| f),
        bodies: options
            .body_names
            .iter()
            .zip(tracks)
            .map(|(name, frames)| RigidBodyTrack {
                name: name.clone(),
                frames,
            })
            .collect(),
        provenance: Provenance {
            source_length_unit: table.length_unit,
            ..Provenance::default()
        },
    };
    apply_gap_rule(&mut recording, &options.gap_rule).map_err(|failure| {
        let at = |b: usize, index: usize| {
            let line = lines.get(index).copied().unwrap_or(0);
            Location::Cell {
                line,
                column: body_columns[b][0] + 1,
            }
        };
        let name = |b: usize| options.body_names[b].clone();
        match failure {
            GapFailure::NeverTracked { body } => MocapError::new(
                path,
                Location::Cell {
                    line: lines.first().copied().unwrap_or(0),
                    column: body_columns[body][0] + 1,
                },
                ErrorKind::NeverTracked { body: name(body) },
            ),
            GapFailure::MissingAtEdge {
                body,
                first_index,
                frames,
            } => MocapError::new(
                path,
                at(body, first_index),
                ErrorKind::MissingAtEdge {
                    body: name(body),
                    frames,
                },
            ),
            GapFailure::GapTooLong {
                body,
                first_index,
                frames,
            } => MocapError::new(
                path,
                at(body, first_index),
                ErrorKind::GapTooLong {
                    body: name(body),
                    frames,
                    max_frames: options.gap_rule.max_gap_frames,
                },
            ),
        }
    })?;
    if recording.frame_count() < options.min_frames {
        return Err(MocapError::new(
            path,
            Location::File,
            ErrorKind::TooFewFrames {
                found: recording.frame_count(),
                needed: options.min_frames,
            },
        ));
    }
    Ok(recording)
}

/// Reads the marker columns of a Motive CSV export (columns of Type "Marker", property
/// "Position"; optionally "Rigid Body Marker"). Occluded markers stay `None`: a marker cloud
/// is a set, and the bag metrics use whatever is visible, so no gap rule applies.
pub fn read_motive_marker_csv(
    path: impl AsRef<Path>,
    options: &MarkerOptions,
) -> Result<MarkerRecording, MocapError> {
    let path = path.as_ref();
    let table = MotiveTable::read(path)?;
    let mut kinds = vec!["Marker"];
    if options.include_rigid_body_markers {
        kinds.push("Rigid Body Marker");
    }
    let mut labels = Vec::new();
    let mut marker_columns: Vec<[usize; 3]> = Vec::new();
    for kind in &kinds {
        for name in table.names_of_kind(kind) {
            if !options.include_unlabeled && name.starts_with("Unlabeled") {
                continue;
            }
            let mut columns = [0usize; 3];
            for (k, axis) in ["X", "Y", "Z"].iter().enumerate() {
                match table.find(kind, &name, "Position", axis).as_slice() {
                    [one] => columns[k] = *one,
                    [] => {
                        return Err(MocapError::new(
                            path,
                            Location::File,
                            ErrorKind::MissingComponent {
                                body: name.clone(),
                                component: ["Position X", "Position Y", "Position Z"][k],
                            },
                        ));
                    }
                    _ => {
                        return Err(MocapError::new(
                            path,
                            Location::File,
                            ErrorKind::DuplicateBody { name: name.clone() },
                        ));
                    }
                }
            }
            labels.push(name);
            marker_columns.push(columns);
        }
    }
    let scale = table.length_unit.to_meters();
    let mut frames = Vec::with_capacity(table.rows.len());
    let mut first: Option<(u64, f64)> = None;
    let mut previous = None;
    for (line, row) in &table.rows {
        let (frame_number, time_s) = table.frame_and_time(*line, row, previous, first)?;
        first.get_or_insert((frame_number, time_s));
        previous = Some(frame_number);
        let mut markers = Vec::with_capacity(marker_columns.len());
        for (m, columns) in marker_columns.iter().enumerate() {
            let mut xyz = [None; 3];
            for k in 0..3 {
                xyz[k] = table.number(*line, row, columns[k])?;
            }
            match xyz {
                [None, None, None] => markers.push(None),
                [Some(x), Some(y), Some(z)] => {
                    let p = [x * scale, y * scale, z * scale];
                    for k in 0..3 {
                        if p[k].abs() > options.max_abs_position_m {
                            return Err(MocapError::cell(
                                path,
                                *line,
                                columns[k] + 1,
                                ErrorKind::ImplausiblePosition {
                                    value_m: p[k],
                                    limit_m: options.max_abs_position_m,
                                },
                            ));
                        }
                    }
                    markers.push(Some(p));
                }
                _ => {
                    let k = xyz.iter().position(Option::is_none).unwrap_or(0);
                    return Err(MocapError::cell(
                        path,
                        *line,
                        columns[k] + 1,
                        ErrorKind::PartialMarker {
                            label: labels[m].clone(),
                        },
                    ));
                }
            }
        }
        frames.push(MarkerFrame {
            frame_number,
            time_s,
            markers,
        });
    }
    Ok(MarkerRecording {
        rate_hz: table.rate_hz,
        labels,
        frames,
        source_length_unit: table.length_unit,
    })
}
