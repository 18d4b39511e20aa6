//! One marker frame on the wire, assembled in place and checked before it is sent.
//!
//! A [`MarkerFrame`] is 12 KB: the assembler keeps one and rewrites it for every frame (no
//! allocation per frame), numbers frames +1 each, stamps them, marks them
//! [`MarkerSource::Sim`], zeroes the entries past the markers in use (the wire contract asks
//! writers to) and runs [`MarkerFrame::validate`] — the same check perception applies on
//! receipt — so a frame that would be rejected there is never sent.

use bilbo_shm_types::markers::TooManyMarkers;
use bilbo_shm_types::{MAX_MARKERS, MarkerFrame, MarkerSource, WireError};

/// Why a frame was not sent.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FrameRejection {
    /// More markers than a frame holds.
    #[error("frame {frame_number}: {source}")]
    TooManyMarkers {
        /// The frame's number.
        frame_number: u64,
        /// How many.
        source: TooManyMarkers,
    },
    /// The frame failed the wire checks (a coordinate not finite or out of range).
    #[error("frame {frame_number}: {source}")]
    Invalid {
        /// The frame's number.
        frame_number: u64,
        /// The first failed check.
        source: WireError,
    },
}

/// Builds the frames of one source.
#[derive(Debug, Clone)]
pub struct FrameAssembler {
    frame: MarkerFrame,
    next_number: u64,
}

impl Default for FrameAssembler {
    fn default() -> Self {
        FrameAssembler::new()
    }
}

impl FrameAssembler {
    /// The first frame will be number 1.
    pub fn new() -> Self {
        FrameAssembler {
            frame: MarkerFrame {
                source: MarkerSource::Sim.code(),
                ..MarkerFrame::default()
            },
            next_number: 1,
        }
    }

    /// The number the next frame gets.
    pub fn next_number(&self) -> u64 {
        self.next_number
    }

    /// Frame number `next_number()` holding `points` (mocap frame, m), stamped `t_ns`. Each
    /// call uses up a number, also when the frame is rejected: a rejected frame leaves a gap
    /// in the numbers, as a frame the mocap lost does.
    pub fn assemble(
        &mut self,
        t_ns: u64,
        points: &[[f64; 3]],
    ) -> Result<&MarkerFrame, FrameRejection> {
        let frame_number = self.next_number;
        self.next_number += 1;
        if points.len() > MAX_MARKERS {
            return Err(FrameRejection::TooManyMarkers {
                frame_number,
                source: TooManyMarkers {
                    count: points.len(),
                    capacity: MAX_MARKERS,
                },
            });
        }
        let f = &mut self.frame;
        let previous = (f.count as usize).min(MAX_MARKERS);
        f.markers[..points.len()].copy_from_slice(points);
        if previous > points.len() {
            f.markers[points.len()..previous].fill([0.0; 3]);
        }
        f.count = points.len() as u32;
        f.frame_number = frame_number;
        f.t_ns = t_ns;
        f.validate().map_err(|source| FrameRejection::Invalid {
            frame_number,
            source,
        })?;
        Ok(&self.frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, r: f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / n as f64;
                [r * t.cos(), 1.0, r * t.sin()]
            })
            .collect()
    }

    #[test]
    fn frames_are_numbered_stamped_marked_sim_and_valid() {
        let mut a = FrameAssembler::new();
        let points = ring(30, 0.1);
        let f = *a.assemble(5_000, &points).unwrap();
        assert_eq!((f.frame_number, f.t_ns, f.count), (1, 5_000, 30));
        assert_eq!(f.source, MarkerSource::Sim.code());
        assert_eq!(f.points(), &points[..]);
        f.validate().unwrap();
        assert_eq!(
            *a.assemble(6_000, &points).unwrap(),
            MarkerFrame::from_points(2, 6_000, MarkerSource::Sim, &points).unwrap()
        );
    }

    #[test]
    fn a_shorter_frame_leaves_no_stale_markers_behind() {
        let mut a = FrameAssembler::new();
        a.assemble(1, &ring(40, 0.2)).unwrap();
        let short = ring(10, 0.1);
        let f = *a.assemble(2, &short).unwrap();
        // Byte for byte what the wire contract's own constructor writes.
        assert_eq!(
            f,
            MarkerFrame::from_points(2, 2, MarkerSource::Sim, &short).unwrap()
        );
    }

    #[test]
    fn bad_frames_are_rejected_with_the_reason_and_use_up_their_number() {
        let mut a = FrameAssembler::new();
        let mut nan = ring(20, 0.1);
        nan[7][2] = f64::NAN;
        match a.assemble(1, &nan) {
            Err(FrameRejection::Invalid {
                frame_number: 1,
                source: WireError::NotFinite { at, .. },
            }) => assert_eq!(at.index, Some(7)),
            other => panic!("{other:?}"),
        }
        let mut far = ring(20, 0.1);
        far[3][0] = 1.0e3;
        let e = a.assemble(2, &far).unwrap_err();
        assert!(matches!(
            e,
            FrameRejection::Invalid {
                frame_number: 2,
                source: WireError::OutOfRange { .. }
            }
        ));
        let e = a.assemble(3, &ring(MAX_MARKERS + 1, 0.1)).unwrap_err();
        assert_eq!(
            e,
            FrameRejection::TooManyMarkers {
                frame_number: 3,
                source: TooManyMarkers {
                    count: MAX_MARKERS + 1,
                    capacity: MAX_MARKERS
                }
            }
        );
        assert!(e.to_string().contains("513 markers"), "{e}");
        // The next good frame follows with the next number.
        assert_eq!(a.assemble(4, &ring(8, 0.1)).unwrap().frame_number, 4);
        assert_eq!(a.next_number(), 5);
    }
}
