//! Test stages for the input's unit tests: layers written to a temporary folder of their own (usda text, or any
//! layer the caller writes there) and opened as the processor opens its input.

use super::read::{self, Input};
use std::path::{Path, PathBuf};

/// A temporary folder of layers, removed when dropped.
pub(crate) struct TestDir(PathBuf);

impl TestDir {
    pub(crate) fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("patchrelax-input-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TestDir(dir)
    }

    /// The path of `name` in the folder.
    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Write `text` (a usda layer without its `#usda 1.0` line) as `name`; its path.
    pub(crate) fn usda(&self, name: &str, text: &str) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, format!("#usda 1.0\n{text}\n")).unwrap();
        path
    }

    /// Open `path` as `patchrelax relax` does.
    pub(crate) fn open(&self, path: &Path) -> Input {
        read::open(path).unwrap_or_else(|e| panic!("{e}"))
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A one-quad mesh `/Root/m` (points 0..4 of a unit square) with `extra` lines inside its braces, and the
/// `#usda` layer's `metadata` lines.
pub(crate) fn quad_layer(metadata: &str, extra: &str) -> String {
    let mesh = "int[] faceVertexCounts = [4]\n int[] faceVertexIndices = [0, 1, 2, 3]\n \
                point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]";
    format!("(\n{metadata}\n)\ndef Xform \"Root\"\n{{\n def Mesh \"m\"\n {{\n {mesh}\n{extra}\n }}\n}}")
}
