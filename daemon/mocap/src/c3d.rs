//! C3D files through `c3dio` 0.8, so recordings from other motion-capture systems (Vicon,
//! Qualisys, Motive's own C3D export) can be read, and ours replayed elsewhere.
//!
//! * **Markers** are C3D points: one point per label, missing samples marked the C3D way
//!   (negative residual). Written in millimetres (the unit biomechanics tools expect), read in
//!   mm, cm or m and converted to metres. C3D stores 32-bit floats, so a round trip is exact to
//!   about 1e-7 relative (0.2 µm at 2 m).
//! * **Rigid bodies**: C3D has no 6-DoF section that `c3dio` exposes (it reads POINT and ANALOG
//!   data only), so a body is stored as four *virtual axis points*, the convention of Vicon's
//!   Plug-in Gait segment outputs: `<name>_O` at the origin and `<name>_X`, `<name>_Y`, `<name>_Z`
//!   at [`AXIS_POINT_ARM_M`] along the body's axes. Reading rebuilds the rotation from the three
//!   arms (checked to be orthogonal and of equal length), so any tool that can place those four
//!   points can hand us rigid bodies.
//!
//! `c3dio` indexes and unwraps internally and can panic on a malformed file; its calls are
//! wrapped in `catch_unwind` so a bad file is an error ([`ErrorKind::C3dPanicked`]), not a crash.

use crate::error::{ErrorKind, Location, MocapError};
use crate::gaps::{GapFailure, apply_gap_rule};
use crate::options::{MarkerOptions, RigidBodyOptions};
use crate::recording::{
    LengthUnit, MarkerFrame, MarkerRecording, Pose, Provenance, RigidBodyRecording, RigidBodyTrack,
};
use c3dio::{C3d, MarkerPoint};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// Distance of the `_X`, `_Y`, `_Z` axis points from the `_O` point (m).
pub const AXIS_POINT_ARM_M: f64 = 0.1;
/// Suffixes of a rigid body's four axis points: origin, then the tips of the x, y, z arms.
pub const AXIS_POINT_SUFFIXES: [&str; 4] = ["_O", "_X", "_Y", "_Z"];
/// Largest allowed |cos| between two arms and relative difference of arm lengths. Float32
/// storage gives ~1e-6; a real export of a rigid cluster's axes is better than 1 %.
const AXIS_TRIAD_TOLERANCE: f64 = 0.01;
/// `u16` frame numbers in the C3D header limit a file to this many frames (9 min at 120 Hz).
const MAX_C3D_FRAMES: usize = u16::MAX as usize;

/// Writes a marker recording to a `.c3d` file (millimetres, float format).
pub fn write_c3d_markers(
    path: impl AsRef<Path>,
    recording: &MarkerRecording,
) -> Result<(), MocapError> {
    let path = path.as_ref();
    recording
        .validate()
        .map_err(|reason| invalid(path, reason))?;
    let frames: Vec<Vec<Option<[f64; 3]>>> =
        recording.frames.iter().map(|f| f.markers.clone()).collect();
    let first = recording.frames.first().map_or(1, |f| f.frame_number);
    write_points(path, recording.rate_hz, first, &recording.labels, &frames)
}

/// Reads the points of a `.c3d` file as a marker recording (positions in metres).
pub fn read_c3d_markers(
    path: impl AsRef<Path>,
    options: &MarkerOptions,
) -> Result<MarkerRecording, MocapError> {
    let path = path.as_ref();
    let points = read_points(path, options.max_abs_position_m)?;
    let rate = points.rate_hz;
    Ok(MarkerRecording {
        rate_hz: rate,
        labels: points.labels,
        frames: points
            .frames
            .into_iter()
            .enumerate()
            .map(|(i, markers)| MarkerFrame {
                frame_number: points.first_frame + i as u64,
                time_s: i as f64 / rate,
                markers,
            })
            .collect(),
        source_length_unit: points.unit,
    })
}

