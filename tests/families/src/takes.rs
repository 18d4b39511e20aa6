//! Two-hand takes derived from a real one, the way another take by another person could look:
//! faster or slower, larger or smaller, elsewhere in the capture volume, facing another way,
//! noisier, with occlusion gaps, exported at another rate or in other units. Each variant is
//! written as a Motive CSV export, so the whole reading path is exercised.

use std::fmt::Write as _;

use bilbo_mocap::{Pose, RigidBodyRecording};
use chacha20::ChaCha8Rng;
use nalgebra::{Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

/// Length units a Motive export can use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// Metres.
    Meters,
    /// Centimetres.
    Centimeters,
    /// Millimetres.
    Millimeters,
}

impl Units {
    fn per_meter(self) -> f64 {
        match self {
            Units::Meters => 1.0,
            Units::Centimeters => 100.0,
            Units::Millimeters => 1000.0,
        }
    }

    fn motive_name(self) -> &'static str {
        match self {
            Units::Meters => "Meters",
            Units::Centimeters => "Centimeters",
            Units::Millimeters => "Millimeters",
        }
    }
}

/// How a variant differs from the source take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TakeVariant {
    /// Playback speed: 1.3 is the same fling 1.3 times faster.
    pub speed: f64,
    /// Size of the hands' path about the hands' starting midpoint.
    pub size: f64,
    /// Shift of everything in the capture frame (m, Motive's Y-up axes).
    pub shift_m: [f64; 3],
    /// Turn about the vertical through the hands' starting midpoint (degrees).
    pub heading_deg: f64,
    /// Whether the turn also turns the hands' orientations (a person facing another way) or
    /// only their positions.
    pub turn_rotations: bool,
    /// Standard deviation of position noise added to every sample (m).
    pub noise_m: f64,
    /// Lengths of occlusion gaps (frames), placed at random inside the take, one hand each.
    pub gaps: [usize; 2],
    /// Export rate (Hz).
    pub rate_hz: f64,
    /// Length units of the export.
    pub units: Units,
}

impl TakeVariant {
    /// The source take as it is.
    pub const IDENTITY: TakeVariant = TakeVariant {
        speed: 1.0,
        size: 1.0,
        shift_m: [0.0; 3],
        heading_deg: 0.0,
        turn_rotations: true,
        noise_m: 0.0,
        gaps: [0, 0],
        rate_hz: 120.0,
        units: Units::Meters,
    };

    /// A short description for failure messages.
    pub fn describe(&self) -> String {
        format!(
            "speed x{:.2}, size x{:.2}, shift [{:.3}, {:.3}, {:.3}] m, heading {:.1} deg ({}), noise {:.1} mm, gaps {:?} frames, {} Hz, {}",
            self.speed,
            self.size,
            self.shift_m[0],
            self.shift_m[1],
            self.shift_m[2],
            self.heading_deg,
            if self.turn_rotations {
                "positions and rotations"
            } else {
                "positions only"
            },
            self.noise_m * 1e3,
            self.gaps,
            self.rate_hz,
            self.units.motive_name()
        )
    }
}

/// One generated take.
#[derive(Debug, Clone)]
pub struct TakeCase {
    /// A stable name (`"take-<seed>-<index>"` or the named case's).
    pub name: String,
    /// The variant it was made with.
    pub variant: TakeVariant,
    /// The Motive CSV text.
    pub csv: String,
}

/// The limits of the family: what an ordinary other take stays within.
pub const SPEED: (f64, f64) = (0.6, 1.5);
/// Size range.
pub const SIZE: (f64, f64) = (0.85, 1.2);
/// Largest shift along each axis (m).
pub const SHIFT_M: f64 = 0.10;
/// Largest turn about the vertical (degrees).
pub const HEADING_DEG: f64 = 20.0;
/// Largest position noise (m).
pub const NOISE_M: f64 = 0.003;
/// Export rates (Hz).
pub const RATE_HZ: (f64, f64) = (100.0, 360.0);

