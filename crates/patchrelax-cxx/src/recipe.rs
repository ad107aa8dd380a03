//! The USD file-format plugin's entry into Rust: a recipe file (`NAME.patchrelax`, see
//! `patchrelax_usd::recipe`) run in memory by the same USD processor as `patchrelax relax`, its output layer
//! returned as usda text for the plugin to parse into the SdfLayer being read (`usd_plugin/src/fileFormat.cpp`).
//!
//! Errors cross as `rust::Error` exceptions whose `what()` is the processor's one-line reason (naming the recipe,
//! input, prim or setting); a panic anywhere is caught here and crosses the same way, never unwinding into C++.

#[cxx::bridge(namespace = "patchrelax::ffi")]
mod ffi {
    extern "Rust" {
        /// The layer `patchrelax relax` writes for the job of the recipe at `path`, as usda text.
        fn relax_recipe(path: &str) -> Result<String>;
    }
}

fn relax_recipe(path: &str) -> Result<String, String> {
    let path = std::path::Path::new(path);
    match std::panic::catch_unwind(|| patchrelax_usd::recipe::relax(path)) {
        Ok(Ok(text)) => Ok(text),
        Ok(Err(e)) => Err(e.to_string()),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(format!("{}: internal error (panic: {msg})", path.display()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::relax_recipe;

    #[test]
    fn errors_cross_as_one_line_naming_the_recipe() {
        let dir = std::env::temp_dir().join(format!("patchrelax-cxx-recipe-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let recipe = dir.join("r.patchrelax");
        std::fs::write(&recipe, r#"{"patchrelax": 1, "input": "missing.usda"}"#).unwrap();
        let msg = relax_recipe(recipe.to_str().unwrap()).unwrap_err();
        assert!(msg.contains("missing.usda") && !msg.contains('\n'), "{msg}");
        let msg = relax_recipe(dir.join("absent.patchrelax").to_str().unwrap()).unwrap_err();
        assert!(msg.contains("absent.patchrelax") && msg.contains("cannot read the recipe"), "{msg}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
