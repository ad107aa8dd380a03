//! Which meshes a job relaxes, each with which rest prim: the prims given (checked), or every Mesh applying
//! `PatchRelaxAPI`; the rest prims paired with them in order.

use crate::error::{Advice, Error, Result};
use crate::input::read::{self, Input};
use crate::schema::RestOverride;

use super::Job;

/// The rest prim of each target from `job.rest_prims` (paired with `job.prims` in order), checking the counts.
pub(super) fn rests_per_prim(job: &Job, targets: &[String]) -> Result<Vec<Option<String>>> {
    if job.rest_prims.is_empty() {
        if let (Some(RestOverride::Prim(rest)), true) = (&job.overrides.rest, targets.len() > 1) {
            return Err(Error::Usage(format!(
                "one rest prim ({rest}) for {} meshes ({}) is ambiguous: give one rest prim per mesh, in order",
                targets.len(),
                targets.join(", ")
            ))
            .advised(Advice::RestPerMesh));
        }
        return Ok(vec![None; targets.len()]);
    }
    if job.rest_prims.len() != job.prims.len() {
        return Err(Error::Usage(format!(
            "{} rest prims for {} prims: give exactly one rest prim per prim, in the same order",
            job.rest_prims.len(),
            job.prims.len()
        )));
    }
    let mut pairs: Vec<(&String, &String)> = Vec::new();
    for (prim, rest) in job.prims.iter().zip(&job.rest_prims) {
        match pairs.iter().find(|(p, _)| *p == prim) {
            Some((_, other)) if *other != rest => {
                return Err(Error::Usage(format!("{prim} is given twice with different rest prims ({other}, {rest})")));
            }
            Some(_) => {}
            None => pairs.push((prim, rest)),
        }
    }
    Ok(targets.iter().map(|t| pairs.iter().find(|(p, _)| *p == t).map(|(_, r)| (*r).clone())).collect())
}

/// The prims to relax: the given paths (checked), or every Mesh applying `PatchRelaxAPI`.
pub(super) fn select_prims(input: &Input, explicit: &[String], keep_going: bool) -> Result<Vec<String>> {
    let targets = select_prims_unchecked(input, explicit, keep_going)?;
    // The output authors an `over` for every component of each target's path: a name that is not a USD identifier
    // (a corrupt or hand-edited layer; openusd's text reader takes `def Mesh "a b"`) is refused before any work.
    for path in &targets {
        let names = path.split('/').filter(|n| !n.is_empty() && !n.contains('{'));
        if let Some(name) = names.into_iter().find(|n| !openusd::sdf::Path::is_valid_identifier(n)) {
            return Err(Error::prim(
                &input.file,
                path,
                format!(
                    "the prim name \"{name}\" is not a USD identifier (a letter or _, then letters, digits or _), \
                     so no layer can override it; Pixar's USD refuses such a layer (rename the prim)"
                ),
            ));
        }
    }
    Ok(targets)
}

pub(super) fn select_prims_unchecked(input: &Input, explicit: &[String], keep_going: bool) -> Result<Vec<String>> {
    // Traverse the whole stage even for explicit prims: openusd reports composition errors (a missing reference
    // anywhere) only for what was composed, and `relax` must refuse the same stages `info` refuses.
    let meshes = input.meshes()?;
    if !explicit.is_empty() {
        let mut out: Vec<String> = Vec::new();
        for p in explicit {
            if !keep_going {
                input.mesh(p)?; // else checked (and reported) when the prim is relaxed
            }
            if !out.contains(p) {
                out.push(p.clone());
            }
        }
        return Ok(out);
    }
    let selected: Vec<&read::MeshEntry> = meshes.iter().filter(|m| m.has_api).collect();
    if selected.is_empty() {
        input.check_composition()?;
        let found = if meshes.is_empty() {
            "none".to_owned()
        } else {
            meshes.iter().map(|m| m.path.as_str()).collect::<Vec<_>>().join(", ")
        };
        return Err(Error::NothingToRelax { file: input.file.clone(), found });
    }
    if let Some(m) = selected.iter().find(|m| m.instance.is_some() && !keep_going) {
        // Reported like an explicit --prim: the over would be ignored.
        input.mesh(&m.path)?;
    }
    Ok(selected.into_iter().map(|m| m.path.clone()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::test_stage::TestDir;

    fn job(prims: &[&str], rests: &[&str]) -> Job {
        Job {
            prims: prims.iter().map(|s| s.to_string()).collect(),
            rest_prims: rests.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        }
    }

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn rest_prims_pair_with_prims_in_order_and_a_repeat_must_agree() {
        let j = job(&["/a", "/b", "/a"], &["/ra", "/rb", "/ra"]);
        let got = rests_per_prim(&j, &names(&["/a", "/b"])).unwrap();
        assert_eq!(got, [Some("/ra".to_owned()), Some("/rb".to_owned())]);
        let short = rests_per_prim(&job(&["/a", "/b"], &["/ra"]), &names(&["/a", "/b"])).unwrap_err();
        assert!(short.to_string().contains("1 rest prims for 2 prims"), "{short}");
        let twice = rests_per_prim(&job(&["/a", "/a"], &["/ra", "/rx"]), &names(&["/a"])).unwrap_err();
        assert!(twice.to_string().contains("/a is given twice with different rest prims (/ra, /rx)"), "{twice}");
        assert_eq!(rests_per_prim(&job(&[], &[]), &names(&["/a", "/b"])).unwrap(), [None, None]);
    }

    #[test]
    fn one_rest_prim_for_several_meshes_is_ambiguous_and_advises_one_per_mesh() {
        let mut j = job(&[], &[]);
        j.overrides.rest = Some(RestOverride::Prim("/r".into()));
        assert_eq!(rests_per_prim(&j, &names(&["/a"])).unwrap(), [None], "one mesh: the override applies to it");
        let e = rests_per_prim(&j, &names(&["/a", "/b"])).unwrap_err();
        assert!(e.to_string().contains("one rest prim (/r) for 2 meshes (/a, /b) is ambiguous"), "{e}");
        assert_eq!(e.advice(), Some(Advice::RestPerMesh));
    }

    #[test]
    fn without_named_prims_the_meshes_applying_the_schema_are_selected() {
        let dir = TestDir::new("targets-select");
        let text = "def Mesh \"a\" (prepend apiSchemas = [\"PatchRelaxAPI\"])\n{\n}\ndef Mesh \"b\"\n{\n}";
        let input = dir.open(&dir.usda("in.usda", text));
        assert_eq!(select_prims(&input, &[], false).unwrap(), ["/a"]);
        assert_eq!(select_prims(&input, &names(&["/b", "/b"]), false).unwrap(), ["/b"], "named once each");
        let none = dir.open(&dir.usda("none.usda", "def Mesh \"b\"\n{\n}"));
        let e = select_prims(&none, &[], false).unwrap_err();
        assert!(matches!(e, Error::NothingToRelax { ref found, .. } if found == "/b"), "{e}");
    }
}