/// `count` random variants of `source` (its bodies `left` and `right`) within the family's
/// ranges; `max_gap` is the reader's largest fillable gap. The same seed gives the same takes.
pub fn take_family(
    source: &RigidBodyRecording,
    names: [&str; 2],
    seed: u64,
    count: usize,
    max_gap: usize,
) -> Result<Vec<TakeCase>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|index| {
            let units = [Units::Meters, Units::Centimeters, Units::Millimeters]
                [rng.random_range(0..3usize)];
            let variant = TakeVariant {
                speed: rng.random_range(SPEED.0..SPEED.1),
                size: rng.random_range(SIZE.0..SIZE.1),
                shift_m: std::array::from_fn(|_| rng.random_range(-SHIFT_M..SHIFT_M)),
                heading_deg: rng.random_range(-HEADING_DEG..HEADING_DEG),
                turn_rotations: true,
                noise_m: rng.random_range(0.0..NOISE_M),
                gaps: std::array::from_fn(|_| rng.random_range(0..=max_gap)),
                rate_hz: rng.random_range(RATE_HZ.0..RATE_HZ.1).round(),
                units,
            };
            let csv = write_variant(source, names, &variant, seed.wrapping_add(index as u64))?;
            Ok(TakeCase {
                name: format!("take-{seed}-{index}"),
                variant,
                csv,
            })
        })
        .collect()
}

/// The variants that broke a sample-by-sample path IK, one change at a time.
pub fn one_change_variants(max_gap: usize) -> Vec<(&'static str, TakeVariant)> {
    let v = TakeVariant::IDENTITY;
    vec![
        ("faster-1.3", TakeVariant { speed: 1.3, ..v }),
        ("faster-1.5", TakeVariant { speed: 1.5, ..v }),
        ("slower-0.6", TakeVariant { speed: 0.6, ..v }),
        ("slower-0.7", TakeVariant { speed: 0.7, ..v }),
        ("larger-1.1", TakeVariant { size: 1.1, ..v }),
        ("larger-1.15", TakeVariant { size: 1.15, ..v }),
        ("larger-1.2", TakeVariant { size: 1.2, ..v }),
        ("smaller-0.85", TakeVariant { size: 0.85, ..v }),
        (
            "shifted",
            TakeVariant {
                shift_m: [0.08, -0.08, 0.1],
                ..v
            },
        ),
        (
            "turned-15-positions-only",
            TakeVariant {
                heading_deg: 15.0,
                turn_rotations: false,
                ..v
            },
        ),
        (
            "turned-20",
            TakeVariant {
                heading_deg: 20.0,
                ..v
            },
        ),
        (
            "turned-minus-20",
            TakeVariant {
                heading_deg: -20.0,
                ..v
            },
        ),
        (
            "noise-3mm",
            TakeVariant {
                noise_m: 0.003,
                ..v
            },
        ),
        (
            "gaps",
            TakeVariant {
                gaps: [max_gap, max_gap / 2],
                ..v
            },
        ),
        (
            "export-240",
            TakeVariant {
                rate_hz: 240.0,
                ..v
            },
        ),
        (
            "export-360",
            TakeVariant {
                rate_hz: 360.0,
                ..v
            },
        ),
        (
            "export-100",
            TakeVariant {
                rate_hz: 100.0,
                ..v
            },
        ),
        (
            "millimetres",
            TakeVariant {
                units: Units::Millimeters,
                ..v
            },
        ),
        (
            "centimetres",
            TakeVariant {
                units: Units::Centimeters,
                ..v
            },
        ),
    ]
}

