//! Whether Pixar's USD will find the patchrelax file-format plugin: `relax --live` writes a recipe that only the
//! plugin can open, and without it pxr shows a `--preview` of the unrelaxed input with only "Cannot determine file
//! format". The plugin is found as pxr finds it: a `plugInfo.json` in (or named by) an entry of
//! `PXR_PLUGINPATH_NAME`, following its `Includes` patterns (`*` matches one folder name), that declares the
//! `PatchRelaxFileFormat` type.

use std::path::{Path, PathBuf};

/// The plugin type the patchrelax `plugInfo.json` declares.
const PLUGIN_TYPE: &str = "PatchRelaxFileFormat";

/// `None` when `plugin_path` (the value of `PXR_PLUGINPATH_NAME`) reaches a `plugInfo.json` declaring the plugin,
/// else the reason, for a warning.
pub fn unreachable_reason(plugin_path: Option<&str>) -> Option<String> {
    let entries: Vec<&str> = plugin_path.unwrap_or_default().split(':').filter(|e| !e.is_empty()).collect();
    if entries.is_empty() {
        return Some("PXR_PLUGINPATH_NAME is not set".into());
    }
    if entries.iter().any(|e| declares(&plug_info(Path::new(e)), 0)) {
        return None;
    }
    Some(format!("no plugInfo.json declaring {PLUGIN_TYPE} is reached from PXR_PLUGINPATH_NAME={}", entries.join(":")))
}

/// The `plugInfo.json` an entry names: the file itself, or `plugInfo.json` in the folder.
fn plug_info(entry: &Path) -> PathBuf {
    if entry.extension().is_some_and(|e| e == "json") { entry.to_path_buf() } else { entry.join("plugInfo.json") }
}

/// Whether the `plugInfo.json` at `file` declares the plugin, directly or through its `Includes` (at most 4 deep).
fn declares(file: &Path, depth: usize) -> bool {
    let Ok(text) = std::fs::read_to_string(file) else { return false };
    if text.contains(&format!("\"{PLUGIN_TYPE}\"")) {
        return true;
    }
    // pxr's plugInfo files may hold `#` comment lines, which JSON does not.
    let json: String = text.lines().filter(|l| !l.trim_start().starts_with('#')).collect::<Vec<_>>().join("\n");
    let Ok(value) = serde_json::from_str::<serde_json::Value>(&json) else { return false };
    let base = file.parent().unwrap_or(Path::new("."));
    let includes = value.get("Includes").and_then(|i| i.as_array()).cloned().unwrap_or_default();
    depth < 4
        && includes
            .iter()
            .filter_map(|i| i.as_str())
            .flat_map(|pattern| expand(base, pattern))
            .any(|p| declares(&plug_info(&p), depth + 1))
}

/// The paths matching `pattern` relative to `base` (`*` in a component matches any one name; a pattern ending in
/// `/` names a folder).
fn expand(base: &Path, pattern: &str) -> Vec<PathBuf> {
    let mut paths = vec![if Path::new(pattern).is_absolute() { PathBuf::from("/") } else { base.to_path_buf() }];
    for part in pattern.split('/').filter(|p| !p.is_empty()) {
        paths = paths
            .into_iter()
            .flat_map(|p| -> Vec<PathBuf> {
                if !part.contains('*') {
                    return vec![p.join(part)];
                }
                let Ok(dir) = std::fs::read_dir(&p) else { return vec![] };
                dir.flatten()
                    .map(|e| e.path())
                    .filter(|c| matches(part, &c.file_name().unwrap_or_default().to_string_lossy()))
                    .collect()
            })
            .collect();
    }
    paths
}

/// A glob component match: `*` matches any run of characters.
fn matches(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((head, tail)) => {
            name.starts_with(head)
                && (0..=name.len() - head.len())
                    .any(|k| name.is_char_boundary(head.len() + k) && matches(tail, &name[head.len() + k..]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glob_components() {
        assert!(matches("*", "patchrelax") && matches("patch*", "patchrelax") && matches("*lax", "patchrelax"));
        assert!(!matches("x*", "patchrelax"));
    }

    #[test]
    fn unset_or_empty_is_unreachable() {
        assert!(unreachable_reason(None).unwrap().contains("not set"));
        assert!(unreachable_reason(Some("::")).unwrap().contains("not set"));
    }

    #[test]
    fn an_installed_layout_is_found_through_includes() {
        let dir = std::env::temp_dir().join(format!("patchrelax-live-plugin-{}", std::process::id()));
        let res = dir.join("lib/usd/patchrelax/resources");
        std::fs::create_dir_all(&res).unwrap();
        std::fs::write(dir.join("lib/usd/plugInfo.json"), "# comment\n{ \"Includes\": [\"*/resources/\"] }\n").unwrap();
        let usd = dir.join("lib/usd");
        let reason = unreachable_reason(Some(usd.to_str().unwrap()));
        assert!(reason.unwrap().contains(PLUGIN_TYPE));
        std::fs::write(
            res.join("plugInfo.json"),
            "{\"Plugins\": [{\"Info\": {\"Types\": {\"PatchRelaxFileFormat\": {}}}}]}",
        )
        .unwrap();
        assert_eq!(unreachable_reason(Some(&format!("/nonexistent:{}", usd.display()))), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
