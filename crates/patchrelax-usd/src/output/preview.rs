//! The preview root layer (`--preview FILE`): a `.usda` layer whose only content is `subLayers = [@output@,
//! @input@]` (the relaxed layer over the untouched input, paths relative to the preview's folder) plus the
//! input's layer metadata, so `usdview FILE` shows the relaxed result with the input's timeline and units.
//!
//! The sublayers get no offsets: the output layer's samples are already at stage times.

use crate::error::{Error, Result};
use crate::input::read::LayerMetadata;
use crate::output::atomic::{Staged, absolute, folder};
use crate::output::write::{new_layer, stage_layer};
use openusd::sdf::{AbstractData, FieldKey, Path as SdfPath, Value};
use std::path::{Component, Path, PathBuf};

/// Build and stage the preview layer at `dest` sublayering `output` over `input`.
pub fn stage_preview(meta: &LayerMetadata, dest: &Path, output: &Path, input: &Path) -> Result<Staged> {
    let base = absolute(&folder(dest));
    let rel = |p: &Path| -> Result<String> {
        let abs = absolute(p);
        let r = relative(&base, &abs).ok_or_else(|| {
            Error::output(dest, format!("cannot express {} relative to the preview's folder", p.display()))
        })?;
        let s = r.to_str().ok_or_else(|| Error::output(dest, "path is not valid UTF-8"))?;
        // `\` separates folders only on Windows; elsewhere it is a character of the name and stays.
        let s = if std::path::MAIN_SEPARATOR == '\\' { s.replace('\\', "/") } else { s.to_owned() };
        Ok(if s.starts_with("../") { s } else { format!("./{s}") })
    };
    let mut data = new_layer(meta);
    data.set_field(
        &SdfPath::abs_root(),
        FieldKey::SubLayers.as_str(),
        Value::StringVec(vec![rel(output)?, rel(input)?]),
    );
    stage_layer(&data, dest)
}

/// `target` relative to the folder `base` (both absolute), or `None` across roots (e.g. Windows drives).
pub fn relative(base: &Path, target: &Path) -> Option<PathBuf> {
    let b: Vec<Component> = base.components().collect();
    let t: Vec<Component> = target.components().collect();
    if b.first() != t.first() {
        return None;
    }
    let common = b.iter().zip(&t).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::relative;
    use std::path::{Path, PathBuf};

    #[test]
    fn relative_paths_walk_up_and_down() {
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/b/c.usda")), Some(PathBuf::from("c.usda")));
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/d/c.usda")), Some(PathBuf::from("../d/c.usda")));
    }
}
