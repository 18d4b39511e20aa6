//! The in-memory recordings every reader produces and every writer takes: rigid-body poses per
//! frame and marker clouds per frame, always in metres, whatever the source file used.

use nalgebra::{Isometry3, UnitQuaternion};

/// One rigid-body pose in the capture system's frame: position in metres, unit quaternion.
pub type Pose = Isometry3<f64>;

/// The length unit a source file declared; positions are converted to metres on reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    Meters,
    Centimeters,
    Millimeters,
}

impl LengthUnit {
    /// Metres per unit (the factor applied to positions on reading).
    pub fn to_meters(self) -> f64 {
        match self {
            LengthUnit::Meters => 1.0,
            LengthUnit::Centimeters => 0.01,
            LengthUnit::Millimeters => 0.001,
        }
    }

    /// Motive's spelling in the CSV header ("Meters", "Centimeters", "Millimeters"); C3D's
    /// `POINT:UNITS` spelling ("m", "cm", "mm"). Case-insensitive; `None` for anything else.
    pub fn parse(text: &str) -> Option<LengthUnit> {
        match text.trim().to_ascii_lowercase().as_str() {
            "meters" | "metres" | "meter" | "metre" | "m" => Some(LengthUnit::Meters),
            "centimeters" | "centimetres" | "centimeter" | "centimetre" | "cm" => {
                Some(LengthUnit::Centimeters)
            }
            "millimeters" | "millimetres" | "millimeter" | "millimetre" | "mm" => {
                Some(LengthUnit::Millimeters)
            }
            _ => None,
        }
    }
}

/// The poses of one named rigid body, one slot per frame; `None` where it was not tracked.
/// The readers fill gaps by the [`crate::GapRule`], so their output has no `None` left.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyTrack {
    pub name: String,
    pub frames: Vec<Option<Pose>>,
}

impl RigidBodyTrack {
    /// All poses, or the index of the first frame without one.
    pub fn complete_poses(&self) -> Result<Vec<Pose>, usize> {
        self.frames
            .iter()
            .enumerate()
            .map(|(i, p)| p.ok_or(i))
            .collect()
    }
}

/// A gap the reader filled (by the [`crate::GapRule`]), kept so that nothing is silently invented.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FilledGap {
    pub body: String,
    /// Index (into the recording's frames) of the first missing frame.
    pub first_index: usize,
    pub frames: usize,
}

/// What a reader did to the file's data beyond parsing it.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// The unit the file declared (positions are in metres regardless).
    pub source_length_unit: LengthUnit,
    /// Frames dropped at the start/end because a requested body was not yet/no longer tracked.
    pub trimmed_leading: usize,
    pub trimmed_trailing: usize,
    /// Interior gaps filled by interpolation.
    pub filled_gaps: Vec<FilledGap>,
}

impl Default for Provenance {
    fn default() -> Self {
        Provenance {
            source_length_unit: LengthUnit::Meters,
            trimmed_leading: 0,
            trimmed_trailing: 0,
            filled_gaps: Vec::new(),
        }
    }
}

/// Rigid bodies sampled at a fixed rate; every track has the same number of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyRecording {
    pub rate_hz: f64,
    /// The source's frame number of `frames[0]` (after any trimming).
    pub first_frame_number: u64,
    pub bodies: Vec<RigidBodyTrack>,
    pub provenance: Provenance,
}

impl RigidBodyRecording {
    /// Frames per track (0 for a recording without bodies).
    pub fn frame_count(&self) -> usize {
        self.bodies.first().map_or(0, |b| b.frames.len())
    }

    /// Duration from the first to the last frame (s).
    pub fn duration_s(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 / self.rate_hz
    }

    pub fn body(&self, name: &str) -> Option<&RigidBodyTrack> {
        self.bodies.iter().find(|b| b.name == name)
    }

    /// Checks the invariants a recording built in code (not read from a file) may break: a
    /// positive finite rate, equal track lengths, finite positions, unit quaternions.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(format!(
                "rate {} Hz is not positive and finite",
                self.rate_hz
            ));
        }
        let n = self.frame_count();
        for body in &self.bodies {
            if body.frames.len() != n {
                return Err(format!(
                    "body {:?} has {} frames, {:?} has {n}",
                    body.name,
                    body.frames.len(),
                    self.bodies[0].name
                ));
            }
            for (i, pose) in body.frames.iter().enumerate() {
                let Some(pose) = pose else { continue };
                let t = pose.translation.vector;
                let q = pose.rotation.quaternion();
                if !t.iter().chain(q.coords.iter()).all(|v| v.is_finite()) {
                    return Err(format!(
                        "body {:?} frame {i} has a non-finite value",
                        body.name
                    ));
                }
                if (q.norm() - 1.0).abs() > 1e-9 {
                    return Err(format!(
                        "body {:?} frame {i}: quaternion norm {} is not 1",
                        body.name,
                        q.norm()
                    ));
                }
            }
        }
        Ok(())
    }
}

/// One frame of a marker recording: one slot per label of the recording, `None` where occluded.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerFrame {
    pub frame_number: u64,
    pub time_s: f64,
    pub markers: Vec<Option<[f64; 3]>>,
}

impl MarkerFrame {
    /// The visible markers as a point cloud (what the bag metrics consume).
    pub fn visible(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.markers.iter().flatten().copied()
    }
}

/// Markers (labelled or not) sampled at a fixed rate, positions in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerRecording {
    pub rate_hz: f64,
    /// One label per marker slot; Motive names unlabelled markers "Unlabeled `<id>`".
    pub labels: Vec<String>,
    pub frames: Vec<MarkerFrame>,
    pub source_length_unit: LengthUnit,
}

impl MarkerRecording {
    /// Checks a recording built in code: positive rate, one slot per label, finite values.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(format!(
                "rate {} Hz is not positive and finite",
                self.rate_hz
            ));
        }
        for (i, frame) in self.frames.iter().enumerate() {
            if frame.markers.len() != self.labels.len() {
                return Err(format!(
                    "frame {i} has {} marker slots for {} labels",
                    frame.markers.len(),
                    self.labels.len()
                ));
            }
            if frame.visible().flatten().any(|v| !v.is_finite()) {
                return Err(format!("frame {i} has a non-finite coordinate"));
            }
        }
        Ok(())
    }
}

/// A unit quaternion from Motive's (X, Y, Z, W) order.
pub(crate) fn quaternion_xyzw(x: f64, y: f64, z: f64, w: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
}
