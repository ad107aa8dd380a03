//! PNG output: deterministic RGBA encoding and atomic (temporary file + rename) writing.

use std::fs;
use std::io::{self, Write};
use std::path::Path;

use crate::image::Image;

/// Encodes `image` as an 8-bit RGBA PNG. A buffer shorter or longer than
/// `width * height * 4` is padded with transparent black or cut; an image with a zero
/// dimension (which PNG cannot represent) is encoded as one transparent pixel.
pub fn encode_png(image: &Image) -> Vec<u8> {
    let (width, height, data) = if image.width == 0 || image.height == 0 {
        (1, 1, vec![0u8; 4])
    } else {
        let mut data = image.rgba.clone();
        data.resize(image.width as usize * image.height as usize * 4, 0);
        (image.width, image.height, data)
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    // Renders are flat colour fields with thin lines: the strongest deflate keeps docs panels small.
    encoder.set_compression(png::Compression::High);
    let written =
        encoder.write_header().and_then(|mut writer| writer.write_image_data(&data).and_then(|()| writer.finish()));
    match written {
        Ok(()) => out,
        // Unreachable with the normalised input above; never hand out a partial file.
        Err(_) => Vec::new(),
    }
}

/// Writes `image` as PNG to `path`: the bytes go to a temporary file in the same
/// folder, which is flushed to disk and then renamed over `path`, so readers never see
/// a half-written PNG. The temporary file is removed if anything fails.
pub fn write_png(path: &Path, image: &Image) -> io::Result<()> {
    write_bytes(path, &encode_png(image))
}

/// Writes `bytes` to `path` through a temporary file in the same folder, flushed and then
/// renamed; the temporary file is removed if anything fails.
pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let name =
        path.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "PNG path has no file name"))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let thread: String = format!("{:?}", std::thread::current().id()).chars().filter(char::is_ascii_digit).collect();
    let tmp = dir.join(format!(".{}.{}-{}.tmp", name.to_string_lossy(), std::process::id(), thread));
    let result = (|| {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
