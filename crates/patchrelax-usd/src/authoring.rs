//! Authoring small input scenes with openusd, for the demo, the benchmark and tests: `def` prims, meshes with
//! points defaults and time samples, `PatchRelaxAPI` with settings, relationships, references, instancing and
//! layer metadata, written as `.usda` or `.usdc` (through the output's repaired crate writer, so Pixar's USD opens
//! it as well as openusd).

use crate::error::{Error, Result, chain};
use openusd::gf;
use openusd::sdf::{self, AbstractData, FieldKey, SpecType, Value};
use std::path::Path;

/// A layer being authored.
#[derive(Debug, Clone)]
pub struct Scene {
    data: sdf::Data,
}

impl Default for Scene {
    fn default() -> Self {
        Self::new()
    }
}

fn err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Usage(format!("cannot author {what}: {}", chain(&e)))
}

fn path(p: &str) -> Result<sdf::Path> {
    sdf::Path::new(p).map_err(|e| err(p, e))
}

/// Points as an openusd array value.
pub fn points_value(points: &[[f32; 3]]) -> Value {
    Value::Vec3fVec(points.iter().map(|&p| gf::Vec3f::from(p)).collect())
}

impl Scene {
    /// An empty layer.
    pub fn new() -> Self {
        let mut data = sdf::Data::new();
        data.create_spec(sdf::Path::abs_root(), SpecType::PseudoRoot);
        Scene { data }
    }

    /// Set a layer metadata field (`upAxis`, `metersPerUnit`, `startTimeCode`, `defaultPrim`, …).
    pub fn metadata(&mut self, key: &str, value: Value) -> &mut Self {
        self.data.set_field(&sdf::Path::abs_root(), key, value);
        self
    }

    /// Set the layer's `subLayers` (no offsets).
    pub fn sublayers(&mut self, layers: &[&str]) -> &mut Self {
        let v = Value::StringVec(layers.iter().map(|s| s.to_string()).collect());
        self.metadata(FieldKey::SubLayers.as_str(), v)
    }

    /// `def TYPE "path"`; an empty type defines an untyped prim. Missing ancestors are defined untyped, as
    /// `UsdStage::DefinePrim` does (an `over` ancestor would hide the prim from default traversals).
    pub fn def(&mut self, prim: &str, type_name: &str) -> Result<&mut Self> {
        let p = path(prim)?;
        let mut ancestors: Vec<sdf::Path> =
            p.strict_ancestors().filter(|a| !a.is_abs_root() && !self.data.has_spec(a)).collect();
        ancestors.sort_by_key(|a| a.as_str().len());
        for a in ancestors {
            sdf::PrimSpec::new(&mut self.data, a.clone(), sdf::Specifier::Def, "").map_err(|e| err(a.as_str(), e))?;
        }
        sdf::PrimSpec::new(&mut self.data, p, sdf::Specifier::Def, type_name).map_err(|e| err(prim, e))?;
        Ok(self)
    }

    /// `over "path"`.
    pub fn over(&mut self, prim: &str) -> Result<&mut Self> {
        sdf::PrimSpec::over(&mut self.data, path(prim)?).map_err(|e| err(prim, e))?;
        Ok(self)
    }

    /// A Mesh with polygon topology, `subdivisionScheme = "none"`, and points as a default and/or samples.
    pub fn mesh(
        &mut self,
        prim: &str,
        counts: &[i32],
        indices: &[i32],
        default: Option<&[[f32; 3]]>,
        samples: &[(f64, Vec<[f32; 3]>)],
    ) -> Result<&mut Self> {
        self.def(prim, "Mesh")?;
        self.attr(prim, "faceVertexCounts", "int[]", Value::IntVec(counts.to_vec()), false)?;
        self.attr(prim, "faceVertexIndices", "int[]", Value::IntVec(indices.to_vec()), false)?;
        self.attr(prim, "subdivisionScheme", "token", Value::token("none"), true)?;
        self.points(prim, "points", "point3f[]", default, samples)
    }

