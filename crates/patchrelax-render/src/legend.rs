//! Colour-bar legend: a horizontal diverging colour bar with a title above it and
//! tick labels below, drawn in the bitmap font into a strip at the bottom of the image.

use crate::colormap::colormap_diverging;
use crate::font::{draw_text, fit_text, text_width};
use crate::image::{Image, contrast_ink};

/// Strip height in font-scale units: padding, title, gap, bar, ticks, labels, padding.
const STRIP_UNITS: u32 = 4 + 7 + 3 + 8 + 4 + 7 + 4;

pub(crate) fn font_scale(width: u32, height: u32) -> u32 {
    (width.min(height) / 300).clamp(1, 3)
}

/// Height of a legend strip drawn at font scale `scale`.
pub(crate) fn strip_height_at(scale: u32) -> u32 {
    STRIP_UNITS * scale.max(1)
}

/// Height of the legend strip for a `width`×`height` image, or 0 when the image is
/// too small to hold one (it would take more than half the height).
pub(crate) fn strip_height(width: u32, height: u32) -> u32 {
    let s = font_scale(width, height);
    let h = STRIP_UNITS * s;
    if h * 2 <= height && width >= 60 * s { h } else { 0 }
}

/// Tick label for `value` with a precision suited to the tick spacing `step`.
pub(crate) fn format_tick(value: f64, step: f64) -> String {
    let decimals =
        if step > 0.0 && step.is_finite() { ((-step.log10()).ceil() + 1.0).clamp(0.0, 6.0) as usize } else { 2 };
    let text = format!("{value:+.decimals$}");
    if text[1..].chars().all(|c| c == '0' || c == '.') { "0".to_string() } else { text }
}

/// Draws the legend into the strip starting at row `top`: `title`, a bar spanning
/// `range` (lo at the left, hi at the right) and tick labels.
pub(crate) fn draw(image: &mut Image, top: u32, title: &str, range: (f64, f64), background: [u8; 3]) {
    draw_at(image, top, title, range, background, font_scale(image.width, image.height));
}

/// [`draw`] at an explicit font scale (a strip below several tiles).
pub(crate) fn draw_at(image: &mut Image, top: u32, title: &str, range: (f64, f64), background: [u8; 3], scale: u32) {
    let s = scale.max(1);
    let ink = contrast_ink(background);
    let (w, si) = (image.width, i64::from(s));
    let bar_w = (w / 5 * 3).min(w.saturating_sub(8 * s)).max(1);
    let bar_x = i64::from((w - bar_w) / 2);
    let top = i64::from(top);

    let title = fit_text(title, s, w.saturating_sub(4 * s));
    let title_x = (i64::from(w) - i64::from(text_width(&title, s))) / 2;
    draw_text(image, title_x, top + 4 * si, &title, s, ink);

    let bar_y = top + 14 * si;
    for x in 0..i64::from(bar_w) {
        let t = -1.0 + 2.0 * (x as f64 + 0.5) / f64::from(bar_w);
        image.fill_rect(bar_x + x, bar_y, 1, 8 * si, colormap_diverging(t));
    }
    // Thin outline so the white middle stays visible on light backgrounds.
    image.fill_rect(bar_x - 1, bar_y - 1, i64::from(bar_w) + 2, 1, ink);
    image.fill_rect(bar_x - 1, bar_y + 8 * si, i64::from(bar_w) + 2, 1, ink);
    image.fill_rect(bar_x - 1, bar_y - 1, 1, 8 * si + 2, ink);
    image.fill_rect(bar_x + i64::from(bar_w), bar_y - 1, 1, 8 * si + 2, ink);

    let (lo, hi) = range;
    let label_w = |n: u32| {
        (0..n)
            .map(|k| {
                text_width(
                    &format_tick(lo + (hi - lo) * f64::from(k) / f64::from(n - 1), (hi - lo) / f64::from(n - 1)),
                    s,
                )
            })
            .max()
            .unwrap_or(0)
    };
    let ticks = if bar_w / 4 >= label_w(5) + 4 * s { 5 } else { 3 };
    let step = (hi - lo) / f64::from(ticks - 1);
    for k in 0..ticks {
        let x = bar_x + i64::from((bar_w - 1) * k / (ticks - 1));
        image.fill_rect(x, bar_y + 8 * si, si, 3 * si, ink);
        let label = format_tick(lo + step * f64::from(k), step);
        let lw = i64::from(text_width(&label, s));
        let lx = (x - lw / 2).clamp(si, (i64::from(w) - lw - si).max(si));
        draw_text(image, lx, bar_y + 12 * si, &label, s, ink);
    }
}
