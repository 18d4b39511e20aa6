//! The bag metrics of one marker cloud, and the pipeline that computes them (`docs/metrics.md`).
//!
//! Stages, in order: clean the input → transform to the robot frame → median box filter →
//! duplicates (BILBO drop or robust merge) → outliers (robust only) → rim split → volume of the
//! 3-D hull of all filtered points → rim hull area → alpha → alpha-shape area → elongation →
//! ratios and decisions. Every degenerate case ends in a defined value or `None` plus a status
//! flag; nothing here panics on any input.

use serde::{Deserialize, Serialize};

use crate::MetricsError;
use crate::alpha_shape::{AlphaArea, alpha_shape_area};
use crate::bag::BagProfile;
use crate::box_filter::box_filter;
use crate::config::{MetricsConfig, MetricsMode};
use crate::duplicates::{drop_close_to_earlier, merge_union_find};
use crate::elongation::pca_elongation;
use crate::hull2d::convex_hull_2d;
use crate::input::clean_input;
use crate::outliers::remove_outliers;
use crate::rim::{split_mid_height, split_quantile};
use crate::status::StatusFlags;
use crate::transform::RigidTransform;
use crate::volume::{NoVolume, hull_volume_m3};

/// BILBO's duplicate distance (m).
const BILBO_DUPLICATE_M: f64 = 0.001;
/// m² → cm², m³ → L, as divisions (the way the authors' code converts, for bit-level agreement).
const M2_PER_CM2: f64 = 0.0001;
const M3_PER_L: f64 = 0.001;

/// The metrics of one cloud. `None` means undefined for this frame (see `status` for why); JSON
/// shows it as `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetrics {
    /// The pipeline that produced these numbers.
    pub mode: MetricsMode,
    /// Points handed in.
    pub n_in: usize,
    /// Points with finite, in-range coordinates.
    pub n_valid: usize,
    /// Dropped by the median box filter.
    pub n_box_outliers: usize,
    /// Dropped (BILBO) or merged away (robust) as near-duplicates.
    pub n_duplicates: usize,
    /// Removed by the robust outlier filter (0 in BILBO mode).
    pub n_outliers: usize,
    /// Points after filtering (P_F; the volume uses all of them).
    pub n_filtered: usize,
    /// Rim points (P_R).
    pub n_rim: usize,
    /// Vertices of the rim's 2-D convex hull (0 if it is degenerate).
    pub hull2d_nverts: usize,
    /// Volume of the 3-D convex hull of P_F (L); 0 if flat.
    pub volume_l: Option<f64>,
    /// Convex-hull area of the projected rim, A_CH (cm²); 0 if degenerate.
    pub area_ch_cm2: Option<f64>,
    /// `alpha = k·A_CH[cm²] + b` (1/m).
    pub alpha: Option<f64>,
    /// Alpha-shape area A_alpha (cm²), alphashape-1.3.1 semantics.
    pub area_alpha_cm2: Option<f64>,
    /// Directed elongation E (< 1: elongated along robot x, > 1: along robot y).
    pub elongation: Option<f64>,
    /// |1 − E|.
    pub delta_elongation: Option<f64>,
    /// A_alpha / A_max.
    pub area_ratio: Option<f64>,
    /// V / V_max.
    pub volume_ratio: Option<f64>,
    /// area_ratio ≥ open_area_ratio and volume_ratio ≥ open_volume_ratio.
    pub open: Option<bool>,
    /// open and E outside [1 − tol, 1 + tol]: the bag needs a refinement move.
    pub refine: Option<bool>,
    /// Comparison: AutoBag-style area, the rim's convex-hull area (cm²).
    pub autobag_area_cm2: Option<f64>,
    /// Comparison: AutoBag-style undirected elongation sqrt(λ1/λ2) ≥ 1.
    pub autobag_elongation: Option<f64>,
    /// What happened on the way (degenerate cases, dropped points).
    pub status: StatusFlags,
}

impl BagMetrics {
    fn undefined(mode: MetricsMode, n_in: usize) -> BagMetrics {
        BagMetrics {
            mode,
            n_in,
            n_valid: 0,
            n_box_outliers: 0,
            n_duplicates: 0,
            n_outliers: 0,
            n_filtered: 0,
            n_rim: 0,
            hull2d_nverts: 0,
            volume_l: None,
            area_ch_cm2: None,
            alpha: None,
            area_alpha_cm2: None,
            elongation: None,
            delta_elongation: None,
            area_ratio: None,
            volume_ratio: None,
            open: None,
            refine: None,
            autobag_area_cm2: None,
            autobag_elongation: None,
            status: StatusFlags::empty(),
        }
    }
}