    /// A point-like attribute with a default and/or samples (the whole sample map is set at once).
    pub fn points(
        &mut self,
        prim: &str,
        name: &str,
        type_name: &str,
        default: Option<&[[f32; 3]]>,
        samples: &[(f64, Vec<[f32; 3]>)],
    ) -> Result<&mut Self> {
        let p = self.attr_spec(prim, name, type_name, false)?;
        if let Some(d) = default {
            self.data.set_field(&p, FieldKey::Default.as_str(), points_value(d));
        }
        if !samples.is_empty() {
            let map: sdf::TimeSampleMap = samples.iter().map(|(t, v)| (*t, points_value(v))).collect();
            self.data.set_field(&p, FieldKey::TimeSamples.as_str(), Value::TimeSamples(map));
        }
        Ok(self)
    }

    /// An attribute with a default value (`uniform` when asked), declared non-custom.
    pub fn attr(&mut self, prim: &str, name: &str, type_name: &str, value: Value, uniform: bool) -> Result<&mut Self> {
        let p = self.attr_spec(prim, name, type_name, uniform)?;
        self.data.set_field(&p, FieldKey::Default.as_str(), value);
        Ok(self)
    }

    /// Any field on a property (e.g. `interpolation` on a primvar).
    pub fn property_field(&mut self, prim: &str, name: &str, key: &str, value: Value) -> Result<&mut Self> {
        let p = path(prim)?.append_property(name).map_err(|e| err(name, e))?;
        self.data.set_field(&p, key, value);
        Ok(self)
    }

    fn attr_spec(&mut self, prim: &str, name: &str, type_name: &str, uniform: bool) -> Result<sdf::Path> {
        let p = path(prim)?.append_property(name).map_err(|e| err(name, e))?;
        let variability = if uniform { sdf::Variability::Uniform } else { sdf::Variability::Varying };
        sdf::AttributeSpec::new(&mut self.data, p.clone(), type_name, variability, false)
            .map_err(|e| err(p.as_str(), e))?;
        Ok(p)
    }

    /// A relationship with explicit targets.
    pub fn rel(&mut self, prim: &str, name: &str, targets: &[&str]) -> Result<&mut Self> {
        let p = path(prim)?.append_property(name).map_err(|e| err(name, e))?;
        let targets = targets.iter().map(|t| path(t)).collect::<Result<Vec<_>>>()?;
        // Relationships are uniform by nature; an explicit `uniform rel` does not parse back in openusd.
        sdf::RelationshipSpec::new(&mut self.data, p.clone(), sdf::Variability::Varying, false)
            .map_err(|e| err(p.as_str(), e))?
            .set_target_paths(targets);
        Ok(self)
    }

    /// Apply an API schema (prepended to `apiSchemas`).
    pub fn apply_api(&mut self, prim: &str, api: &str) -> Result<&mut Self> {
        sdf::PrimSpec::over(&mut self.data, path(prim)?)
            .map_err(|e| err(prim, e))?
            .add_applied_schema(api)
            .map_err(|e| err(prim, e))?;
        Ok(self)
    }

    /// Apply `PatchRelaxAPI` and author the given settings (schema names without the `patchRelax:` namespace;
    /// values typed as the schema declares them).
    pub fn patch_relax(
        &mut self,
        prim: &str,
        settings: &[(&str, Value)],
        rest_prim: Option<&str>,
    ) -> Result<&mut Self> {
        self.apply_api(prim, crate::schema::API_NAME)?;
        for (name, value) in settings {
            let type_name = match value {
                Value::Int(_) => "int",
                Value::Double(_) => "double",
                Value::Bool(_) => "bool",
                _ => "token",
            };
            self.attr(prim, &format!("patchRelax:{name}"), type_name, value.clone(), true)?;
        }
        if let Some(r) = rest_prim {
            self.rel(prim, "patchRelax:restPrim", &[r])?;
        }
        Ok(self)
    }

    /// A reference to `prim_path` in `asset` (empty prim path: the default prim) with a layer offset.
    pub fn reference(
        &mut self,
        prim: &str,
        asset: &str,
        prim_path: &str,
        offset: f64,
        scale: f64,
    ) -> Result<&mut Self> {
        let reference = sdf::Reference {
            asset_path: asset.to_owned(),
            prim_path: if prim_path.is_empty() { sdf::Path::default() } else { path(prim_path)? },
            layer_offset: sdf::LayerOffset::new(offset, scale),
            ..Default::default()
        };
        let op = sdf::ReferenceListOp { prepended_items: vec![reference], ..Default::default() };
        let p = path(prim)?;
        sdf::PrimSpec::over(&mut self.data, p.clone()).map_err(|e| err(prim, e))?;
        self.data.set_field(&p, FieldKey::References.as_str(), Value::ReferenceListOp(op));
        Ok(self)
    }

