//! Diverging blue–white–red colour map and the mapping of scalar values onto it.

/// Control points at t = -1, -0.75, …, 1 (ColorBrewer RdBu, 9 classes, reversed so
/// that negative is blue).
const RD_BU: [[u8; 3]; 9] = [
    [33, 102, 172],
    [67, 147, 195],
    [146, 197, 222],
    [209, 229, 240],
    [247, 247, 247],
    [253, 219, 199],
    [244, 165, 130],
    [214, 96, 77],
    [178, 24, 43],
];

/// Diverging colour map: `t = -1` blue, `0` white, `+1` red, piecewise linear in
/// between. `t` is clamped to `-1..=1`; `NaN` maps to the white centre.
pub fn colormap_diverging(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let x = (t + 1.0) * 4.0;
    let i = (x.floor() as usize).min(RD_BU.len() - 2);
    let f = x - i as f64;
    std::array::from_fn(|c| {
        let (a, b) = (f64::from(RD_BU[i][c]), f64::from(RD_BU[i + 1][c]));
        (a + (b - a) * f).round() as u8
    })
}

/// The value range the colour map spans: `range` if it is finite with `lo < hi`,
/// otherwise `(-m, m)` with `m` the largest finite `|value|` (1 if there is none or
/// it is 0), i.e. symmetric around 0 by default.
pub(crate) fn resolve_range(values: Option<&[f64]>, range: Option<(f64, f64)>) -> (f64, f64) {
    if let Some((lo, hi)) = range
        && lo.is_finite()
        && hi.is_finite()
        && lo < hi
    {
        return (lo, hi);
    }
    let m = values.unwrap_or(&[]).iter().filter(|v| v.is_finite()).fold(0.0f64, |m, v| m.max(v.abs()));
    let m = if m > 0.0 { m } else { 1.0 };
    (-m, m)
}

/// Maps `value` linearly from `lo..hi` onto `-1..1` (clamped).
pub(crate) fn to_unit(value: f64, (lo, hi): (f64, f64)) -> f64 {
    (-1.0 + 2.0 * (value - lo) / (hi - lo)).clamp(-1.0, 1.0)
}

/// A colour range symmetric around 0 shared by several value sets: `(-r, r)` with `r` the
/// `quantile` (in `0..=1`) of `|value|` over every finite value of every set, clamped to
/// `min_half..=max_half` (`min_half` when there is no finite value). Used so that
/// side-by-side tiles map equal values to equal colours without one outlier washing the
/// rest out.
pub fn shared_range(sets: &[&[f64]], quantile: f64, min_half: f64, max_half: f64) -> (f64, f64) {
    let mut m: Vec<f64> = sets.iter().flat_map(|s| s.iter()).filter(|v| v.is_finite()).map(|v| v.abs()).collect();
    m.sort_by(f64::total_cmp);
    let q = if quantile.is_finite() { quantile.clamp(0.0, 1.0) } else { 1.0 };
    let at = ((m.len() as f64 * q) as usize).min(m.len().saturating_sub(1));
    let r = m.get(at).copied().unwrap_or(min_half).max(min_half).min(max_half.max(min_half));
    (-r, r)
}