/// Writes rigid bodies as four axis points each (see the module documentation).
pub fn write_c3d_rigid_bodies(
    path: impl AsRef<Path>,
    recording: &RigidBodyRecording,
) -> Result<(), MocapError> {
    let path = path.as_ref();
    recording
        .validate()
        .map_err(|reason| invalid(path, reason))?;
    let labels: Vec<String> = recording
        .bodies
        .iter()
        .flat_map(|b| {
            AXIS_POINT_SUFFIXES
                .iter()
                .map(move |s| format!("{}{s}", b.name))
        })
        .collect();
    let frames: Vec<Vec<Option<[f64; 3]>>> = (0..recording.frame_count())
        .map(|i| {
            recording
                .bodies
                .iter()
                .flat_map(|b| axis_points(b.frames[i].as_ref()))
                .collect()
        })
        .collect();
    write_points(
        path,
        recording.rate_hz,
        recording.first_frame_number,
        &labels,
        &frames,
    )
}

/// Reads the named rigid bodies from their axis points, applies the gap rule and checks the
/// frame count, like [`crate::read_motive_csv`].
pub fn read_c3d_rigid_bodies(
    path: impl AsRef<Path>,
    options: &RigidBodyOptions,
) -> Result<RigidBodyRecording, MocapError> {
    let path = path.as_ref();
    let points = read_points(path, options.max_abs_position_m)?;
    let mut bodies = Vec::new();
    let mut origin_labels = Vec::new();
    for name in &options.body_names {
        let mut slots = [0usize; 4];
        for (k, suffix) in AXIS_POINT_SUFFIXES.iter().enumerate() {
            let label = format!("{name}{suffix}");
            slots[k] = points
                .labels
                .iter()
                .position(|l| *l == label)
                .ok_or_else(|| {
                    MocapError::new(
                        path,
                        Location::File,
                        ErrorKind::MissingPoint {
                            label,
                            available: points.labels.clone(),
                        },
                    )
                })?;
        }
        let mut frames = Vec::with_capacity(points.frames.len());
        for (index, frame) in points.frames.iter().enumerate() {
            let sample = slots.map(|s| frame[s]);
            let [Some(o), Some(x), Some(y), Some(z)] = sample else {
                frames.push(None);
                continue;
            };
            let pose = pose_from_axis_points(o, x, y, z).map_err(|why| {
                MocapError::new(
                    path,
                    Location::Frame {
                        index,
                        label: Some(format!("{name}_O")),
                    },
                    ErrorKind::NotAnAxisTriad {
                        body: name.clone(),
                        why,
                    },
                )
            })?;
            frames.push(Some(pose));
        }
        origin_labels.push(format!("{name}_O"));
        bodies.push(RigidBodyTrack {
            name: name.clone(),
            frames,
        });
    }
    let mut recording = RigidBodyRecording {
        rate_hz: points.rate_hz,
        first_frame_number: points.first_frame,
        bodies,
        provenance: Provenance {
            source_length_unit: points.unit,
            ..Provenance::default()
        },
    };
    apply_gap_rule(&mut recording, &options.gap_rule).map_err(|failure| {
        let at = |body: usize, index: usize| Location::Frame {
            index,
            label: Some(origin_labels[body].clone()),
        };
        let name = |b: usize| options.body_names[b].clone();
        match failure {
            GapFailure::NeverTracked { body } => MocapError::new(
                path,
                at(body, 0),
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

/// The four axis points of a pose (or four missing points).
fn axis_points(pose: Option<&Pose>) -> [Option<[f64; 3]>; 4] {
    let Some(pose) = pose else {
        return [None; 4];
    };
    let o = pose.translation.vector;
    let r = pose.rotation.to_rotation_matrix();
    let arm = |k: usize| {
        let p = o + r.matrix().column(k) * AXIS_POINT_ARM_M;
        Some([p.x, p.y, p.z])
    };
    [Some([o.x, o.y, o.z]), arm(0), arm(1), arm(2)]
}

/// The pose whose origin is `o` and whose axes point to `x`, `y`, `z`.
fn pose_from_axis_points(
    o: [f64; 3],
    x: [f64; 3],
    y: [f64; 3],
    z: [f64; 3],
) -> Result<Pose, String> {
    let o = Vector3::from(o);
    let arms = [
        Vector3::from(x) - o,
        Vector3::from(y) - o,
        Vector3::from(z) - o,
    ];
    let lengths = arms.map(|a| a.norm());
    let mean = lengths.iter().sum::<f64>() / 3.0;
    if mean <= 0.0 {
        return Err("the arms have zero length".into());
    }
    if lengths
        .iter()
        .any(|l| (l - mean).abs() > AXIS_TRIAD_TOLERANCE * mean)
    {
        return Err(format!("arm lengths {lengths:?} m differ"));
    }
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let cos = arms[i].dot(&arms[j]) / (lengths[i] * lengths[j]);
        if cos.abs() > AXIS_TRIAD_TOLERANCE {
            return Err(format!(
                "arms {i} and {j} are not orthogonal (cos = {cos:.4})"
            ));
        }
    }
    let m = Matrix3::from_columns(&[
        arms[0] / lengths[0],
        arms[1] / lengths[1],
        arms[2] / lengths[2],
    ]);
    if m.determinant() <= 0.0 {
        return Err("the arms form a left-handed triad".into());
    }
    let rotation = Rotation3::from_matrix_eps(&m, 1e-12, 100, Rotation3::identity());
    Ok(Pose::from_parts(
        Translation3::from(o),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}

fn invalid(path: &Path, reason: String) -> MocapError {
    MocapError::new(path, Location::File, ErrorKind::InvalidRecording { reason })
}

/// Points as read: metres, `None` where the residual marks the sample invalid.
struct Points {
    rate_hz: f64,
    first_frame: u64,
    unit: LengthUnit,
    labels: Vec<String>,
    frames: Vec<Vec<Option<[f64; 3]>>>,
}

fn read_points(path: &Path, max_abs_position_m: f64) -> Result<Points, MocapError> {
    let bytes =
        std::fs::read(path).map_err(|e| MocapError::new(path, Location::File, ErrorKind::Io(e)))?;
    let parsed = std::panic::catch_unwind(|| C3d::from_bytes(&bytes).map_err(|e| format!("{e:?}")))
        .map_err(|_| MocapError::new(path, Location::File, ErrorKind::C3dPanicked))?
        .map_err(|e| MocapError::new(path, Location::File, ErrorKind::C3dParse(e)))?;
    let points = &parsed.points;
    let unit_text: String = points.units.iter().collect::<String>();
    let unit_text = unit_text.trim_matches(|c: char| c.is_whitespace() || c == '\0');
    let unit = LengthUnit::parse(unit_text).ok_or_else(|| {
        MocapError::new(
            path,
            Location::File,
            ErrorKind::UnsupportedLengthUnit {
                unit: unit_text.to_string(),
            },
        )
    })?;
    let rate_hz = f64::from(points.frame_rate);
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(MocapError::new(
            path,
            Location::File,
            ErrorKind::BadHeaderValue {
                key: "POINT:RATE",
                value: rate_hz.to_string(),
                why: "not a positive number",
            },
        ));
    }
    let (rows, cols) = points.points.size();
    let labels: Vec<String> = (0..cols)
        .map(|j| {
            points
                .labels
                .get(j)
                .map_or_else(|| format!("point{}", j + 1), |l| l.trim().to_string())
        })
        .collect();
    let scale = unit.to_meters();
    let mut frames = Vec::with_capacity(rows);
    for i in 0..rows {
        let mut frame = Vec::with_capacity(cols);
        for (j, label) in labels.iter().enumerate() {
            let point: MarkerPoint = points.points[(i, j)];
            if point.residual < 0.0 {
                frame.push(None);
                continue;
            }
            let p = point.point.map(|v| f64::from(v) * scale);
            if let Some(bad) = p
                .iter()
                .find(|v| !v.is_finite() || v.abs() > max_abs_position_m)
            {
                let location = Location::Frame {
                    index: i,
                    label: Some(label.clone()),
                };
                let kind = if bad.is_finite() {
                    ErrorKind::ImplausiblePosition {
                        value_m: *bad,
                        limit_m: max_abs_position_m,
                    }
                } else {
                    ErrorKind::NonFinite {
                        cell: bad.to_string(),
                    }
                };
                return Err(MocapError::new(path, location, kind));
            }
            frame.push(Some(p));
        }
        frames.push(frame);
    }
    Ok(Points {
        rate_hz,
        first_frame: u64::from(points.first_frame),
        unit,
        labels,
        frames,
    })
}

fn write_points(
    path: &Path,
    rate_hz: f64,
    first_frame: u64,
    labels: &[String],
    frames: &[Vec<Option<[f64; 3]>>],
) -> Result<(), MocapError> {
    let is_c3d = path
        .extension()
        .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case("c3d"));
    if !is_c3d {
        return Err(invalid(path, "the file name must end in .c3d".into()));
    }
    if frames.len() > MAX_C3D_FRAMES || first_frame + frames.len() as u64 > MAX_C3D_FRAMES as u64 {
        return Err(invalid(
            path,
            format!(
                "{} frames from frame {first_frame} exceed C3D's 16-bit frame numbers",
                frames.len()
            ),
        ));
    }
    if let Some(label) = labels.iter().find(|l| !l.is_ascii() || l.is_empty()) {
        return Err(invalid(
            path,
            format!("point label {label:?} must be non-empty ASCII"),
        ));
    }
    let mut c3d = C3d::new();
    // c3dio's writer looks these groups up by name and panics if one is absent.
    for group in [
        "POINT",
        "ANALOG",
        "FORCE_PLATFORM",
        "EVENT",
        "EVENT_CONTEXT",
        "MANUFACTURER",
        "SEG",
        "TRIAL",
    ] {
        c3d.parameters.insert_group(group, String::new());
    }
    let to_mm = 1.0 / LengthUnit::Millimeters.to_meters();
    let mut grid = grid::Grid::new(frames.len(), labels.len());
    for (i, frame) in frames.iter().enumerate() {
        for (j, point) in frame.iter().enumerate() {
            grid[(i, j)] = match point {
                Some(p) => MarkerPoint::new(
                    (p[0] * to_mm) as f32,
                    (p[1] * to_mm) as f32,
                    (p[2] * to_mm) as f32,
                ),
                None => MarkerPoint {
                    point: [0.0; 3],
                    residual: -1.0,
                    cameras: [false; 7],
                },
            };
        }
    }
    c3d.points.points = grid;
    c3d.points.labels = labels.to_vec();
    c3d.points.descriptions = vec![String::new(); labels.len()];
    c3d.points.units = ['m', 'm', ' ', ' '];
    c3d.points.frame_rate = rate_hz as f32;
    // Float format; the scale's magnitude only scales residuals (1 mm per unit).
    c3d.points.scale_factor = 1.0;
    // C3D frame numbers start at 1; keep the source's numbering when it has one.
    let first = first_frame.max(1);
    c3d.points.first_frame = first as u16;
    c3d.points.last_frame = (first + frames.len().max(1) as u64 - 1) as u16;
    let file = path.to_path_buf();
    let written = std::panic::catch_unwind(|| c3d.write_path(file).map(|_| ())).map_err(|_| {
        MocapError::new(
            path,
            Location::File,
            ErrorKind::C3dWrite("c3dio panicked".into()),
        )
    })?;
    written.map_err(|e| {
        MocapError::new(path, Location::File, ErrorKind::C3dWrite(format!("{e:?}")))
    })?;
    pad_to_blocks(path).map_err(|e| MocapError::new(path, Location::File, ErrorKind::Io(e)))
}

/// C3D files are made of 512-byte blocks; c3dio writes the last block short, and then refuses
/// to read its own file when the data is shorter than one block. Zero padding completes the
/// block (the frame count is in `POINT:FRAMES`, so the padding is never read as data).
fn pad_to_blocks(path: &Path) -> std::io::Result<()> {
    use std::io::Write;
    let len = std::fs::metadata(path)?.len();
    let padding = (512 - len % 512) % 512;
    if padding > 0 {
        let mut file = std::fs::OpenOptions::new().append(true).open(path)?;
        file.write_all(&vec![0u8; padding as usize])?;
        file.sync_all()?;
    }
    Ok(())
}