/// Intermediate results a test or a diagnostic view may want beside the metrics.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Diagnostics {
    /// Projected rim points (robot x, y), in pipeline order.
    pub rim_xy: Vec<[f64; 2]>,
    /// The alpha-shape areas when the Delaunay path ran.
    pub alpha_area: Option<AlphaArea>,
}

/// Computes the bag metrics of one marker cloud.
///
/// `points` are marker positions in the mocap frame (OptiTrack metres, Y up), in the order the
/// mocap system reported them (BILBO's duplicate rule depends on the order). Bad points and
/// degenerate clouds give metrics with `None` fields and status flags; an error is returned only
/// for an invalid `bag` or `cfg`.
///
/// ```
/// use bilbo_metrics::{BagProfile, MetricsConfig, StatusFlags, compute_metrics};
///
/// // Bag A held open: a rim ring of 16 markers 9 cm round (Y up), 8 inside-rim markers 1.5 cm
/// // lower, 6 bottom markers 25 cm below.
/// let ring = |n: usize, r: f64, y: f64, phase: f64| {
///     (0..n).map(move |i| {
///         let t = phase + i as f64 * std::f64::consts::TAU / n as f64;
///         [r * t.sin(), y, r * t.cos()]
///     })
/// };
/// let mut cloud: Vec<[f64; 3]> = ring(16, 0.09, 1.0, 0.0).collect();
/// cloud.extend(ring(8, 0.075, 0.985, 0.2));
/// cloud.extend(ring(6, 0.04, 0.75, 0.0));
/// let bag = BagProfile::builtin("A").expect("a built-in bag");
/// let cfg = MetricsConfig::default();
/// let clean = compute_metrics(&cloud, bag, &cfg)?;
/// assert!(clean.status.is_empty());
/// // The opening counts as area (the alpha shape's enclosed hole): about the 9 cm disc.
/// let area = clean.area_alpha_cm2.expect("an area");
/// assert!(area > 200.0 && area < 255.0, "{area}");
/// assert_eq!(clean.open, Some(false)); // wide enough, but not yet deep enough (volume ratio)
///
/// // A lost marker (NaN) and a reflection 3 m away change the flags, not the numbers.
/// let mut noisy = cloud.clone();
/// noisy.push([f64::NAN, 1.0, 0.0]);
/// noisy.push([3.0, 1.0, 0.0]);
/// let m = compute_metrics(&noisy, bag, &cfg)?;
/// assert!(m.status.contains(StatusFlags::NON_FINITE_DROPPED));
/// assert!(m.status.contains(StatusFlags::BOX_OUTLIERS_DROPPED));
/// assert_eq!((m.area_alpha_cm2, m.volume_l), (clean.area_alpha_cm2, clean.volume_l));
/// # Ok::<(), bilbo_metrics::MetricsError>(())
/// ```
pub fn compute_metrics(
    points: &[[f64; 3]],
    bag: &BagProfile,
    cfg: &MetricsConfig,
) -> Result<BagMetrics, MetricsError> {
    run(points, bag, cfg).map(|(m, _)| m)
}

