//! `Image`: an owned 8-bit RGBA raster (row-major, top row first) with clipped pixel access.

/// An 8-bit RGBA image, row-major from the top-left corner, 4 bytes per pixel.
///
/// Images made by this crate are always opaque and have
/// `rgba.len() == width * height * 4`; functions taking an `Image` tolerate a
/// mismatched buffer (missing pixels read as absent and are skipped).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Image {
    /// An opaque image filled with `rgb`.
    pub fn new(width: u32, height: u32, rgb: [u8; 3]) -> Image {
        let pixel = [rgb[0], rgb[1], rgb[2], 255];
        let count = width as usize * height as usize;
        Image { width, height, rgba: pixel.repeat(count) }
    }

    fn offset(&self, x: u32, y: u32) -> Option<usize> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let at = (y as usize * self.width as usize + x as usize) * 4;
        (at + 4 <= self.rgba.len()).then_some(at)
    }

    /// The RGBA value at `(x, y)`, or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        let at = self.offset(x, y)?;
        let p = &self.rgba[at..at + 4];
        Some([p[0], p[1], p[2], p[3]])
    }

    /// Sets an opaque pixel; coordinates outside the image are ignored.
    pub fn set_pixel(&mut self, x: i64, y: i64, rgb: [u8; 3]) {
        let (Ok(x), Ok(y)) = (u32::try_from(x), u32::try_from(y)) else {
            return;
        };
        if let Some(at) = self.offset(x, y) {
            self.rgba[at..at + 4].copy_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
        }
    }

    /// Fills a rectangle, clipped to the image.
    pub(crate) fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, rgb: [u8; 3]) {
        for yy in y.max(0)..(y + h).min(i64::from(self.height)) {
            for xx in x.max(0)..(x + w).min(i64::from(self.width)) {
                self.set_pixel(xx, yy, rgb);
            }
        }
    }

    /// Copies `src` with its top-left corner at `(x, y)`, clipped to this image.
    pub(crate) fn blit(&mut self, src: &Image, x: u32, y: u32) {
        for sy in 0..src.height {
            for sx in 0..src.width {
                if let (Some(p), Some(at)) =
                    (src.pixel(sx, sy), self.offset(x.saturating_add(sx), y.saturating_add(sy)))
                {
                    self.rgba[at..at + 4].copy_from_slice(&p);
                }
            }
        }
    }
}

/// Dark text on light backgrounds, light text on dark ones.
pub(crate) fn contrast_ink(background: [u8; 3]) -> [u8; 3] {
    let luma = 0.299 * f64::from(background[0]) + 0.587 * f64::from(background[1]) + 0.114 * f64::from(background[2]);
    if luma > 128.0 { [25, 25, 30] } else { [235, 235, 235] }
}