    /// Mark a prim instanceable.
    pub fn instanceable(&mut self, prim: &str) -> Result<&mut Self> {
        sdf::PrimSpec::over(&mut self.data, path(prim)?).map_err(|e| err(prim, e))?.set_instanceable(true);
        Ok(self)
    }

    /// The layer data.
    pub fn data(&self) -> &sdf::Data {
        &self.data
    }

    /// Write the layer; the format follows the extension (`.usda` text, `.usdc` openusd's crate format).
    pub fn write(&self, dest: &Path) -> Result<()> {
        let ext = dest.extension().and_then(|e| e.to_str()).unwrap_or_default();
        let fail = |e: &dyn std::fmt::Display| Error::output(dest, format!("cannot write: {}", chain(&e)));
        if ext.eq_ignore_ascii_case("usda") {
            let text = openusd::usda::TextWriter::write_to_string(&self.data).map_err(|e| fail(&e))?;
            let text = bracket_single_api_schemas(&text);
            return crate::output::atomic::Staged::write(dest, |w| w.write_all(text.as_bytes()))?.commit();
        }
        if !(ext.eq_ignore_ascii_case("usdc") || ext.eq_ignore_ascii_case("usd")) {
            return Err(Error::output(dest, format!("unknown layer extension {ext:?}")));
        }
        // The output's crate writer: openusd's, repaired and read back, so Pixar's USD opens the file too.
        let bytes = crate::usdc::repair::write(&self.data).map_err(|e| fail(&e))?;
        crate::output::atomic::Staged::write(dest, |w| w.write_all(&bytes))?.commit()
    }
}

/// openusd 0.6.0 prints a one-item list op without brackets (`prepend apiSchemas = "PatchRelaxAPI"`); Pixar's
/// parser accepts that for references and targets but not for `apiSchemas`, so put the brackets back.
fn bracket_single_api_schemas(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    for line in text.split_inclusive('\n') {
        let body = line.trim_end_matches('\n');
        let trimmed = body.trim_start();
        let is_single = ["", "prepend ", "append ", "add ", "delete ", "reorder "].iter().any(|kw| {
            trimmed
                .strip_prefix(kw)
                .and_then(|r| r.strip_prefix("apiSchemas = \""))
                .is_some_and(|r| r.ends_with('"') && !r[..r.len() - 1].contains('"'))
        });
        if is_single {
            let (head, value) = body.split_at(body.find("= ").map_or(0, |i| i + 2));
            out.push_str(&format!("{head}[{value}]"));
            out.push_str(&line[body.len()..]);
        } else {
            out.push_str(line);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use openusd::usd;

    #[test]
    fn written_scene_reads_back() {
        let dir = std::env::temp_dir().join(format!("patchrelax-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("s.usda");
        let p = vec![[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let mut s = Scene::new();
        s.mesh("/A/m", &[3], &[0, 1, 2], Some(&p), &[(1.0, p.clone())]).unwrap();
        s.mesh("/A/r", &[3], &[0, 1, 2], Some(&p), &[]).unwrap();
        s.patch_relax("/A/m", &[("iterations", Value::Int(3)), ("layout", Value::token("restPrim"))], Some("/A/r"))
            .unwrap();
        s.write(&file).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("prepend apiSchemas = [\"PatchRelaxAPI\"]"), "{text}");
        let stage = usd::Stage::open(file.to_str().unwrap()).unwrap_or_else(|e| panic!("{e:#}\n{text}"));
        let prim = stage.prim("/A/m");
        assert!(prim.api_schemas().unwrap().iter().any(|t| t.as_str() == "PatchRelaxAPI"));
        assert_eq!(prim.attribute("patchRelax:iterations").get::<i32>().unwrap(), Some(3));
        assert_eq!(prim.relationship("patchRelax:restPrim").targets().unwrap()[0].as_str(), "/A/r");
        assert_eq!(prim.attribute("points").time_sample_times().unwrap(), vec![1.0]);
        assert_eq!(stage.prim("/A").type_name().unwrap(), None);
        assert_eq!(stage.prim("/A").specifier().unwrap(), Some(sdf::Specifier::Def));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