/// The Motive CSV of `source` changed by `variant` (`seed` drives noise and gap placement).
pub fn write_variant(
    source: &RigidBodyRecording,
    names: [&str; 2],
    variant: &TakeVariant,
    seed: u64,
) -> Result<String, String> {
    let tracks: Vec<Vec<Pose>> = names
        .iter()
        .map(|name| {
            source
                .body(name)
                .ok_or_else(|| format!("the source take has no rigid body {name:?}"))?
                .complete_poses()
                .map_err(|i| format!("{name:?} is missing frame {i} in the source take"))
        })
        .collect::<Result<_, _>>()?;
    let n_src = tracks[0].len();
    if n_src < 4 {
        return Err(format!(
            "the source take has {n_src} frames; at least 4 needed"
        ));
    }
    if !(variant.speed > 0.0 && variant.rate_hz > 0.0 && variant.size > 0.0) {
        return Err(format!("invalid variant: {}", variant.describe()));
    }
    let duration = (n_src - 1) as f64 / source.rate_hz / variant.speed;
    let n = (duration * variant.rate_hz).floor() as usize + 1;
    let start_mid =
        Point3::from(0.5 * (tracks[0][0].translation.vector + tracks[1][0].translation.vector));
    let turn =
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), variant.heading_deg.to_radians());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, variant.noise_m.max(0.0))
        .map_err(|e| format!("noise {}: {e}", variant.noise_m))?;
    let shift = Vector3::from(variant.shift_m);
    let poses: Vec<Vec<Pose>> = tracks
        .iter()
        .map(|track| {
            (0..n)
                .map(|k| {
                    // Source time of this export frame, in source frames.
                    let x = k as f64 / variant.rate_hz * variant.speed * source.rate_hz;
                    let pose = interpolate(track, x);
                    let p = start_mid + variant.size * (pose.translation.vector - start_mid.coords);
                    let p = start_mid + turn * (p - start_mid) + shift;
                    let jitter = Vector3::from_fn(|_, _| noise.sample(&mut rng));
                    let rotation = if variant.turn_rotations {
                        turn * pose.rotation
                    } else {
                        pose.rotation
                    };
                    Pose::from_parts(Translation3::from(p.coords + jitter), rotation)
                })
                .collect()
        })
        .collect();
    // Gaps: one run of missing frames per hand, inside the take (never at its ends).
    let mut missing = [(0usize, 0usize); 2];
    for (hand, gap) in variant.gaps.iter().enumerate() {
        if *gap > 0 && n > gap + 4 {
            let first = rng.random_range(2..n - gap - 2);
            missing[hand] = (first, *gap);
        }
    }
    Ok(motive_csv(names, &poses, variant, &missing))
}

/// Catmull–Rom interpolation of a pose track at fractional frame `x` (clamped to the track):
/// C¹ positions and quaternion components (sign-aligned, renormalised), so a resampled export
/// is as smooth as a capture at that rate would be.
fn interpolate(track: &[Pose], x: f64) -> Pose {
    let last = track.len() - 1;
    let x = x.clamp(0.0, last as f64);
    let i = (x.floor() as usize).min(last.saturating_sub(1));
    let t = x - i as f64;
    let at = |k: isize| track[k.clamp(0, last as isize) as usize];
    let (p0, p1, p2, p3) = (
        at(i as isize - 1),
        at(i as isize),
        at(i as isize + 1),
        at(i as isize + 2),
    );
    let cr = |a: f64, b: f64, c: f64, d: f64| {
        0.5 * ((2.0 * b)
            + (-a + c) * t
            + (2.0 * a - 5.0 * b + 4.0 * c - d) * t * t
            + (-a + 3.0 * b - 3.0 * c + d) * t * t * t)
    };
    let pos = Vector3::from_fn(|r, _| {
        cr(
            p0.translation.vector[r],
            p1.translation.vector[r],
            p2.translation.vector[r],
            p3.translation.vector[r],
        )
    });
    let reference = p1.rotation.coords;
    let aligned = |q: &UnitQuaternion<f64>| {
        if q.coords.dot(&reference) < 0.0 {
            -q.coords
        } else {
            q.coords
        }
    };
    let (q0, q1, q2, q3) = (
        aligned(&p0.rotation),
        aligned(&p1.rotation),
        aligned(&p2.rotation),
        aligned(&p3.rotation),
    );
    let q = nalgebra::Vector4::from_fn(|r, _| cr(q0[r], q1[r], q2[r], q3[r]));
    let rotation = UnitQuaternion::from_quaternion(Quaternion::from(q));
    Pose::from_parts(Translation3::from(pos), rotation)
}

