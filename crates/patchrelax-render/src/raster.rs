//! Z-buffered scan conversion at (super-sampled) pixel resolution: filled triangles
//! with interpolated depth and brightness, coverage-based anti-aliased lines that are
//! depth-tested against the z-buffer, and box-filter downsampling.

use crate::shade;

/// Colour and depth buffers; smaller depth is nearer.
pub(crate) struct Raster {
    pub(crate) width: usize,
    pub(crate) height: usize,
    color: Vec<[u8; 3]>,
    depth: Vec<f64>,
}

/// A projected vertex: pixel x, pixel y, depth.
pub(crate) type ScreenPoint = [f64; 3];

fn edge(a: ScreenPoint, b: ScreenPoint, x: f64, y: f64) -> f64 {
    (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
}

/// Pixel index range whose centres lie in `lo..=hi`, clamped to `0..n`.
fn pixel_span(lo: f64, hi: f64, n: usize) -> Option<(usize, usize)> {
    let first = (lo - 0.5).ceil().max(0.0);
    let last = (hi - 0.5).floor().min(n as f64 - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

impl Raster {
    pub(crate) fn new(width: usize, height: usize, background: [u8; 3]) -> Raster {
        Raster { width, height, color: vec![background; width * height], depth: vec![f64::INFINITY; width * height] }
    }

    /// Fills a triangle (either winding) whose pixel colour is `color` times the
    /// brightness interpolated from `brightness` at its corners; nearer depth wins,
    /// ties keep the first drawn.
    pub(crate) fn fill_triangle(&mut self, v: [ScreenPoint; 3], brightness: [f64; 3], color: [u8; 3]) {
        let area = edge(v[0], v[1], v[2][0], v[2][1]);
        if !area.is_finite() || area.abs() <= 1e-12 || !v.iter().all(|p| crate::vecmath::is_finite(*p)) {
            return;
        }
        let (xs, ys) = (v.map(|p| p[0]), v.map(|p| p[1]));
        let min = |a: [f64; 3]| a[0].min(a[1]).min(a[2]);
        let max = |a: [f64; 3]| a[0].max(a[1]).max(a[2]);
        let (Some((x0, x1)), Some((y0, y1))) =
            (pixel_span(min(xs), max(xs), self.width), pixel_span(min(ys), max(ys), self.height))
        else {
            return;
        };
        const EPS: f64 = -1e-9;
        for py in y0..=y1 {
            let fy = py as f64 + 0.5;
            for px in x0..=x1 {
                let fx = px as f64 + 0.5;
                let w0 = edge(v[1], v[2], fx, fy) / area;
                let w1 = edge(v[2], v[0], fx, fy) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < EPS || w1 < EPS || w2 < EPS {
                    continue;
                }
                let z = w0 * v[0][2] + w1 * v[1][2] + w2 * v[2][2];
                let at = py * self.width + px;
                if z < self.depth[at] {
                    self.depth[at] = z;
                    let b = w0 * brightness[0] + w1 * brightness[1] + w2 * brightness[2];
                    self.color[at] = shade::apply(color, b);
                }
            }
        }
    }

    /// Blends an anti-aliased line of half-width `half_width` pixels (round caps) in
    /// `color` with opacity `alpha`. A pixel is drawn only where the line's depth is
    /// within `bias` of the z-buffer, so edges hidden behind surfaces do not show.
    pub(crate) fn draw_line(
        &mut self,
        a: ScreenPoint,
        b: ScreenPoint,
        half_width: f64,
        color: [u8; 3],
        alpha: f64,
        bias: f64,
    ) {
        if !crate::vecmath::is_finite(a) || !crate::vecmath::is_finite(b) {
            return;
        }
        let x_major = (b[0] - a[0]).abs() >= (b[1] - a[1]).abs();
        // Work in (major, minor) coordinates so both cases share one loop.
        let swap = |p: ScreenPoint| if x_major { p } else { [p[1], p[0], p[2]] };
        let (a, b) = (swap(a), swap(b));
        let (n_major, n_minor) = if x_major { (self.width, self.height) } else { (self.height, self.width) };
        let reach = half_width + 1.0;
        let Some((m0, m1)) = pixel_span(a[0].min(b[0]) - reach, a[0].max(b[0]) + reach, n_major) else {
            return;
        };
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let minor_reach = 1.5 * reach + 1.0;
        for m in m0..=m1 {
            let fm = m as f64 + 0.5;
            let t = if dx != 0.0 { ((fm - a[0]) / dx).clamp(0.0, 1.0) } else { 0.0 };
            let centre = a[1] + t * dy;
            let Some((n0, n1)) = pixel_span(centre - minor_reach, centre + minor_reach, n_minor) else {
                continue;
            };
            for n in n0..=n1 {
                let fnn = n as f64 + 0.5;
                let s = if len2 > 0.0 { (((fm - a[0]) * dx + (fnn - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let dist = (fm - a[0] - s * dx).hypot(fnn - a[1] - s * dy);
                let coverage = (half_width + 0.5 - dist).clamp(0.0, 1.0);
                if coverage <= 0.0 {
                    continue;
                }
                let (px, py) = if x_major { (m, n) } else { (n, m) };
                let at = py * self.width + px;
                let z = a[2] + s * (b[2] - a[2]);
                if z > self.depth[at] + bias {
                    continue;
                }
                let k = coverage * alpha;
                let old = self.color[at];
                self.color[at] =
                    std::array::from_fn(|c| (f64::from(old[c]) * (1.0 - k) + f64::from(color[c]) * k).round() as u8);
            }
        }
    }

    /// Averages `factor`×`factor` blocks into RGB rows of `width / factor` pixels.
    pub(crate) fn downsample(&self, factor: usize) -> Vec<[u8; 3]> {
        let f = factor.max(1);
        let (w, h) = (self.width / f, self.height / f);
        let n = (f * f) as u32;
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0u32; 3];
                for sy in 0..f {
                    for sx in 0..f {
                        let p = self.color[(y * f + sy) * self.width + x * f + sx];
                        for c in 0..3 {
                            sum[c] += u32::from(p[c]);
                        }
                    }
                }
                out.push(sum.map(|s| ((s + n / 2) / n) as u8));
            }
        }
        out
    }
}