pub(crate) fn run(
    points: &[[f64; 3]],
    bag: &BagProfile,
    cfg: &MetricsConfig,
) -> Result<(BagMetrics, Diagnostics), MetricsError> {
    bag.validate()?;
    cfg.validate()?;
    let mut m = BagMetrics::undefined(cfg.mode, points.len());
    let mut diag = Diagnostics {
        rim_xy: Vec::new(),
        alpha_area: None,
    };

    // 1. Validate.
    let clean = clean_input(points, cfg.max_abs_coordinate_m);
    if clean.n_non_finite > 0 {
        m.status |= StatusFlags::NON_FINITE_DROPPED;
    }
    if clean.n_out_of_range > 0 {
        m.status |= StatusFlags::OUT_OF_RANGE_DROPPED;
    }
    m.n_valid = clean.points.len();
    if m.n_valid < 4 {
        m.status |= StatusFlags::TOO_FEW_POINTS;
        return Ok((m, diag));
    }

    // Robot frame: x, y horizontal, z up.
    let to_robot = match cfg.mode {
        MetricsMode::BilboCompatible => &RigidTransform::BILBO_AXIS_SWAP,
        MetricsMode::Robust => &cfg.robust.mocap_to_robot,
    };
    let robot: Vec<[f64; 3]> = clean.points.iter().map(|p| to_robot.apply(*p)).collect();

    // 2–3. Box filter, duplicates, outliers.
    let (boxed, n_box) = box_filter(&robot, bag.width_m);
    m.n_box_outliers = n_box;
    if n_box > 0 {
        m.status |= StatusFlags::BOX_OUTLIERS_DROPPED;
    }
    let filtered = match cfg.mode {
        MetricsMode::BilboCompatible => {
            let (kept, n_dup) = drop_close_to_earlier(&boxed, BILBO_DUPLICATE_M);
            m.n_duplicates = n_dup;
            if n_dup > 0 {
                m.status |= StatusFlags::DUPLICATES_DROPPED;
            }
            kept
        }
        MetricsMode::Robust => {
            let (merged, n_dup) = merge_union_find(&boxed, cfg.robust.duplicate_merge_m);
            m.n_duplicates = n_dup;
            if n_dup > 0 {
                m.status |= StatusFlags::DUPLICATES_MERGED;
            }
            let (kept, n_out) = remove_outliers(&merged, &cfg.robust.outliers);
            m.n_outliers = n_out;
            if n_out > 0 {
                m.status |= StatusFlags::OUTLIERS_REMOVED;
            }
            kept
        }
    };
    m.n_filtered = filtered.len();

    // 4–5. Rim split and projection.
    let heights: Vec<f64> = filtered.iter().map(|p| p[2]).collect();
    let split = match cfg.mode {
        MetricsMode::BilboCompatible => split_mid_height(&heights),
        MetricsMode::Robust => split_quantile(&heights, &cfg.robust.height_split),
    };
    if split.flat {
        m.status |= StatusFlags::FLAT_ALL_RIM;
    }
    diag.rim_xy = filtered
        .iter()
        .zip(&split.is_rim)
        .filter(|(_, rim)| **rim)
        .map(|(p, _)| [p[0], p[1]])
        .collect();
    let q = &diag.rim_xy;
    m.n_rim = q.len();

    // 6. Volume.
    let volume_m3 = match hull_volume_m3(&filtered) {
        Ok(v) => v,
        Err(reason) => {
            m.status |= StatusFlags::DEGENERATE_VOLUME;
            if reason == NoVolume::AlgorithmError {
                m.status |= StatusFlags::HULL_ALGORITHM_ERROR;
            }
            0.0
        }
    };
    let volume_l = volume_m3 / M3_PER_L;
    m.volume_l = Some(volume_l);
    m.volume_ratio = Some(volume_l / bag.volume_max_l);

    // 7. Rim hull area.
    let hull = convex_hull_2d(q);
    let area_ch_cm2 = hull.as_ref().map_or(0.0, |h| h.area_m2 / M2_PER_CM2);
    m.hull2d_nverts = hull.as_ref().map_or(0, |h| h.vertices.len());
    m.area_ch_cm2 = Some(area_ch_cm2);
    m.autobag_area_cm2 = Some(area_ch_cm2);

    // 8. Alpha.
    let alpha = bag.alpha(area_ch_cm2);
    m.alpha = Some(alpha);

    let Some(hull) = hull else {
        m.status |= StatusFlags::DEGENERATE_RIM | StatusFlags::ELONGATION_UNDEFINED;
        return Ok((m, diag));
    };

    // 9. Alpha-shape area (alphashape 1.3.1: convex hull for < 4 points or alpha ≤ 0).
    m.area_alpha_cm2 = if q.len() < 4 {
        m.status |= StatusFlags::FEW_RIM_POINTS_CONVEX_FALLBACK;
        Some(area_ch_cm2)
    } else if alpha <= 0.0 {
        m.status |= StatusFlags::ALPHA_NON_POSITIVE_CONVEX_FALLBACK;
        Some(area_ch_cm2)
    } else {
        match alpha_shape_area(q, alpha) {
            Ok(a) => {
                diag.alpha_area = Some(a);
                if a.n_accepted == 0 {
                    m.status |= StatusFlags::EMPTY_ALPHA_SHAPE;
                    Some(0.0)
                } else {
                    Some(a.area_m2 / M2_PER_CM2)
                }
            }
            Err(_) => {
                m.status |= StatusFlags::TRIANGULATION_FAILED;
                None
            }
        }
    };
    m.area_ratio = m.area_alpha_cm2.map(|a| a / bag.area_max_cm2);

    // 10. Elongation.
    match pca_elongation(&hull.vertices) {
        Some(e) => {
            m.elongation = Some(e.directed);
            m.delta_elongation = Some((1.0 - e.directed).abs());
            m.autobag_elongation = Some(e.undirected);
        }
        None => m.status |= StatusFlags::ELONGATION_UNDEFINED,
    }

    // 11. Decisions.
    m.open = match (m.area_ratio, m.volume_ratio) {
        (Some(a), Some(v)) => Some(a >= cfg.open_area_ratio && v >= cfg.open_volume_ratio),
        _ => None,
    };
    m.refine = match (m.open, m.elongation) {
        (Some(false), _) => Some(false),
        (Some(true), Some(e)) => {
            Some(e < 1.0 - cfg.elongation_tolerance || e > 1.0 + cfg.elongation_tolerance)
        }
        _ => None,
    };
    Ok((m, diag))
}
