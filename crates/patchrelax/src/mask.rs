//! The mask's meaning (`Settings::mask_mode`, beyond the talk): a step mask scales each iteration's step inside the
//! loop; a blend mask runs the loop with its zeros as pins and blends the result per vertex, as Maya's deltaMush and
//! Blender's Corrective Smooth weights do. Either loop (block kernels or reference) runs through it.

use crate::rest::Rest;
use crate::settings::Settings;
use crate::stats::Stats;
use crate::stencil::Stencils;
use glam::DVec3;

/// Run `relax_points` on `x` with the mask's meaning (`Settings::mask_mode`): a step mask is the loop's own; a blend
/// mask runs the loop with its zeros as pins and blends the result per vertex, `x_i + m_i (relaxed_i − x_i)`.
pub(crate) fn relax_masked(
    stencils: &Stencils,
    rest: &Rest,
    x: &mut Vec<DVec3>,
    s: &Settings,
    relax_points: fn(&Stencils, &Rest, &mut Vec<DVec3>, &Settings) -> Stats,
) -> Stats {
    let Some(mask) = s.mask.as_deref().filter(|_| s.mask_mode == crate::settings::MaskMode::Blend) else {
        return relax_points(stencils, rest, x, s);
    };
    let input = x.clone();
    let pins = mask.iter().map(|&m| if m > 0.0 { 1.0 } else { 0.0 }).collect();
    let stats = relax_points(stencils, rest, x, &Settings { mask: Some(pins), ..s.clone() });
    // A mask of 1 keeps the relaxed point bit for bit, so a mask of 0s and 1s gives the step meaning's result.
    for ((p, q), &m) in x.iter_mut().zip(&input).zip(mask).filter(|(_, m)| **m < 1.0) {
        *p = *q + m * (*p - *q);
    }
    stats
}