fn motive_csv(
    names: [&str; 2],
    poses: &[Vec<Pose>],
    variant: &TakeVariant,
    missing: &[(usize, usize); 2],
) -> String {
    let n = poses[0].len();
    let mut out = String::with_capacity(n * 200);
    let rate = variant.rate_hz;
    let _ = writeln!(
        out,
        "Format Version,1.22,Take Name,generated,Capture Frame Rate,{rate:.6},Export Frame Rate,{rate:.6},Capture Start Time,1 Jan 2026 00:00:00 +0000,Total Frames in Take,{n},Total Exported Frames,{n},Rotation Type,Quaternion,Length Units,{},Coordinate Space,Global",
        variant.units.motive_name()
    );
    out.push('\n');
    let cells = |f: &dyn Fn(usize) -> String| -> String {
        (0..2)
            .flat_map(|h| std::iter::repeat_n(f(h), 7))
            .collect::<Vec<_>>()
            .join(",")
    };
    let _ = writeln!(out, ",,{}", cells(&|_| "Rigid Body".into()));
    let _ = writeln!(out, ",,{}", cells(&|h| names[h].to_string()));
    let _ = writeln!(out, ",,{}", cells(&|h| format!("\"ID{h}\"")));
    let kinds = "Rotation,Rotation,Rotation,Rotation,Position,Position,Position";
    let _ = writeln!(out, ",,{kinds},{kinds}");
    let _ = writeln!(out, "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,X,Y,Z,W,X,Y,Z");
    let scale = variant.units.per_meter();
    for k in 0..n {
        let _ = write!(out, "{k},{:.6}", k as f64 / rate);
        for (hand, track) in poses.iter().enumerate() {
            let (first, len) = missing[hand];
            if len > 0 && k >= first && k < first + len {
                out.push_str(",,,,,,,");
                continue;
            }
            let p = &track[k];
            let q = p.rotation.quaternion();
            let t = p.translation.vector * scale;
            let _ = write!(
                out,
                ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                q.i, q.j, q.k, q.w, t.x, t.y, t.z
            );
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_mocap::{Provenance, RigidBodyTrack};

    fn straight_take() -> RigidBodyRecording {
        let track = |x0: f64| RigidBodyTrack {
            name: String::new(),
            frames: (0..121)
                .map(|k| {
                    let t = k as f64 / 120.0;
                    Some(Pose::from_parts(
                        Translation3::new(x0 + 0.1 * t, 1.0, 0.5 * t),
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3 * t),
                    ))
                })
                .collect(),
        };
        let mut l = track(0.0);
        l.name = "l".into();
        let mut r = track(0.4);
        r.name = "r".into();
        RigidBodyRecording {
            rate_hz: 120.0,
            first_frame_number: 0,
            bodies: vec![l, r],
            provenance: Provenance::default(),
        }
    }

    #[test]
    fn the_identity_variant_reproduces_the_source() {
        let src = straight_take();
        let csv = write_variant(&src, ["l", "r"], &TakeVariant::IDENTITY, 1).unwrap();
        let rows: Vec<&str> = csv.lines().skip(7).collect();
        assert_eq!(rows.len(), 121);
        let last: Vec<f64> = rows[120].split(',').map(|c| c.parse().unwrap()).collect();
        assert!(
            (last[6] - 0.1).abs() < 1e-6 && (last[8] - 0.5).abs() < 1e-6,
            "{last:?}"
        );
    }

    #[test]
    fn speed_rate_units_and_gaps_change_what_they_should() {
        let src = straight_take();
        let v = TakeVariant {
            speed: 2.0,
            rate_hz: 240.0,
            units: Units::Millimeters,
            gaps: [5, 0],
            ..TakeVariant::IDENTITY
        };
        let csv = write_variant(&src, ["l", "r"], &v, 3).unwrap();
        assert!(
            csv.lines()
                .next()
                .unwrap()
                .contains("Length Units,Millimeters")
        );
        let rows: Vec<&str> = csv.lines().skip(7).collect();
        // 1 s at speed 2 is 0.5 s; at 240 Hz that is 121 frames.
        assert_eq!(rows.len(), 121);
        let empty = rows.iter().filter(|r| r.contains(",,,,,,,")).count();
        assert_eq!(empty, 5);
        let last: Vec<f64> = rows[120].split(',').map(|c| c.parse().unwrap()).collect();
        assert!((last[8] - 500.0).abs() < 1e-3, "{last:?}");
    }
}
