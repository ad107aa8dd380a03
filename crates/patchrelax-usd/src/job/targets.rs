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
