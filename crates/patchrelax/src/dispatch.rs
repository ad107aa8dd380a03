//! One relaxation (docs/method.md §8), whichever loop runs its iterations: the steps every run takes, written once.
//! The settings are validated and the pose checked; the rigid hold (`hold`) fills in the attachment for a rigging
//! run; the mask's meaning (`mask`) wraps the loop; the tangent surface mode's long runs (`stabilise::tangent`) and
//! the shape-preserving λ|μ pairs (`shape`) are runs of the same loop; the relaxed points are checked before they are
//! handed back. The loop itself is the type parameter [`Loop`]: the block kernels (`relax`) or the scalar reference
//! (`reference`), so neither loop imports the other's entry point.

use crate::error::{Error, Result};
use crate::hold::{HoldParams, HoldRest, rigid_hold_from};
use crate::points::{Point, check_points, write_points};
use crate::rest::Rest;
use crate::settings::Settings;
use crate::stats::Stats;
use crate::stencil::Stencils;
use glam::DVec3;

/// A loop of Jacobi iterations on validated f64 points (with the attachment and mask already applied).
pub(crate) trait Loop {
    /// Run `s.iterations` iterations (or fewer, to the tolerance) of the loop on `x`.
    fn iterate(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats;
}

/// Relax `points` in place against `rest` with the loop `L`. Fails on invalid settings, a wrong point count,
/// non-finite points, or a result that is not finite in the caller's float type.
pub(crate) fn relax_with<L: Loop, P: Point>(
    stencils: &Stencils,
    rest: &Rest,
    points: &mut [P],
    settings: &Settings,
) -> Result<Stats> {
    settings.validate(stencils.len())?;
    let mut x = check_points("pose", points, stencils.len())?;
    let held = with_hold(stencils, rest, &x, settings);
    let stats = crate::mask::relax_masked(stencils, rest, &mut x, held.as_ref().unwrap_or(settings), relax_points::<L>);
    write_points(points, &x);
    // Never hand back non-finite points: checked after the write-back, so a value that overflows the caller's
    // float type (f32) is caught too.
    check_points("relaxed", points, stencils.len()).map_err(|e| match e {
        Error::NonFinite { vertex, x, y, z, .. } => {
            Error::NonFiniteResult { vertex, iterations: settings.iterations, x, y, z }
        }
        other => other,
    })?;
    Ok(stats)
}

/// The run on validated f64 points: the tangent mode's motion map, the λ|μ pairs, or the loop itself.
pub(crate) fn relax_points<L: Loop>(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
    // Long runs of the tangent surface mode map the motion of the 3D iteration after the step-damped start
    // (`stabilise::tangent`).
    if crate::stabilise::tangent::uses_motion_map(s) {
        return crate::stabilise::tangent::relax_tangent(stencils, rest, x, s, relax_unmapped::<L>);
    }
    relax_unmapped::<L>(stencils, rest, x, s)
}

/// [`relax_points`] without the tangent mode's motion map: λ|μ pairs or the loop.
fn relax_unmapped<L: Loop>(stencils: &Stencils, rest: &Rest, x: &mut Vec<DVec3>, s: &Settings) -> Stats {
    // Shape-preserving modeling mode: λ|μ pairs of 3D iterations (`shape`).
    if s.pass_band > 0.0 {
        return crate::shape::relax_lambda_mu(stencils, rest, x, s, relax_points::<L>);
    }
    L::iterate(stencils, rest, x, s)
}

/// `settings` with the rigid hold's attachment filled in for relaxing `pose` against `rest`, or `None` when the
/// hold does not apply: switched off, an explicit attachment given, modeling mode (α = 0, the pass band on, or a
/// rest built with the layout prefilter, which is for a rest that is the noisy input itself), the pose is the rest
/// itself (modeling mode's copy of the current mesh), or nothing is rigid. The hold's rest side is built once per
/// rest, by the first run that needs it.
pub(crate) fn with_hold(stencils: &Stencils, rest: &Rest, pose: &[DVec3], s: &Settings) -> Option<Settings> {
    let modeling = s.alpha == 0.0 || s.pass_band > 0.0 || rest.settings().layout_prefilter > 0;
    if !s.hold_rigid || s.attachment.is_some() || modeling {
        return None;
    }
    let rest_points = rest.points();
    if rest_points.len() != pose.len() || rest_points == pose {
        return None;
    }
    let p = HoldParams::default();
    let rest_lo = rest.hold_rest.get_or_init(|| HoldRest::new(stencils, rest_points, &p));
    let mut attachment = rigid_hold_from(stencils, rest_points, rest_lo, pose, &p);
    // Welded seam vertices move as one: one target (the group's mean) and the group's smallest weight.
    if s.weld_seams && !s.pin_boundary {
        let seams = rest.seams();
        for g in 0..seams.len() {
            let group = seams.group(g);
            let mean = group.iter().map(|&v| DVec3::from_array(attachment.targets[v as usize])).sum::<DVec3>()
                / group.len().max(1) as f64;
            let weight = group.iter().map(|&v| attachment.weights[v as usize]).fold(1.0, f64::min);
            for &v in group {
                attachment.targets[v as usize] = mean.to_array();
                attachment.weights[v as usize] = weight;
            }
        }
    }
    attachment.weights.iter().any(|&a| a > 0.0).then(|| Settings { attachment: Some(attachment), ..s.clone() })
}
